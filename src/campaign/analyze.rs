//! `analyze`: ensemble statistics of a campaign dataset against Dryden theory.
//!
//! Failed-run policy (explicit and reported): runs whose status is not `completed` are
//! excluded from every statistic and counted per cell (`n_excluded`).
//! Theory applies to the gust channels of cells with `held` noise (continuous filters:
//! the ZOH-driven sampled process) or the `discrete` filter (exact samples), when the
//! output interval is a whole multiple of noise_dt; other cells get `applicable = false`.
//! Constant and discrete filters are compared at the trim airspeed, varying filters at
//! the cell's mean airspeed.

use super::{committed_blocks, Campaign};
use crate::error::{Error, Result};
use crate::sim::{FilterVariant, NoiseMode};
use crate::stats::ensemble::{compare, CellSeries, CellVerdict};
use crate::stats::{Welch, WelchConfig};
use crate::turbulence::spectra::{sampled_autocovariance, SampledModel};
use crate::turbulence::{Axis, DrydenParams};
use arrow_array::{Array, Float64Array, StringArray, UInt64Array};
use std::collections::BTreeMap;
use std::path::Path;

/// Options of `analyze`.
#[derive(Debug, Clone, Default)]
pub struct AnalyzeOptions {
    /// Analyse a dataset whose blocks are not all committed.
    pub allow_partial: bool,
    /// Replace each cell's turbulence parameters by these when computing theory
    /// (to check data against a model other than the one that generated it).
    pub theory_override: Option<DrydenParams>,
    /// Judge every cell against band-limited (held-noise) theory at its noise_dt, whatever
    /// its noise mode — to test a generator that claims to be band-limited.
    pub force_held_theory: bool,
}

/// Verdict of one cell × gust channel.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ChannelResult {
    /// Cell.
    pub cell_index: u64,
    /// Channel (`ug_mps`, `vg_mps`, `wg_mps`).
    pub channel: String,
    /// Completed runs used.
    pub n_runs: usize,
    /// Runs excluded (not completed).
    pub n_excluded: usize,
    /// Theory applies to this cell.
    pub applicable: bool,
    /// Why not, when it does not.
    pub note: String,
    /// Airspeed the theory is evaluated at [m/s].
    pub v_theory_mps: f64,
    /// Ensemble-mean mean square / σ² of the cell's parameters (every turbulent cell,
    /// with or without applicable theory; e.g. the per-step noise studies).
    pub variance_ratio_observed: f64,
    /// The comparison (when applicable).
    pub verdict: Option<CellVerdict>,
    /// Expected Welch estimate per bin (when applicable).
    #[serde(skip)]
    pub expected: Vec<f64>,
}

/// Everything `analyze` computed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Analysis {
    /// Campaign name.
    pub name: String,
    /// Committed / total blocks.
    pub blocks: [u64; 2],
    /// Runs by status over the dataset.
    pub runs_by_status: BTreeMap<String, u64>,
    /// Per cell × gust channel.
    pub results: Vec<ChannelResult>,
    /// Frequencies of the PSD bins [Hz].
    pub frequencies_hz: Vec<f64>,
    /// Every applicable verdict passed.
    pub pass: bool,
}

fn col<'a, T: 'static>(b: &'a arrow_array::RecordBatch, name: &str) -> Result<&'a T> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| Error::Output(format!("column {name} missing or of the wrong type")))
}

struct RunInfo {
    cell: u64,
    completed: bool,
    status: String,
    stats: BTreeMap<String, (f64, f64)>, // channel → (mean, var)
}

