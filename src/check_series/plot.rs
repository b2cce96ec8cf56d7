//! `check-series --report DIR`: the ensemble-mean PSD of every series against its
//! expected Welch estimate with the 99 % band, drawn by the panels of `report`
//! ([`crate::analysis::report`]), and the check as JSON beside it.

use super::SeriesCheck;
use crate::analysis::VerdictKind;
use crate::dataset::parquet::write_atomic;
use crate::error::{Error, Result};
use crate::plot::{write_psd_grid, PsdPanel};
use std::path::{Path, PathBuf};

/// Write `DIR/psd_series.{svg,png}` and `DIR/check.json`; returns the files written.
pub fn write_report(check: &SeriesCheck, title: &str, dir: &Path) -> Result<Vec<PathBuf>> {
    let panels: Vec<PsdPanel> = check
        .results
        .iter()
        .map(|r| PsdPanel {
            channel: &r.column,
            kind: VerdictKind::Gust.name(),
            n_runs: r.n_records,
            verdict: &r.verdict,
            expected: &r.expected,
            continuous: &r.continuous,
            informative: false,
        })
        .collect();
    let cols = panels.len().clamp(1, 3);
    let mut files = write_psd_grid(
        dir,
        "psd_series",
        title,
        &check.frequencies_hz,
        &panels,
        cols,
    )?;
    let json = serde_json::to_string_pretty(check)
        .map_err(|e| Error::format(Some(std::path::Path::new("check.json")), e))?;
    let path = dir.join("check.json");
    write_atomic(&path, json.as_bytes())?;
    files.push(path);
    Ok(files)
}
