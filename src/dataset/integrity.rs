//! Integrity of committed blocks: every part's byte size, row count and SHA-256 are
//! recorded in its block's marker when the part is written, and checked before a
//! dataset is resumed, analysed or reported (`beaver-mc verify DIR` alone). A part that
//! is missing, truncated, altered or swapped for another block's part is named, with
//! what is wrong.

use super::blocks::{marker_files, part_name, BlockMarker, NUMERICS_VERSION};
use super::digest::file_digest;
use crate::error::{Error, Result};
use std::collections::BTreeSet;
use std::path::Path;

pub use crate::error::Damage;

/// What every marker of a dataset must agree with: its campaign.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Expected {
    /// SHA-256 of the campaign's spec.
    pub spec_sha256: String,
    /// Runs per block.
    pub block_size: u64,
    /// Runs of the campaign.
    pub n_runs: u64,
    /// Blocks of the campaign.
    pub n_blocks: u64,
}

impl Expected {
    /// The campaign of the dataset at `dir`, as its manifest records it.
    pub fn of_dataset(dir: &Path) -> Result<Expected> {
        let path = dir.join("manifest.json");
        let text = super::digest::read_dataset_text(&path)?;
        let unreadable = |why: String| Error::Damaged {
            dir: dir.display().to_string(),
            problems: vec![Damage::Unreadable {
                path: "manifest.json".into(),
                why,
            }],
            blocks: 1,
        };
        let m: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| unreadable(e.to_string()))?;
        let r = &m["spec_resolved"];
        let field = |v: &serde_json::Value, key: &str| {
            v.as_u64()
                .ok_or_else(|| unreadable(format!("no {key} (a whole number)")))
        };
        Ok(Expected {
            spec_sha256: m["spec_sha256"]
                .as_str()
                .ok_or_else(|| unreadable("no spec_sha256".into()))?
                .to_string(),
            block_size: field(&r["block_size"], "spec_resolved.block_size")?,
            n_runs: field(&r["n_runs"], "spec_resolved.n_runs")?,
            n_blocks: field(&r["n_blocks"], "spec_resolved.n_blocks")?,
        })
    }

    /// The runs of block `b`: (first, one past the last), None beyond the campaign.
    pub fn runs_of(&self, b: u64) -> Option<(u64, u64)> {
        let first = b.checked_mul(self.block_size)?;
        (b < self.n_blocks && first < self.n_runs).then(|| {
            (
                first,
                first.saturating_add(self.block_size).min(self.n_runs),
            )
        })
    }
}

/// How marker `m` (in the file `name`) disagrees with its campaign `e`: every field
/// that is not checked against the parts themselves.
pub fn check_marker(m: &BlockMarker, name: &str, e: &Expected) -> Vec<Damage> {
    let mut why = vec![];
    if m.spec_sha256 != e.spec_sha256 {
        why.push(format!(
            "made by another campaign (spec sha256 {}, the dataset's {})",
            m.spec_sha256, e.spec_sha256
        ));
    }
    if name != format!("block-{:06}.json", m.block) {
        why.push(format!(
            "holds block {}, not the block its name gives",
            m.block
        ));
    }
    match e.runs_of(m.block) {
        None => why.push(format!(
            "block {} is beyond the campaign's {} blocks",
            m.block, e.n_blocks
        )),
        Some((first, end)) if (m.first_run, m.end_run) != (first, end) => why.push(format!(
            "records runs {}..{}, block {} of size {} holds runs {first}..{end}",
            m.first_run, m.end_run, m.block, e.block_size
        )),
        Some(_) => {}
    }
    let runs = m.end_run.saturating_sub(m.first_run);
    let mut counted = 0u64;
    for (status, n) in &m.runs_by_status {
        let _ = status; // a Status: unknown names are refused when the marker is read
        counted = counted.saturating_add(*n);
    }
    if counted != runs {
        why.push(format!(
            "runs_by_status counts {counted} runs, its range {runs}"
        ));
    }
    if m.files.is_empty() && m.numerics == NUMERICS_VERSION {
        why.push(format!(
            "records no checksums, yet names this build's numerics version {NUMERICS_VERSION} (every such build records them)"
        ));
    }
    let expected_parts: BTreeSet<String> = super::staging::TABLES
        .iter()
        .map(|t| format!("{t}/{}", part_name(m.block)))
        .collect();
    let mut seen = BTreeSet::new();
    for p in &m.parts {
        if !seen.insert(p.as_str()) {
            why.push(format!("names part {p} twice"));
        }
        if !expected_parts.contains(p) {
            why.push(format!("names part {p}, not one of block {}'s", m.block));
        }
    }
    if !m.parts.iter().any(|p| p.starts_with("runs/")) {
        why.push("names no runs/ part".into());
    }
    if !m.files.is_empty() {
        let mut recorded = BTreeSet::new();
        for f in &m.files {
            if !recorded.insert(f.path.as_str()) {
                why.push(format!("records part {} twice", f.path));
            }
            if f.path.starts_with("runs/") && f.rows != runs {
                why.push(format!(
                    "records {} rows in {}, its range has {runs} runs",
                    f.rows, f.path
                ));
            }
        }
        if recorded != seen {
            why.push("its parts and the parts it records checksums of differ".into());
        }
    }
    why.into_iter()
        .map(|why| Damage::Forged {
            marker: name.to_string(),
            why,
        })
        .collect()
}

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
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => out.push(Damage::Unreadable {
                path: rec.path.clone(),
                why: e.to_string(),
            }),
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

