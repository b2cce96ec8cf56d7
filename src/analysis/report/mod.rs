//! `report`: plots (PNG and SVG) and an `index.html` of an analysed dataset.
//!
//! - `psd_cell{N}_gusts` / `psd_cell{N}_response`: the ensemble-mean PSD of every channel
//!   against its expected Welch estimate with the 99 % band (shaded) and the continuous
//!   theory (dashed: Φ(f) for gusts, |G(jω)|²Φ for the response), log–log, the test band
//!   between the dotted lines;
//! - `variance_vs_{factor}`: the gust mean square / σ² against every factor that varies
//!   between cells (min_step, noise_dt, integrator, noise, filter …), one line per
//!   combination of the other varying factors, with ±3.26·SE bars where theory applies;
//! - `departure_cell{N}_vs_cell{M}`: a nonlinear cell's response PSDs drawn with its
//!   linear twin's over the linear theory (`departure.rs`);
//! - `index.html`: the cells, the verdict table, the departures and the pictures.
//!
//! Every file is written atomically; the plots use an embedded DejaVu Sans, so they do
//! not depend on the fonts of the machine.

use super::{Analysis, ChannelResult, VerdictKind};
use crate::dataset::parquet::write_atomic;
use crate::error::Result;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

mod conformance;
mod departure;
mod index;
mod per_step;
mod text;
mod variance;

use crate::plot::{register_font, render, write_psd_grid, PsdPanel};
use text::{value_text, Picture};

/// The panel of a judged result (none without a verdict).
fn panel_of(r: &ChannelResult, informative: bool) -> Option<PsdPanel<'_>> {
    r.verdict.as_ref().map(|verdict| PsdPanel {
        channel: &r.channel,
        kind: r.kind.name(),
        n_runs: r.n_runs,
        verdict,
        expected: &r.expected,
        continuous: &r.continuous,
        informative,
    })
}

/// Write the plots and `index.html` of analysis `a` into `out`; returns the files written.
pub fn write_report(a: &Analysis, out: &Path) -> Result<Vec<PathBuf>> {
    register_font();
    let mut pics = Pictures {
        a,
        out,
        factors: varying_factors(a),
        files: vec![],
        pictures: vec![],
    };
    pics.psd()?;
    pics.variance()?;
    let Pictures {
        factors,
        mut files,
        mut pictures,
        ..
    } = pics;
    let per_step = per_step::per_step_rows(a);
    if !per_step.is_empty() {
        files.extend(render!(out, "per_step_intensity", (1350, 520), |area| {
            per_step::per_step_chart(&area, &a.name, &per_step)
        }));
        pictures.push((
            "per_step_intensity".into(),
            "per-step noise: gust mean square / σ² vs step or min_step, with the prediction and the nominal σ²".into(),
        ));
    }
    for pair in departure::pairs(a) {
        let stem = format!("departure_cell{}_vs_cell{}", pair.0, pair.1);
        let rows = departure::of_pair(a, pair).len().div_ceil(3) as u32;
        files.extend(render!(out, stem, (1350, 30 + 330 * rows), |area| {
            departure::pair_grid(&area, a, pair, 3)
        }));
        pictures.push((
            stem,
            format!(
                "nonlinear cell {} and its linear twin, cell {}: response PSDs over the linear theory",
                pair.0, pair.1
            ),
        ));
    }
    let mut h = String::new();
    index::head(a, &mut h);
    if !per_step.is_empty() {
        h.push_str(&per_step::per_step_table(&per_step));
    }
    files.extend(conformance::section(a, out, &mut h)?);
    index::tables(a, &factors, &pictures, &mut h);
    let index = out.join("index.html");
    write_atomic(&index, h.as_bytes())?;
    files.push(index);
    Ok(files)
}

/// Settings that differ between cells: key → value per cell (as text).
fn varying_factors(a: &Analysis) -> Vec<(String, Vec<serde_json::Value>)> {
    let objs: Vec<serde_json::Map<String, serde_json::Value>> = a
        .cells
        .iter()
        .filter_map(|c| serde_json::to_value(c).ok()?.as_object().cloned())
        .collect();
    let Some(first) = objs.first() else {
        return vec![];
    };
    first
        .keys()
        .filter(|k| *k != "cell_index")
        .filter(|k| objs.iter().any(|o| o.get(*k) != first.get(*k)))
        .map(|k| {
            (
                k.clone(),
                objs.iter()
                    .map(|o| o.get(k).cloned().unwrap_or_default())
                    .collect(),
            )
        })
        .collect()
}

