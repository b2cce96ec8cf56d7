//! `analyze`: ensemble statistics of a campaign dataset against Dryden theory.
//!
//! Failed-run policy (explicit and reported): runs whose status is not `completed` are
//! excluded from every statistic and counted per cell (`n_excluded`).
//! Theory applies to the gust channels of cells with `held` noise (continuous filters:
//! the ZOH-driven sampled process) or the `discrete` filter (exact samples), when the
//! output interval is a whole multiple of noise_dt; other cells get `applicable = false`.
//! Constant and discrete filters are compared at the trim airspeed, varying filters at
//! the cell's mean airspeed. Gust channels also get the start-up test (mean square over
//! the first T/N_eff seconds, TURBULENCE.md §3.1 test 7).
//!
//! Aircraft-response channels (V, α, β, p, q, r, θ, φ, nz) of cells driven by held noise
//! through continuous filters, with no control inputs or discrete gusts, are compared
//! with the expected Welch estimate of the linear model's response
//! ([`crate::stats::response`]), trim and start-up transient included. These verdicts are
//! informative unless [`AnalyzeOptions::gate_response`] is set.

use super::{committed_blocks, Campaign};
use crate::error::{Error, Result};
use crate::sim::{FilterStart, FilterVariant, NoiseMode};
use crate::stats::ensemble::{compare, CellSeries, CellVerdict, Reference, Startup, Tolerances};
use crate::stats::response::{is_response_channel, ResponseModel, THEORY_CHANNELS};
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
    /// Count the aircraft-response verdicts in the overall pass (default: informative).
    pub gate_response: bool,
}

