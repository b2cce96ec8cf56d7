//! Block markers (`_blocks/block-NNNNNN.json`): a block is committed exactly when its
//! marker exists; the marker names the block's parts, the spec's hash and the numerics
//! version of the build that made it.

use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Block marker (`_blocks/block-NNNNNN.json`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct BlockMarker {
    /// Block number.
    pub block: u64,
    /// First run index.
    pub first_run: u64,
    /// One past the last run index.
    pub end_run: u64,
    /// Runs by status.
    pub runs_by_status: BTreeMap<crate::sim::Status, u64>,
    /// Files of the block, relative to the dataset folder.
    pub parts: Vec<String>,
    /// Size, rows and SHA-256 of every part (empty in markers of builds before
    /// checksums existed).
    #[serde(default)]
    pub files: Vec<super::digest::PartRecord>,
    /// SHA-256 of the campaign spec.
    pub spec_sha256: String,
    /// [`NUMERICS_VERSION`] of the build that made the block (1 when absent: markers
    /// written before the field existed).
    #[serde(default = "numerics_v1")]
    pub numerics: u32,
}

/// Version of the numbers a run produces for a given spec. Bumped whenever a change
/// alters any run's results (even in the last bit), so that a resumed or sharded
/// campaign never mixes blocks of two versions: 1 — up to issue 6; 2 — own ln/exp in the
/// density and own ln, sin/cos in the noise transform (issue 7); 3 — fdlibm asin for the
/// recorded γ and own reductions where sin/cos, ln and exp leave their kernels' domains
/// (|angle| > π/4, H > 4.5 km), in place of the C library's (issue 7); 4 — the density
/// from a table of nodes in double-double arithmetic and a polynomial in δH
/// (`model::atmosphere::DensityTable`) in place of exp(·ln ·) (issue 7); 5 — per-step
/// noise starts from the stationary state of the per-step process at its fixed step
/// (was: of the held-noise filters), and its default start is that state or, with
/// adaptive steps, zero (issue 18; held-noise runs are unchanged).
pub const NUMERICS_VERSION: u32 = 5;

fn numerics_v1() -> u32 {
    1
}

pub(crate) fn part_name(b: u64) -> String {
    format!("part-{b:06}.parquet")
}
pub(crate) fn marker_path(out: &Path, b: u64) -> PathBuf {
    out.join("_blocks").join(format!("block-{b:06}.json"))
}

/// Committed block markers of the dataset at `out` (an unreadable marker is an error;
/// [`marker_files`] lists them one by one).
pub fn committed_blocks(out: &Path) -> Result<BTreeMap<u64, BlockMarker>> {
    let mut m = BTreeMap::new();
    for f in marker_files(out) {
        let mk = f.marker?;
        m.insert(mk.block, mk);
    }
    Ok(m)
}

/// One file `_blocks/block-*.json` and what it holds.
#[derive(Debug)]
pub struct MarkerFile {
    /// Its file name.
    pub name: String,
    /// The block number its name gives (None: not `block-` and a number).
    pub named_block: Option<u64>,
    /// The marker, or why it cannot be read as one.
    pub marker: Result<BlockMarker>,
}

/// Every marker file of the dataset at `out`, in name order (temporary files of
/// atomic writes, which start with '.', are not markers).
pub fn marker_files(out: &Path) -> Vec<MarkerFile> {
    let dir = out.join("_blocks");
    let Ok(rd) = std::fs::read_dir(&dir) else {
        return vec![];
    };
    let mut files: Vec<MarkerFile> = rd
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            let digits = name.strip_prefix("block-")?.strip_suffix(".json")?;
            let named_block = (!digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()))
                .then(|| digits.parse().ok())
                .flatten();
            let path = e.path();
            let marker = super::digest::read_dataset_text(&path).and_then(|text| {
                serde_json::from_str(&text)
                    .map_err(|er| Error::unreadable(&path, format!("not a block marker: {er}")))
            });
            Some(MarkerFile {
                name,
                named_block,
                marker,
            })
        })
        .collect();
    files.sort_by(|a, b| a.name.cmp(&b.name));
    files
}
