//! Integrity of committed blocks: every part's byte size, row count and SHA-256 are
//! recorded in its block's marker when the part is written, and checked before a
//! dataset is resumed, analysed or reported (`beaver-mc verify DIR` alone). A part that
//! is missing, truncated, altered or swapped for another block's part is named, with
//! what is wrong.

use super::blocks::{committed_blocks, BlockMarker, NUMERICS_VERSION};
use crate::error::{Error, Result};
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::Path;

/// What a marker records of one part.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PartRecord {
    /// Path relative to the dataset folder (`runs/part-000003.parquet`).
    pub path: String,
    /// Size [bytes].
    pub bytes: u64,
    /// Rows.
    pub rows: u64,
    /// SHA-256 of the file, hex.
    pub sha256: String,
}

/// A writer that hashes and counts what passes through it.
pub struct Hashing<W> {
    inner: W,
    hasher: Sha256,
    bytes: u64,
}

impl<W: Write> Hashing<W> {
    /// Wrap `inner`.
    pub fn new(inner: W) -> Self {
        Hashing {
            inner,
            hasher: Sha256::new(),
            bytes: 0,
        }
    }
    /// (inner writer, bytes written, SHA-256 hex).
    pub fn finish(self) -> (W, u64, String) {
        (self.inner, self.bytes, hex(&self.hasher.finalize()))
    }
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Lower-case hex of `b`.
pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// (size, SHA-256 hex) of the file at `path`.
pub fn file_digest(path: &Path) -> std::io::Result<(u64, String)> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n_total = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
        n_total += n as u64;
    }
    Ok((n_total, hex(&h.finalize())))
}

/// Why a committed block is damaged (defined with the error type, which carries it).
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