/// Analyse the dataset in `dir`.
pub fn analyze(dir: &Path, opts: &AnalyzeOptions) -> Result<Analysis> {
    let mpath = dir.join("manifest.json");
    let text = std::fs::read_to_string(&mpath).map_err(|e| Error::Io {
        path: mpath.display().to_string(),
        source: e,
    })?;
    let manifest: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::Output(format!("{}: {e}", mpath.display())))?;
    let raw = manifest["spec_as_given"]
        .as_str()
        .ok_or_else(|| Error::Output(format!("{}: no spec_as_given", mpath.display())))?;
    let c = Campaign::parse(raw, manifest["spec_file"].as_str().unwrap_or("spec"))?;
    let markers = committed_blocks(dir)?;
    if markers.len() as u64 != c.n_blocks() && !opts.allow_partial {
        return Err(Error::Spec(format!(
            "{}: dataset incomplete: {}/{} blocks committed (run the campaign again with --resume, or analyze with --allow-partial)",
            dir.display(),
            markers.len(),
            c.n_blocks()
        )));
    }
    let cs = &c.spec.campaign;
    let gusts = ["ug_mps", "vg_mps", "wg_mps"];
    // runs/
    let mut runs: BTreeMap<u64, RunInfo> = BTreeMap::new();
    let mut psd: BTreeMap<(u64, String), Vec<f64>> = BTreeMap::new();
    for m in markers.values() {
        for part in &m.parts {
            let (batches, _) = crate::output::read_parquet(&dir.join(part))?;
            for b in &batches {
                if part.starts_with("runs/") {
                    let ri = col::<UInt64Array>(b, "run_index")?;
                    let ci = col::<UInt64Array>(b, "cell_index")?;
                    let st = col::<StringArray>(b, "status")?;
                    for i in 0..b.num_rows() {
                        let mut stats = BTreeMap::new();
                        for g in gusts.iter().chain(["V_mps"].iter()) {
                            let mean = col::<Float64Array>(b, &format!("{g}_mean"))?.value(i);
                            let var = col::<Float64Array>(b, &format!("{g}_var"))?.value(i);
                            stats.insert(g.to_string(), (mean, var));
                        }
                        runs.insert(
                            ri.value(i),
                            RunInfo {
                                cell: ci.value(i),
                                completed: st.value(i) == "completed",
                                status: st.value(i).to_string(),
                                stats,
                            },
                        );
                    }
                } else if part.starts_with("psd/") {
                    let ri = col::<UInt64Array>(b, "run_index")?;
                    let ch = col::<StringArray>(b, "channel")?;
                    let f = col::<Float64Array>(b, "frequency_hz")?;
                    let p = col::<Float64Array>(b, "psd")?;
                    for i in 0..b.num_rows() {
                        if !gusts.contains(&ch.value(i)) {
                            continue;
                        }
                        let _ = f.value(i); // bins are written in frequency order
                        let e = psd
                            .entry((ri.value(i), ch.value(i).to_string()))
                            .or_default();
                        e.push(p.value(i));
                    }
                }
            }
        }
    }
    let mut by = BTreeMap::new();
    for r in runs.values() {
        *by.entry(r.status.clone()).or_insert(0u64) += 1;
    }
    let cfg = WelchConfig {
        nperseg: cs.psd.nperseg,
        noverlap: (cs.psd.overlap * cs.psd.nperseg as f64).round() as usize,
    };
    let mut welch = Welch::new(cfg)?;
    let freqs = cfg.frequencies(cs.output_rate);
    let skip = (cs.warmup * cs.output_rate).ceil() as usize;
    let n_samples = (cs.duration * cs.output_rate + 1e-9).floor() as usize + 1 - skip;
    let segments = cfg.segments(n_samples);
    let fs = cs.output_rate;
    let mut results = vec![];
    for cell in &c.cells {
        let members: Vec<(&u64, &RunInfo)> = runs
            .iter()
            .filter(|(_, r)| r.cell == cell.cell_index)
            .collect();
        let done: Vec<u64> = members
            .iter()
            .filter(|(_, r)| r.completed)
            .map(|(k, _)| **k)
            .collect();
        let excluded = members.len() - done.len();
        let turb = cell.run.turbulence.as_ref();
        for (a, g) in gusts.iter().enumerate() {
            let mut res = ChannelResult {
                cell_index: cell.cell_index,
                channel: g.to_string(),
                n_runs: done.len(),
                n_excluded: excluded,
                applicable: false,
                note: String::new(),
                v_theory_mps: f64::NAN,
                variance_ratio_observed: f64::NAN,
                verdict: None,
                expected: vec![],
            };
            let Some(t) = turb else {
                res.note = "no turbulence".into();
                results.push(res);
                continue;
            };
            if !done.is_empty() {
                let s2 = t.params.sigma()[a].powi(2);
                res.variance_ratio_observed = done
                    .iter()
                    .map(|k| runs[k].stats[*g].1 + runs[k].stats[*g].0.powi(2))
                    .sum::<f64>()
                    / done.len() as f64
                    / s2;
            }
            let noise = if opts.force_held_theory {
                NoiseMode::Held
            } else {
                t.noise
            };
            let model = match (t.filter, noise) {
                (FilterVariant::Discrete, _) => SampledModel::Exact,
                (_, NoiseMode::Held) => SampledModel::Zoh,
                _ => {
                    res.note = format!(
                        "noise '{}' has no band-limited theory (intensity depends on the step)",
                        t.noise.name()
                    );
                    results.push(res);
                    continue;
                }
            };
            let ratio = (1.0 / fs) / t.noise_dt_s;
            let mstep = ratio.round() as usize;
            if mstep < 1 || (ratio - mstep as f64).abs() > 1e-9 {
                res.note = format!(
                    "output interval {} s is not a multiple of noise_dt {} s",
                    1.0 / fs,
                    t.noise_dt_s
                );
                results.push(res);
                continue;
            }
            if done.len() < 2 {
                res.note = "fewer than 2 completed runs".into();
                results.push(res);
                continue;
            }
            let v = if t.filter == FilterVariant::Varying {
                done.iter().map(|k| runs[k].stats["V_mps"].0).sum::<f64>() / done.len() as f64
            } else {
                cell.speed_mps
            };
            let params = opts.theory_override.unwrap_or(t.params);
            let axis = Axis::ALL[a];
            let r_fine = sampled_autocovariance(
                &params,
                axis,
                v,
                t.noise_dt_s,
                model,
                cfg.nperseg.max(n_samples) * mstep,
            );
            let r: Vec<f64> = r_fine.iter().step_by(mstep).copied().collect();
            let expected = welch.expected(&r, fs)?;
            let means: Vec<f64> = done.iter().map(|k| runs[k].stats[*g].0).collect();
            let mean_squares: Vec<f64> = done
                .iter()
                .map(|k| runs[k].stats[*g].1 + runs[k].stats[*g].0.powi(2))
                .collect();
            let psds: Vec<Vec<f64>> = done
                .iter()
                .filter_map(|k| psd.get(&(*k, g.to_string())).cloned())
                .collect();
            if psds.len() != done.len() {
                return Err(Error::Output(format!(
                    "cell {}: {} completed runs but {} PSDs of {g}",
                    cell.cell_index,
                    done.len(),
                    psds.len()
                )));
            }
            let series = CellSeries {
                means: &means,
                mean_squares: &mean_squares,
                psds: &psds,
                n_samples,
                segments,
            };
            let verdict = compare(&series, &r, &expected, params.sigma()[a], &welch);
            res.applicable = true;
            res.v_theory_mps = v;
            res.verdict = Some(verdict);
            res.expected = expected;
            results.push(res);
        }
    }
    let pass = results
        .iter()
        .filter_map(|r| r.verdict.as_ref())
        .all(|v| v.pass);
    Ok(Analysis {
        name: cs.name.clone(),
        blocks: [markers.len() as u64, c.n_blocks()],
        runs_by_status: by,
        results,
        frequencies_hz: freqs,
        pass,
    })
}