/// Verdict of one cell × gust channel.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ChannelResult {
    /// Cell.
    pub cell_index: u64,
    /// Channel (a gust `ug_mps` … or a response channel `V_mps`, `alpha_rad` …).
    pub channel: String,
    /// `gust` (Dryden theory) or `response` (linear-model prediction).
    pub kind: String,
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
    /// Continuous stationary theory per bin: Φ(f) for gusts, |G(jω)|²Φ for responses.
    #[serde(skip)]
    pub continuous: Vec<f64>,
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
    /// The campaign's cells (resolved settings).
    pub cells: Vec<super::expand::Cell>,
    /// Per cell × gust channel.
    pub results: Vec<ChannelResult>,
    /// Frequencies of the PSD bins [Hz].
    pub frequencies_hz: Vec<f64>,
    /// Every applicable gust verdict passed (and every response verdict, when gated).
    pub pass: bool,
    /// Every applicable aircraft-response verdict passed.
    pub pass_response: bool,
    /// Whether the response verdicts count in `pass`.
    pub response_gated: bool,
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
    startup: [f64; 3],                   // ug, vg, wg mean square over the start-up window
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
    // Channels with a theory that the dataset has PSDs of.
    let theory: Vec<&str> = THEORY_CHANNELS
        .iter()
        .copied()
        .filter(|ch| cs.psd.channels.iter().any(|c| c == ch))
        .collect();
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
                        let mut startup = [f64::NAN; 3];
                        for (a, g) in gusts.iter().enumerate() {
                            startup[a] =
                                col::<Float64Array>(b, &format!("{g}_ms_startup"))?.value(i);
                        }
                        runs.insert(
                            ri.value(i),
                            RunInfo {
                                cell: ci.value(i),
                                completed: st.value(i) == "completed",
                                status: st.value(i).to_string(),
                                stats,
                                startup,
                            },
                        );
                    }
                } else if part.starts_with("psd/") {
                    let ri = col::<UInt64Array>(b, "run_index")?;
                    let ch = col::<StringArray>(b, "channel")?;
                    let p = col::<Float64Array>(b, "psd")?;
                    for i in 0..b.num_rows() {
                        if !theory.contains(&ch.value(i)) {
                            continue;
                        }
                        // Bins are written in frequency order.
                        psd.entry((ri.value(i), ch.value(i).to_string()))
                            .or_default()
                            .push(p.value(i));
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
    // Response theory needs the trims and the linear model; only when the dataset has a
    // response channel's PSD.
    let has_response = theory.iter().any(|c| is_response_channel(c));
    let trims = if has_response {
        super::trims(&c)
    } else {
        vec![]
    };
    let mut results = vec![];
    for cell in &c.cells {
        let done: Vec<u64> = runs
            .iter()
            .filter(|(_, r)| r.cell == cell.cell_index && r.completed)
            .map(|(k, _)| *k)
            .collect();
        let excluded = runs
            .values()
            .filter(|r| r.cell == cell.cell_index && !r.completed)
            .count();
        let turb = cell.run.turbulence.as_ref();
        // Why theory does not apply to this cell, if it does not (all channels).
        let mut why_not: Option<String> = None;
        let mut mstep = 0usize;
        let mut model = SampledModel::Zoh;
        match turb {
            None => why_not = Some("no turbulence".into()),
            Some(t) => {
                let noise = if opts.force_held_theory {
                    NoiseMode::Held
                } else {
                    t.noise
                };
                match (t.filter, noise) {
                    (FilterVariant::Discrete, _) => model = SampledModel::Exact,
                    (_, NoiseMode::Held) => model = SampledModel::Zoh,
                    _ => {
                        why_not = Some(format!(
                            "noise '{}' has no band-limited theory (intensity depends on the step)",
                            t.noise.name()
                        ))
                    }
                }
                let ratio = (1.0 / fs) / t.noise_dt_s;
                mstep = ratio.round() as usize;
                if why_not.is_none() && (mstep < 1 || (ratio - mstep as f64).abs() > 1e-9) {
                    why_not = Some(format!(
                        "output interval {} s is not a multiple of noise_dt {} s",
                        1.0 / fs,
                        t.noise_dt_s
                    ));
                }
                if why_not.is_none() && done.len() < 2 {
                    why_not = Some("fewer than 2 completed runs".into());
                }
            }
        }
        // The linear response model (aircraft channels), when it applies.
        let mut response: Option<ResponseModel> = None;
        let mut response_note = String::new();
        if let (None, Some(t), true) = (&why_not, turb, has_response) {
            if t.filter == FilterVariant::Discrete {
                response_note =
                    "the discrete filter's interpolated gust has no linear-response theory here"
                        .into();
            } else if !cell.run.inputs.is_empty() || !cell.run.gusts.is_empty() {
                response_note =
                    "control inputs or discrete gusts: the response is not turbulence alone".into();
            } else {
                match &trims[cell.cell_index as usize] {
                    Ok(tp) => {
                        let m = crate::model::Beaver {
                            betadot_mode: cell.run.betadot_mode,
                        };
                        let lin =
                            crate::linearize::linearize(&m, &tp.x.to_vector(), &tp.u.to_vector());
                        let params = opts.theory_override.unwrap_or(t.params);
                        response = Some(ResponseModel::new(&lin, &params, cell.speed_mps));
                        if t.filter == FilterVariant::Varying {
                            response_note = "varying filter: response theory uses the coefficients at the trim airspeed".into();
                        }
                    }
                    Err(e) => response_note = format!("trim failed: {e}"),
                }
            }
        }
        let response_expected = match &response {
            Some(rm) => {
                let chans: Vec<&str> = theory
                    .iter()
                    .copied()
                    .filter(|c| is_response_channel(c))
                    .collect();
                let t = turb.expect("response implies turbulence");
                let e = rm
                    .expected_welch(
                        &chans,
                        t.noise_dt_s,
                        mstep,
                        skip,
                        n_samples,
                        t.start == FilterStart::Stationary,
                        &mut welch,
                    )
                    .ok_or_else(|| Error::Output("response theory: no Welch segment".into()))?;
                chans
                    .into_iter()
                    .map(String::from)
                    .zip(e)
                    .collect::<BTreeMap<String, Vec<f64>>>()
            }
            None => BTreeMap::new(),
        };
        for ch in &theory {
            let gust_axis = gusts.iter().position(|g| g == ch);
            let mut res = ChannelResult {
                cell_index: cell.cell_index,
                channel: ch.to_string(),
                kind: if gust_axis.is_some() {
                    "gust"
                } else {
                    "response"
                }
                .into(),
                n_runs: done.len(),
                n_excluded: excluded,
                applicable: false,
                note: why_not.clone().unwrap_or_default(),
                v_theory_mps: f64::NAN,
                variance_ratio_observed: f64::NAN,
                verdict: None,
                expected: vec![],
                continuous: vec![],
            };
            let psds: Vec<Vec<f64>> = done
                .iter()
                .filter_map(|k| psd.get(&(*k, ch.to_string())).cloned())
                .collect();
            if psds.len() != done.len() {
                return Err(Error::Output(format!(
                    "cell {}: {} completed runs but {} PSDs of {ch}",
                    cell.cell_index,
                    done.len(),
                    psds.len()
                )));
            }
            // Per-run mean and mean square of a gust (its variance and mean tests, and the
            // observed variance ratio of every turbulent cell).
            let (series_means, series_ms): (Vec<f64>, Vec<f64>) = if gust_axis.is_some() {
                done.iter()
                    .map(|k| {
                        let (m, v) = runs[k].stats[*ch];
                        (m, v + m * m)
                    })
                    .unzip()
            } else {
                (vec![], vec![])
            };
            if let (Some(a), Some(t)) = (gust_axis, turb) {
                if !done.is_empty() {
                    let s2 = t.params.sigma()[a].powi(2);
                    res.variance_ratio_observed =
                        series_ms.iter().sum::<f64>() / done.len() as f64 / s2;
                }
            }
            if why_not.is_some() {
                results.push(res);
                continue;
            }
            let t = turb.expect("theory implies turbulence");
            let params = opts.theory_override.unwrap_or(t.params);
            let series = CellSeries {
                means: &series_means,
                mean_squares: &series_ms,
                psds: &psds,
                n_samples,
                segments,
            };
            let verdict = if let Some(a) = gust_axis {
                let v = if t.filter == FilterVariant::Varying {
                    done.iter().map(|k| runs[k].stats["V_mps"].0).sum::<f64>() / done.len() as f64
                } else {
                    cell.speed_mps
                };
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
                let startup_ms: Vec<f64> = done.iter().map(|k| runs[k].startup[a]).collect();
                let n0 = super::startup_samples(&c, cell.cell_index).map_or(0, |n| n[a]);
                let startup =
                    (n0 > 0 && n0 <= n_samples && startup_ms.iter().all(|x| x.is_finite()))
                        .then_some(Startup {
                            mean_squares: &startup_ms,
                            expected: r[0],
                            n: n0,
                        });
                let reference = Reference {
                    r: Some(&r),
                    expected: &expected,
                    sigma: params.sigma()[a],
                    startup,
                    tol: Tolerances::GUST,
                };
                res.v_theory_mps = v;
                res.continuous = freqs
                    .iter()
                    .map(|&f| crate::turbulence::spectra::psd_per_hz(&params, axis, f, v))
                    .collect();
                let verdict = compare(&series, &reference, &welch);
                res.expected = expected;
                verdict
            } else {
                let (Some(rm), Some(expected)) = (&response, response_expected.get(*ch)) else {
                    res.note = response_note.clone();
                    results.push(res);
                    continue;
                };
                res.note = response_note.clone();
                let reference = Reference {
                    r: None,
                    expected,
                    sigma: f64::NAN,
                    startup: None,
                    tol: Tolerances::RESPONSE,
                };
                res.v_theory_mps = cell.speed_mps;
                res.continuous = freqs
                    .iter()
                    .map(|&f| rm.continuous_psd(ch, f).unwrap_or(f64::NAN))
                    .collect();
                res.expected = expected.clone();
                compare(&series, &reference, &welch)
            };
            res.applicable = true;
            res.verdict = Some(verdict);
            results.push(res);
        }
    }
    let all_pass = |kind: &str| {
        results
            .iter()
            .filter(|r| r.kind == kind)
            .filter_map(|r| r.verdict.as_ref())
            .all(|v| v.pass)
    };
    let pass_response = all_pass("response");
    let pass = all_pass("gust") && (pass_response || !opts.gate_response);
    Ok(Analysis {
        name: cs.name.clone(),
        blocks: [markers.len() as u64, c.n_blocks()],
        runs_by_status: by,
        cells: c.cells.clone(),
        results,
        frequencies_hz: freqs,
        pass,
        pass_response,
        response_gated: opts.gate_response,
    })
}

/// Write `stats/verdicts.parquet` (one row per cell × channel × check) and
/// `stats/ensemble_psd.parquet` (cell, channel, frequency, mean PSD, band, theory).
pub fn write_stats(dir: &Path, a: &Analysis) -> Result<()> {
    use super::table::{Col, Table};
    let mut t = Table::default();
    let mut kind = vec![];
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
                kind.push(r.kind.clone());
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
    t.push("kind", Col::Str(kind));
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
    let mut cont = vec![];
    let mut kind = vec![];
    for r in &a.results {
        if let Some(v) = &r.verdict {
            for (j, fr) in a.frequencies_hz.iter().enumerate() {
                cell.push(r.cell_index);
                ch.push(r.channel.clone());
                kind.push(r.kind.clone());
                f.push(*fr);
                pm.push(v.psd_mean[j]);
                lo.push(v.band_lo * r.expected[j]);
                hi.push(v.band_hi * r.expected[j]);
                th.push(r.expected[j]);
                cont.push(r.continuous.get(j).copied().unwrap_or(f64::NAN));
            }
        }
    }
    t.push("cell_index", Col::U64(cell));
    t.push("channel", Col::Str(ch));
    t.push("kind", Col::Str(kind));
    t.push("frequency_hz", Col::F64(f));
    t.push("psd_mean", Col::F64(pm));
    t.push("band99_lo", Col::F64(lo));
    t.push("band99_hi", Col::F64(hi));
    t.push("psd_expected", Col::F64(th));
    t.push("psd_continuous", Col::F64(cont));
    let (schema, batch) = t.batch()?;
    crate::output::write_batches(
        &dir.join("stats/ensemble_psd.parquet"),
        schema,
        &[batch],
        &[],
    )
}