/// Every problem of the dataset at `dir`: of each committed block (by block) — its
/// parts against its marker, its marker against the campaign ([`check_marker`]) — then
/// those of the dataset as a whole (under block `u64::MAX`): unreadable or duplicate
/// markers, `_campaign.json` against the manifest, and anything in the table folders
/// that no marker names.
pub fn check_dataset(dir: &Path) -> Result<Vec<(u64, Vec<Damage>)>> {
    let expected = Expected::of_dataset(dir)?;
    let mut whole = vec![];
    let mut by_block: std::collections::BTreeMap<u64, Vec<Damage>> = Default::default();
    let mut named: BTreeSet<String> = BTreeSet::new();
    for f in marker_files(dir) {
        let m = match f.marker {
            Ok(m) => m,
            Err(e) => {
                whole.push(Damage::Unreadable {
                    path: format!("_blocks/{}", f.name),
                    why: e.to_string(),
                });
                continue;
            }
        };
        let mut damage = check_marker(&m, &f.name, &expected);
        if by_block.contains_key(&m.block) {
            damage.push(Damage::Forged {
                marker: f.name.clone(),
                why: format!("block {} has another marker too", m.block),
            });
        }
        damage.extend(check_block(dir, &m));
        named.extend(m.parts.iter().cloned());
        by_block.entry(m.block).or_default().extend(damage);
    }
    match super::claims::read_campaign_claim(dir) {
        Ok(Some(claim)) if claim.spec_sha256 != expected.spec_sha256 => {
            whole.push(Damage::Inconsistent(format!(
                "_campaign.json: claims the folder for spec sha256 {}, the manifest records {}",
                claim.spec_sha256, expected.spec_sha256
            )))
        }
        Ok(_) => {}
        Err(e) => whole.push(Damage::Unreadable {
            path: "_campaign.json".into(),
            why: e.to_string(),
        }),
    }
    for table in super::staging::TABLES {
        let Ok(rd) = std::fs::read_dir(dir.join(table)) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let rel = format!("{table}/{name}");
            // Temporary files of writes in progress start with '.', and readers of
            // the folder skip such names.
            if name.starts_with('.') || named.contains(&rel) {
                continue;
            }
            let kind = std::fs::symlink_metadata(e.path()).map(|m| m.file_type());
            let what = match kind {
                Ok(t) if t.is_symlink() => Some("a symbolic link"),
                Ok(t) if t.is_dir() => Some("a folder"),
                Ok(t) if !t.is_file() => Some("not a regular file"),
                Err(_) => Some("unreadable"),
                Ok(_) => None,
            };
            let block_part = name
                .strip_prefix("part-")
                .and_then(|s| s.strip_suffix(".parquet"))
                .filter(|d| d.len() == 6 && d.bytes().all(|b| b.is_ascii_digit()))
                .and_then(|d| d.parse::<u64>().ok())
                .filter(|&b| b < expected.n_blocks);
            whole.push(match (what, block_part) {
                (None, Some(_)) => Damage::Uncommitted(rel),
                (what, _) => Damage::Stray {
                    path: rel,
                    what: what.unwrap_or("a file").to_string(),
                },
            });
        }
    }
    let mut out: Vec<(u64, Vec<Damage>)> = by_block
        .into_iter()
        .filter(|(_, d)| !d.is_empty())
        .collect();
    if !whole.is_empty() {
        whole.sort_by_key(|d| d.to_string());
        out.push((u64::MAX, whole));
    }
    Ok(out)
}

/// Refuse `out` as a place to write into when it lies inside a folder of the dataset
/// at `dir` that readers count (its table folders, markers, claims, staging):
/// the dataset would then be damaged by its own analysis.
/// Symbolic links are followed as far as the path exists.
pub fn refuse_output_inside(dir: &Path, out: &Path, what: &str) -> Result<()> {
    let resolve = |p: &Path| -> std::path::PathBuf {
        let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        // The longest existing ancestor, canonical, then the rest as given.
        let mut base = abs.clone();
        let mut rest = vec![];
        loop {
            if let Ok(c) = base.canonicalize() {
                let mut r = c;
                for part in rest.iter().rev() {
                    r.push(part);
                }
                return r;
            }
            match (base.file_name().map(|n| n.to_os_string()), base.parent()) {
                (Some(n), Some(parent)) => {
                    rest.push(n);
                    base = parent.to_path_buf();
                }
                _ => return abs,
            }
        }
    };
    let (d, o) = (resolve(dir), resolve(out));
    let inside = [
        "runs",
        "psd",
        "timeseries",
        "crossings",
        "_blocks",
        "_claims",
        "_staging",
    ]
    .iter()
    .any(|t| o.starts_with(d.join(t)));
    if inside {
        return Err(Error::invalid(
            what,
            format!(
                "{} is inside the dataset {} where its readers would count what is written (choose a folder outside its table folders, e.g. the default)",
                out.display(),
                dir.display()
            ),
        ));
    }
    Ok(())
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
