//! Integrity of committed blocks: every part's byte size, row count and SHA-256 are
//! recorded in its block's marker when the part is written, and checked before a
//! dataset is resumed, analysed or reported (`beaver-mc verify DIR` alone). A part that
//! is missing, truncated, altered or swapped for another block's part is named, with
//! what is wrong.

use super::blocks::{committed_blocks, BlockMarker, NUMERICS_VERSION};
use super::digest::file_digest;
use crate::error::{Error, Result};
use std::path::Path;

pub use crate::error::Damage;

/// What is wrong with committed block `m` of the dataset at `dir` (empty: intact).
pub fn check_block(dir: &Path, m: &BlockMarker) -> Vec<Damage> {
    let mut out = vec![];
    if m.numerics != NUMERICS_VERSION {
        out.push(Damage::Numerics {
            block: m.block,
            version: m.numerics,
            this: NUMERICS_VERSION,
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

/// Refuse a damaged dataset: [`Error::Damaged`] with every problem that makes it
/// unusable (its message names the first) and how many blocks are damaged.
pub fn refuse_damaged(dir: &Path) -> Result<()> {
    let damaged: Vec<Vec<Damage>> = check_dataset(dir)?
        .into_iter()
        .map(|(_, d)| d.into_iter().filter(Damage::is_fatal).collect::<Vec<_>>())
        .filter(|d| !d.is_empty())
        .collect();
    if damaged.is_empty() {
        return Ok(());
    }
    Err(Error::Damaged {
        dir: dir.display().to_string(),
        blocks: damaged.len(),
        problems: damaged.into_iter().flatten().collect(),
    })
}
