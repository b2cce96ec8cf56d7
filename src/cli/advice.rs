//! Advice about the command line, added to the library's errors when the CLI prints
//! them. The library's messages state the fact only (a Python caller has no `--resume`);
//! what to type next is the CLI's to say, here, and the printed lines read as they did
//! when the library said it.

use beaver_mc::error::{Damage, Error};

/// Resuming a campaign, as the advice spells it.
const RESUME: &str = "run the campaign again with --resume";

/// The message of `e` as the CLI prints it: the library's message and, where the
/// command line has a way out, the flag to pass.
pub fn message(e: &Error) -> String {
    match e {
        Error::DatasetIncomplete { .. } => {
            format!("{e} ({RESUME}, or analyze with --allow-partial)")
        }
        Error::Damaged {
            dir,
            problems,
            blocks,
        } => {
            let first = problems.first().map(damage).unwrap_or_default();
            let more = if *blocks > 1 {
                format!("; {blocks} damaged blocks in all")
            } else {
                String::new()
            };
            format!("{dir}: damaged dataset: {first}{more} (beaver-mc verify {dir} lists every problem)")
        }
        Error::NumericsMismatch { .. } => format!(
            "{e}; finish the campaign with the build that started it, or choose another --out"
        ),
        Error::OtherCampaign { .. } => format!("{e}; choose another --out"),
        Error::DatasetExists { .. } => format!(
            "{e}; pass --resume to run its uncommitted blocks (committed blocks are never re-run), or choose another --out"
        ),
        Error::RecordsTooShort { .. } => format!("{e}; pass a smaller --nperseg"),
        Error::TheoryTooLong { .. } => format!("{e} or check --noise-dt"),
        _ => e.to_string(),
    }
}

/// A dataset's problem as `verify` and the refusals print it: the library's text and,
/// for what an interrupted run left behind, the advice to resume.
pub fn damage(d: &Damage) -> String {
    match d {
        Damage::Staged(p) => {
            format!("{p}: still in _staging/ (an interrupted commit; {RESUME})")
        }
        Damage::Uncommitted(p) => {
            format!("{p}: a part no block's marker names (an interrupted write; {RESUME}, which replaces it)")
        }
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The advice is added after the library's text, which stays a prefix of what is
    /// printed (or, for a damage, its part and its cause do): the CLI says no other fact
    /// than the library.
    #[test]
    fn advice_extends_the_library_message() {
        let staged = Damage::Staged("runs/part-000004.parquet".into());
        assert_eq!(
            damage(&staged),
            "runs/part-000004.parquet: still in _staging/ (an interrupted commit; run the campaign again with --resume)"
        );
        assert!(!staged.to_string().contains("--"), "{staged}");
        let e = Error::Damaged {
            dir: "ds".into(),
            problems: vec![staged, Damage::Missing("psd/part-000001.parquet".into())],
            blocks: 2,
        };
        assert_eq!(
            message(&e),
            "ds: damaged dataset: runs/part-000004.parquet: still in _staging/ (an interrupted commit; run the campaign again with --resume); 2 damaged blocks in all (beaver-mc verify ds lists every problem)"
        );
        let e = Error::DatasetIncomplete {
            dir: "ds".into(),
            committed: 3,
            total: 24,
        };
        assert_eq!(
            e.to_string(),
            "ds: dataset incomplete: 3/24 blocks committed"
        );
        assert_eq!(
            message(&e),
            "ds: dataset incomplete: 3/24 blocks committed (run the campaign again with --resume, or analyze with --allow-partial)"
        );
        let e = Error::OtherCampaign {
            dir: "ds".into(),
            held: None,
            this_sha256: "ab".into(),
        };
        assert_eq!(
            message(&e),
            "ds: holds blocks of another campaign; choose another --out"
        );
        let e = Error::NumericsMismatch {
            dir: "ds".into(),
            block: None,
            found: 1,
            this: 5,
        };
        assert!(!e.to_string().contains("--"));
        assert!(message(&e).starts_with(&e.to_string()));
        assert!(message(&e).ends_with("or choose another --out"));
    }
}
