//! What can be wrong with a dataset's committed block ([`Damage`]): the problems
//! `dataset::integrity` finds and [`super::Error::Damaged`] carries.

/// Why a committed block of a dataset is damaged (`dataset::integrity` finds these).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Damage {
    /// The part is not there.
    Missing(String),
    /// The part is still in `_staging/` (its commit was interrupted; resuming the
    /// campaign finishes it).
    Staged(String),
    /// The part has another size than recorded (truncated or replaced).
    Size {
        /// The part.
        part: String,
        /// Recorded size \[bytes\].
        recorded: u64,
        /// Size found \[bytes\].
        found: u64,
    },
    /// The part's content is not the one recorded (altered, or another block's part).
    Checksum(String),
    /// The block was made by a build of another numerics version.
    Numerics {
        /// Block.
        block: u64,
        /// Its numerics version.
        version: u32,
        /// This build's numerics version.
        this: u32,
    },
    /// The marker records no checksums (written before they existed): only the parts'
    /// presence is checked.
    Unrecorded(u64),
    /// Something in a table folder that is no part of this campaign (another name, a
    /// part of a block the campaign does not have, a folder, a symbolic link): readers
    /// of the folder would count it or fail on it, and nothing of beaver-mc removes it.
    Stray {
        /// The entry, relative to the dataset folder.
        path: String,
        /// What it is.
        what: String,
    },
    /// A part, marker or claim that cannot be read as one (not a regular file, not
    /// valid JSON, not a marker).
    Unreadable {
        /// The file, relative to the dataset folder (or as found).
        path: String,
        /// Why.
        why: String,
    },
    /// A marker that disagrees with the dataset it is in: another campaign's spec, a
    /// block number other than its file's, runs outside its block, rows or statuses
    /// that do not add up, no checksums although made by this numerics version.
    Forged {
        /// The marker's file name.
        marker: String,
        /// What disagrees.
        why: String,
    },
    /// The dataset's own records disagree (the manifest and `_campaign.json`).
    Inconsistent(String),
    /// A part in a table folder that no marker names: not committed, yet counted by
    /// readers of the folder (resuming the campaign removes it when it redoes its block).
    Uncommitted(String),
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Damage::Missing(p) => write!(f, "{p}: missing"),
            Damage::Staged(p) => write!(f, "{p}: still in _staging/ (an interrupted commit)"),
            Damage::Size { part, recorded, found } => {
                write!(f, "{part}: {found} bytes, the block's marker records {recorded} (truncated or replaced)")
            }
            Damage::Checksum(p) => write!(f, "{p}: content differs from the SHA-256 its block's marker records (altered, or another block's part)"),
            Damage::Numerics { block, version, this } => write!(
                f,
                "block {block}: made by a build of numerics version {version}, this build makes {this} (its runs' numbers differ)"
            ),
            Damage::Unrecorded(b) => write!(f, "block {b}: its marker records no checksums (an older build); only presence checked"),
            Damage::Uncommitted(p) => write!(f, "{p}: a part no block's marker names (an interrupted write)"),
            Damage::Stray { path, what } => write!(f, "{path}: {what} in a table folder that no block's marker names, not part of this campaign (remove it: readers of the folder would count it)"),
            Damage::Unreadable { path, why } => write!(f, "{path}: unreadable: {why}"),
            Damage::Forged { marker, why } => write!(f, "_blocks/{marker}: {why} (a marker of another dataset, or edited)"),
            Damage::Inconsistent(why) => write!(f, "{why}"),
        }
    }
}

impl Damage {
    /// Does this make the block unusable (everything but [`Damage::Unrecorded`])?
    pub fn is_fatal(&self) -> bool {
        !matches!(self, Damage::Unrecorded(_))
    }
}
