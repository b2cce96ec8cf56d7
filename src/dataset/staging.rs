//! Staging: a block's parts are written under `_staging/` (a folder dataset readers —
//! pyarrow, polars, DuckDB globs of `runs/*.parquet` — never look into), its marker is
//! written (the commit), and only then are the parts moved into `runs/`, `psd/` and
//! `timeseries/`. A reader of those folders therefore sees committed parts only. A
//! commit interrupted between marker and moves is finished by `--resume`
//! ([`roll_forward`]); the leftovers of a block that never committed are removed when
//! the block is claimed again ([`clean_block`]).

use super::blocks::{part_name, BlockMarker};
use super::digest::file_digest;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The tables a block has parts in.
pub const TABLES: [&str; 4] = ["runs", "psd", "timeseries", "crossings"];

/// Where part `rel` (`runs/part-000003.parquet`) is written before its commit.
pub fn staged_path(dir: &Path, rel: &str) -> PathBuf {
    dir.join("_staging").join(rel)
}

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::io(path, e)
}

/// Move the committed block `m`'s staged parts into place (after its marker is
/// written, or on resume after an interrupted commit). A part already in place with its
/// recorded content is left as it is.
pub fn roll_forward(dir: &Path, m: &BlockMarker) -> Result<()> {
    for rec in &m.files {
        let staged = staged_path(dir, &rec.path);
        let fin = dir.join(&rec.path);
        if !staged.is_file() {
            continue;
        }
        if let Some(parent) = fin.parent() {
            std::fs::create_dir_all(parent).map_err(|e| io(parent, e))?;
        }
        let in_place = file_digest(&fin).is_ok_and(|(_, sha)| sha == rec.sha256);
        if in_place {
            std::fs::remove_file(&staged).map_err(|e| io(&staged, e))?;
        } else {
            std::fs::rename(&staged, &fin).map_err(|e| io(&fin, e))?;
        }
    }
    Ok(())
}

/// Remove what an uncommitted block `b` left behind: staged parts, parts in place
/// without a marker (an interrupted write of a build before staging), and the hidden
/// temporary files of interrupted writes. Only for a block this process has claimed.
pub fn clean_block(dir: &Path, b: u64) -> Result<()> {
    let name = part_name(b);
    let tmp_prefix = format!(".{name}.tmp-");
    for table in TABLES {
        for folder in [dir.join("_staging").join(table), dir.join(table)] {
            let Ok(rd) = std::fs::read_dir(&folder) else {
                continue;
            };
            for e in rd.flatten() {
                let f = e.file_name().to_string_lossy().to_string();
                if f == name || f.starts_with(&tmp_prefix) {
                    let p = e.path();
                    std::fs::remove_file(&p).map_err(|er| io(&p, er))?;
                }
            }
        }
    }
    Ok(())
}