/// "factor=value, …" of cell `i` over the factors that vary ("all runs" when none does).
fn cell_label(factors: &[(String, Vec<serde_json::Value>)], i: usize) -> String {
    let l = factors
        .iter()
        .map(|(k, vs)| format!("{k}={}", value_text(&vs[i])))
        .collect::<Vec<_>>()
        .join(", ");
    if l.is_empty() {
        "all runs".into()
    } else {
        l
    }
}

/// The pictures of a report being written: the files and (stem, caption) so far.
struct Pictures<'a> {
    a: &'a Analysis,
    out: &'a Path,
    /// The factors that vary between cells, with each cell's value.
    factors: Vec<(String, Vec<serde_json::Value>)>,
    files: Vec<PathBuf>,
    pictures: Vec<Picture>,
}

impl Pictures<'_> {
    /// The PSD grids of every cell: its gust channels and its response channels.
    fn psd(&mut self) -> Result<()> {
        let (a, out, factors) = (self.a, self.out, &self.factors);
        for (i, cell) in a.cells.iter().enumerate() {
            let ci = cell.cell_index;
            for (kind, cols, what) in [
                (VerdictKind::Gust, 3usize, "gusts"),
                (VerdictKind::Response, 3, "response"),
            ] {
                let rs: Vec<&ChannelResult> = a
                    .results
                    .iter()
                    .filter(|r| r.cell_index == ci && r.kind == kind)
                    // Channels judged on their moments alone have no spectrum to draw.
                    .filter(|r| r.verdict.as_ref().is_some_and(|v| !v.psd_mean.is_empty()))
                    .collect();
                if rs.is_empty() {
                    continue;
                }
                let stem = format!("psd_cell{ci}_{what}");
                let title = format!(
                    "{} cell {ci} ({}): {} PSD vs {}",
                    a.name,
                    cell_label(factors, i),
                    what,
                    if kind == VerdictKind::Gust && cell.spectrum.is_dryden() {
                        "Dryden theory"
                    } else if kind == VerdictKind::Gust {
                        "its von Kármán filters (dashed: the exact spectrum)"
                    } else {
                        "linear-model prediction"
                    }
                );
                let panels: Vec<PsdPanel> = rs
                    .iter()
                    .filter_map(|r| {
                        panel_of(r, r.kind == VerdictKind::Response && !a.response_gated)
                    })
                    .collect();
                self.files.extend(write_psd_grid(
                    out,
                    &stem,
                    &title,
                    &a.frequencies_hz,
                    &panels,
                    cols,
                )?);
                self.pictures.push((stem, title));
            }
        }
        Ok(())
    }

    /// The gust mean square / σ² charts: over the cells when no factor varies, else one
    /// against each varying factor.
    fn variance(&mut self) -> Result<()> {
        let (a, out, factors) = (self.a, self.out, &self.factors);
        let any_turb = a
            .results
            .iter()
            .any(|r| r.variance_ratio_observed.is_finite());
        if !any_turb {
            return Ok(());
        }
        if factors.is_empty() {
            let vals = vec![serde_json::Value::String("all runs".into()); a.cells.len()];
            self.files
                .extend(render!(out, "variance", (1350, 420), |area| {
                    variance::variance_chart(&area, a, "cell", &vals, &[])
                }));
            self.pictures
                .push(("variance".into(), "gust mean square / σ²".into()));
        }
        for (k, vals) in factors {
            let others: Vec<(String, Vec<serde_json::Value>)> =
                factors.iter().filter(|(o, _)| o != k).cloned().collect();
            let stem = format!("variance_vs_{k}");
            self.files.extend(render!(out, stem, (1350, 420), |area| {
                variance::variance_chart(&area, a, k, vals, &others)
            }));
            self.pictures
                .push((stem, format!("gust mean square / σ² vs {k}")));
        }
        Ok(())
    }
}
