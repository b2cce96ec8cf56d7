//! Integrity of committed blocks: every part's byte size, row count and SHA-256 are
//! recorded in its block's marker when the part is written, and checked before a
//! dataset is resumed, analysed or reported (`beaver-mc verify DIR` alone). A part that
//! is missing, truncated, altered or swapped for another block's part is named, with
//! what is wrong.

use super::blocks::{committed_blocks, BlockMarker, NUMERICS_VERSION};
use super::digest::file_digest;
use crate::error::{Error, Result};
use std::path::Path;

/// Why a committed block is damaged.
#[derive(Debug, Clone, PartialEq)]
pub enum Damage {
    /// The part is not there.
    Missing(String),
    /// The part is still in `_staging/` (its commit was interrupted; `--resume` finishes it).
    Staged(String),
    /// The part has another size than recorded (truncated or replaced).
    Size {
        /// The part.
        part: String,
        /// Recorded size [bytes].
        recorded: u64,
        /// Size found [bytes].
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
    },
    /// The marker records no checksums (written before they existed): only the parts'
    /// presence is checked.
    Unrecorded(u64),
    /// A part in a table folder that no marker names: not committed, yet counted by
    /// readers of the folder (`--resume` removes it when it redoes its block).
    Uncommitted(String),
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Damage::Missing(p) => write!(f, "{p}: missing"),
            Damage::Staged(p) => write!(f, "{p}: still in _staging/ (an interrupted commit; run the campaign again with --resume)"),
            Damage::Size { part, recorded, found } => {
                write!(f, "{part}: {found} bytes, the block's marker records {recorded} (truncated or replaced)")
            }
            Damage::Checksum(p) => write!(f, "{p}: content differs from the SHA-256 its block's marker records (altered, or another block's part)"),
            Damage::Numerics { block, version } => write!(
                f,
                "block {block}: made by a build of numerics version {version}, this build makes {NUMERICS_VERSION} (its runs' numbers differ)"
            ),
            Damage::Unrecorded(b) => write!(f, "block {b}: its marker records no checksums (an older build); only presence checked"),
            Damage::Uncommitted(p) => write!(f, "{p}: a part no block's marker names (an interrupted write; run the campaign again with --resume)"),
        }
    }
}

impl Damage {
    /// Does this make the block unusable (everything but [`Damage::Unrecorded`])?
    pub fn is_fatal(&self) -> bool {
        !matches!(self, Damage::Unrecorded(_))
    }
}

/// What is wrong with committed block `m` of the dataset at `dir` (empty: intact).
pub fn check_block(dir: &Path, m: &BlockMarker) -> Vec<Damage> {
    let mut out = vec![];
    if m.numerics != NUMERICS_VERSION {
        out.push(Damage::Numerics {
            block: m.block,
            version: m.numerics,
        });
    }
    if m.files.is_empty() {
        out.push(Damage::Unrecorded(m.block));
        for p in &m.parts {
            if !dir.join(p).is_file() {
                out.push(Damage::Missing(p.clone()));
            }
        }
        return out;
    }
    for rec in &m.files {
        let path = dir.join(&rec.path);
        match file_digest(&path) {
            Err(_) if super::staging::staged_path(dir, &rec.path).is_file() => {
                out.push(Damage::Staged(rec.path.clone()))
            }
            Err(_) => out.push(Damage::Missing(rec.path.clone())),
            Ok((bytes, _)) if bytes != rec.bytes => out.push(Damage::Size {
                part: rec.path.clone(),
                recorded: rec.bytes,
                found: bytes,
            }),
            Ok((_, sha)) if sha != rec.sha256 => out.push(Damage::Checksum(rec.path.clone())),
            Ok(_) => {}
        }
    }
    out
}

/// Every problem of the dataset at `dir`: of each committed block (by block), then the
/// parts in its table folders that no marker names (under block `u64::MAX`).
pub fn check_dataset(dir: &Path) -> Result<Vec<(u64, Vec<Damage>)>> {
    let markers = committed_blocks(dir)?;
    let mut out: Vec<(u64, Vec<Damage>)> = markers
        .values()
        .map(|m| (m.block, check_block(dir, m)))
        .filter(|(_, d)| !d.is_empty())
        .collect();
    let named: std::collections::BTreeSet<&str> = markers
        .values()
        .flat_map(|m| m.parts.iter().map(String::as_str))
        .collect();
    let mut orphans = vec![];
    for table in super::staging::TABLES {
        let Ok(rd) = std::fs::read_dir(dir.join(table)) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let rel = format!("{table}/{name}");
            if name.ends_with(".parquet") && !name.starts_with('.') && !named.contains(rel.as_str())
            {
                orphans.push(Damage::Uncommitted(rel));
            }
        }
    }
    if !orphans.is_empty() {
        orphans.sort_by_key(|d| d.to_string());
        out.push((u64::MAX, orphans));
    }
    Ok(out)
}

/// Refuse a damaged dataset: an error naming the first damaged part and what is
/// wrong, and how many blocks are damaged.
pub fn refuse_damaged(dir: &Path) -> Result<()> {
    let damaged: Vec<(u64, Vec<Damage>)> = check_dataset(dir)?
        .into_iter()
        .map(|(b, d)| {
            (
                b,
                d.into_iter().filter(Damage::is_fatal).collect::<Vec<_>>(),
            )
        })
        .filter(|(_, d)| !d.is_empty())
        .collect();
    let Some((_, first)) = damaged.first() else {
        return Ok(());
    };
    Err(Error::Damaged(format!(
        "{}: damaged dataset: {}{} (beaver-mc verify {} lists every problem)",
        dir.display(),
        first[0],
        if damaged.len() > 1 {
            format!("; {} damaged blocks in all", damaged.len())
        } else {
            String::new()
        },
        dir.display()
    )))
}