/// Write `stats/verdicts.parquet` (one row per cell × channel × check) and
/// `stats/ensemble_psd.parquet` (cell, channel, frequency, mean PSD, band, theory).
pub fn write_stats(dir: &Path, a: &Analysis) -> Result<()> {
    use super::table::{Col, Table};
    let mut t = Table::default();
    let (mut cell, mut ch, mut name, mut val, mut se, mut lim, mut pass, mut nr, mut ne) = (
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
    );
    for r in &a.results {
        if let Some(v) = &r.verdict {
            for c in v
                .checks
                .iter()
                .chain(std::iter::once(&crate::stats::ensemble::Check {
                    name: "overall".into(),
                    value: f64::NAN,
                    se: f64::NAN,
                    limit: f64::NAN,
                    pass: v.pass,
                }))
            {
                cell.push(r.cell_index);
                ch.push(r.channel.clone());
                name.push(c.name.clone());
                val.push(c.value);
                se.push(c.se);
                lim.push(c.limit);
                pass.push(if c.pass { "pass" } else { "fail" }.to_string());
                nr.push(r.n_runs as u64);
                ne.push(r.n_excluded as u64);
            }
        }
    }
    t.push("cell_index", Col::U64(cell));
    t.push("channel", Col::Str(ch));
    t.push("statistic", Col::Str(name));
    t.push("value", Col::F64(val));
    t.push("se", Col::F64(se));
    t.push("limit", Col::F64(lim));
    t.push("verdict", Col::Str(pass));
    t.push("n_runs", Col::U64(nr));
    t.push("n_excluded", Col::U64(ne));
    let (schema, batch) = t.batch()?;
    crate::output::write_batches(&dir.join("stats/verdicts.parquet"), schema, &[batch], &[])?;
    let mut t = Table::default();
    let (mut cell, mut ch, mut f, mut pm, mut lo, mut hi, mut th) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    for r in &a.results {
        if let Some(v) = &r.verdict {
            for (j, fr) in a.frequencies_hz.iter().enumerate() {
                cell.push(r.cell_index);
                ch.push(r.channel.clone());
                f.push(*fr);
                pm.push(v.psd_mean[j]);
                lo.push(v.band_lo * r.expected[j]);
                hi.push(v.band_hi * r.expected[j]);
                th.push(r.expected[j]);
            }
        }
    }
    t.push("cell_index", Col::U64(cell));
    t.push("channel", Col::Str(ch));
    t.push("frequency_hz", Col::F64(f));
    t.push("psd_mean", Col::F64(pm));
    t.push("band99_lo", Col::F64(lo));
    t.push("band99_hi", Col::F64(hi));
    t.push("psd_expected", Col::F64(th));
    let (schema, batch) = t.batch()?;
    crate::output::write_batches(
        &dir.join("stats/ensemble_psd.parquet"),
        schema,
        &[batch],
        &[],
    )
}
