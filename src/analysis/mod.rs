//! Analysis of a campaign dataset: ensemble statistics and verdicts against theory
//! (the cell's spectrum for the gusts, the linear model for the aircraft's response), in named
//! stages — load ([`crate::dataset::reader`]), [`applicability`], [`mod@reference`],
//! [`judge`], aggregate (here) — the `stats/*.parquet` tables
//! ([`stats_table`]) and the [`report`].
//!
//!
//! Failed-run policy (explicit and reported): runs whose status is not `completed` are
//! excluded from every statistic and counted per cell (`n_excluded`).
//! Theory applies to the gust channels of cells with `held` noise (continuous filters:
//! the ZOH-driven sampled process) or the `discrete` filter (exact samples), when the
//! output interval is a whole multiple of noise_dt; other cells get `applicable = false`.
//! Constant and discrete filters are compared at the trim airspeed, varying filters at
//! the cell's mean airspeed. Gust channels also get the start-up test (mean square over
//! the first T/N_eff seconds, docs/design/turbulence.md §3.1 test 7).
//!
//! Aircraft-response channels (V, α, β, p, q, r, θ, φ, nz) of cells driven by held noise
//! through continuous filters (Dryden, or von Kármán's modal filters), with no control
//! inputs or discrete gusts, are compared with the expected Welch estimate of the linear
//! model's response with the cell's filters ([`crate::stats::response`]), trim and start-up transient included. These verdicts are
//! informative unless [`AnalyzeOptions::gate_response`] is set, except in a linear-model
//! cell, where they always count ([`response_always_gated`]); a cell's fixed states are
//! held at trim in its theory.

pub mod applicability;
pub mod crossings;
pub mod departure;
pub mod judge;

pub mod reference;
pub mod report;

pub mod stats_table;

use crate::campaign::Campaign;
use crate::dataset::reader::Dataset;
use crate::error::{Error, Result};
use crate::stats::ensemble::CellVerdict;
use crate::stats::response::{is_response_channel, THEORY_CHANNELS};
use crate::turbulence::DrydenParams;
use crate::welch::{Welch, WelchConfig};
use judge::{judge_cell, CellRuns};
pub use stats_table::{stats_tables, write_stats};
use std::collections::BTreeMap;
use std::path::Path;

/// What a verdict judges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VerdictKind {
    /// A gust channel against Dryden theory (gates the exit status).
    Gust,
    /// An aircraft channel against the linear model's prediction (informative unless
    /// gated).
    Response,
}

impl VerdictKind {
    /// Name in outputs (`gust`, `response`).
    pub fn name(self) -> &'static str {
        match self {
            VerdictKind::Gust => "gust",
            VerdictKind::Response => "response",
        }
    }
}

impl std::fmt::Display for VerdictKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Options of `analyze`: [`AnalyzeOptions::default`] and the setters (fields may be
/// added).
#[derive(Debug, Clone, Default)]
#[non_exhaustive]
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
    /// Skip the integrity check of the dataset's parts (default: every part's size and
    /// SHA-256 are checked against its block's marker, and a damaged dataset refused).
    pub no_verify: bool,
}

impl AnalyzeOptions {
    /// Analyse a dataset whose blocks are not all committed.
    pub fn allow_partial(mut self, v: bool) -> Self {
        self.allow_partial = v;
        self
    }
    /// Judge against these turbulence parameters instead of each cell's own.
    pub fn theory_override(mut self, p: Option<DrydenParams>) -> Self {
        self.theory_override = p;
        self
    }
    /// Judge every cell against band-limited theory at its noise_dt.
    pub fn force_held_theory(mut self, v: bool) -> Self {
        self.force_held_theory = v;
        self
    }
    /// Count the aircraft-response verdicts in the overall pass.
    pub fn gate_response(mut self, v: bool) -> Self {
        self.gate_response = v;
        self
    }
    /// Skip the integrity check of the dataset's parts.
    pub fn no_verify(mut self, v: bool) -> Self {
        self.no_verify = v;
        self
    }
}

/// Verdict of one cell × gust channel.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ChannelResult {
    /// Cell.
    pub cell_index: u64,
    /// Channel (a gust `ug_mps` … or a response channel `V_mps`, `alpha_rad` …).
    pub channel: String,
    /// Gust (Dryden theory) or response (linear-model prediction).
    pub kind: VerdictKind,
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
    /// Per-step noise: the predicted mean square / σ² — with the observed one, the
    /// "effective σ² ratio" of the set-up (how far the turbulence flown is from the
    /// nominal Dryden intensity); NaN otherwise.
    pub variance_ratio_predicted: f64,
    /// von Kármán cells: the largest |ln(filter/exact)| of the realised filter's
    /// spectrum over the drawn bins, informative (the verdict judges the filters as
    /// simulated); NaN otherwise.
    pub spectrum_fit_max_abs_log: f64,
    /// A gust verdict reported but not gating (per-step noise with variable steps).
    pub informative: bool,
    /// The comparison (when applicable).
    pub verdict: Option<CellVerdict>,
    /// The level-crossing, maxima, moment and marginal-distribution judgement (gust
    /// channels with band-limited theory and a stationary start, in datasets with
    /// `crossings/`); its checks are also in `verdict`. Absent from the JSON when none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crossings: Option<crate::stats::crossings::judge::CrossingVerdict>,
    /// Theory applies to the cell but too few of its runs completed to judge it.
    pub lacks_runs: bool,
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
    pub runs_by_status: BTreeMap<crate::sim::Status, u64>,
    /// The campaign's cells (resolved settings).
    pub cells: Vec<crate::campaign::expand::Cell>,
    /// Per cell × gust channel.
    pub results: Vec<ChannelResult>,
    /// Frequencies of the PSD bins \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// Every applicable gust verdict passed (and every response verdict, when gated).
    pub pass: bool,
    /// Every applicable aircraft-response verdict passed.
    pub pass_response: bool,
    /// Whether the response verdicts count in `pass`.
    pub response_gated: bool,
    /// Why the overall verdict fails although no judged check failed: no verdict was
    /// judged at all, or a cell whose theory applies lacks completed runs. No evidence
    /// is never a pass.
    pub lacking_evidence: Vec<String>,
    /// Each nonlinear cell's departure from its linear twin per response channel
    /// (informative; [`departure`]).
    pub departures: Vec<departure::Departure>,
}

/// What every cell's judgement shares: the campaign's sampling and Welch set-up.
pub struct Frame {
    /// Welch configuration of the dataset's PSDs.
    pub cfg: WelchConfig,
    /// Bin frequencies \[Hz\].
    pub freqs: Vec<f64>,
    /// Output rate \[Hz\].
    pub fs_hz: f64,
    /// Warm-up samples skipped.
    pub skip: usize,
    /// Samples after the warm-up.
    pub n_samples: usize,
    /// Welch segments of a run.
    pub segments: usize,
    /// Channels with a theory that the dataset has PSDs of.
    pub theory: Vec<&'static str>,
    /// Samples of each cell's start-up windows ([`crate::sim::STARTUP_CHANNELS`]: u,
    /// v, w, then p, q, r — 0 where the cell has no rotational gusts).
    pub startup_samples: Vec<Option<[usize; 6]>>,
}

impl Frame {
    fn new(c: &Campaign) -> Result<Frame> {
        let cs = &c.spec.campaign;
        let cfg = c.welch_config();
        let n_samples = c.samples_after_warmup();
        Welch::new(cfg)?;
        Ok(Frame {
            cfg,
            freqs: cfg.frequencies(cs.output_rate),
            fs_hz: cs.output_rate,
            skip: c.warmup_samples(),
            n_samples,
            segments: cfg.segments(n_samples),
            theory: THEORY_CHANNELS
                .iter()
                .chain(crate::sim::ROT_CHANNELS.iter())
                .copied()
                .filter(|ch| cs.psd.channels.iter().any(|c| c == ch))
                .collect(),
            startup_samples: (0..c.n_cells())
                .map(|i| crate::campaign::startup_samples(c, i))
                .collect(),
        })
    }
}

/// Analyse the dataset in `dir`.
pub fn analyze(dir: &Path, opts: &AnalyzeOptions) -> Result<Analysis> {
    let ds = Dataset::open(dir)?;
    if !opts.no_verify {
        crate::dataset::integrity::refuse_damaged(dir)?;
    }
    let campaign = Campaign::from_manifest(&ds.manifest, &dir.join("manifest.json"))?;
    let c = &campaign;
    if !ds.is_complete() && !opts.allow_partial {
        return Err(Error::DatasetIncomplete {
            dir: dir.display().to_string(),
            committed: ds.markers.len() as u64,
            total: c.n_blocks(),
        });
    }
    let frame = Frame::new(c)?;
    let mut stat_channels: Vec<&str> = crate::sim::GUST_CHANNELS.to_vec();
    stat_channels.extend(
        frame
            .theory
            .iter()
            .filter(|c| is_response_channel(c) || crate::sim::ROT_CHANNELS.contains(c)),
    );
    if !stat_channels.contains(&"V_mps") {
        stat_channels.push("V_mps");
    }
    let runs = ds.runs(&stat_channels)?;
    let psd = ds.psds(&frame.theory)?;
    let cross = crossings::read(&ds)?;
    let mut by = BTreeMap::new();
    for r in runs.values() {
        *by.entry(r.status).or_insert(0u64) += 1;
    }
    let mut welch = Welch::new(frame.cfg)?;
    // Response theory needs the trims and the linear model; only when the dataset has a
    // response channel's PSD.
    let has_response = frame.theory.iter().any(|c| is_response_channel(c));
    let trims = if has_response {
        crate::campaign::trims(c)
    } else {
        vec![]
    };
    let mut results = vec![];
    for cell in &c.cells {
        let of_cell = |completed: bool| {
            runs.iter()
                .filter(move |(_, r)| r.cell == cell.cell_index && r.completed() == completed)
                .map(|(k, _)| *k)
        };
        let data = CellRuns {
            done: of_cell(true).collect(),
            excluded: of_cell(false).count(),
            runs: &runs,
            psd: &psd,
            crossings: &cross,
        };
        let tp = trims.get(cell.cell_index as usize);
        results.extend(judge_cell(&frame, &mut welch, opts, cell, tp, &data)?);
    }
    let all_pass = |kind: VerdictKind| {
        results
            .iter()
            .filter(|r| r.kind == kind && !r.informative)
            .filter_map(|r| r.verdict.as_ref())
            .all(|v| v.pass)
    };
    let pass_response = all_pass(VerdictKind::Response);
    let lacking_evidence = lacking_evidence(&results, &by, &frame);
    let pass = lacking_evidence.is_empty()
        && all_pass(VerdictKind::Gust)
        && (pass_response || !opts.gate_response)
        && linear_response_passes(&c.cells, &results);
    let departures = departure::departures(
        &c.cells,
        &departure::DepartureData {
            runs: &runs,
            psd: &psd,
            channels: &frame.theory,
            freqs: &frame.freqs,
            n_cells: c.n_cells(),
            common_random_numbers: c.spec.campaign.common_random_numbers,
            n_samples: frame.n_samples,
        },
    );
    Ok(Analysis {
        name: c.spec.campaign.name.clone(),
        blocks: [ds.markers.len() as u64, c.n_blocks()],
        runs_by_status: by,
        cells: c.cells.clone(),
        results,
        frequencies_hz: frame.freqs,
        pass,
        pass_response,
        response_gated: opts.gate_response,
        lacking_evidence,
        departures,
    })
}

/// Does `cell` have its response verdicts always gated? A linear-model cell, with or
/// without fixed states: there the linear theory (with the fixed states held) is exact
/// up to the integrator (docs/linear.md).
pub fn response_always_gated(cell: &crate::campaign::expand::Cell) -> bool {
    cell.model == crate::sim::ModelKind::Linear
}

/// Every response verdict of the always-gated cells passes ([`response_always_gated`]).
pub fn linear_response_passes(
    cells: &[crate::campaign::expand::Cell],
    results: &[ChannelResult],
) -> bool {
    results
        .iter()
        .filter(|r| r.kind == VerdictKind::Response)
        .filter(|r| {
            cells
                .get(r.cell_index as usize)
                .is_some_and(response_always_gated)
        })
        .filter_map(|r| r.verdict.as_ref())
        .all(|v| v.pass)
}

/// Analyse the dataset in `dir`, write its `stats/` tables into `stats_dir` (when
/// given) and its report into `report_dir`: the pictures and `index.html`, returned.
pub fn analyze_and_report(
    dir: &Path,
    opts: &AnalyzeOptions,
    stats_dir: Option<&Path>,
    report_dir: &Path,
) -> Result<(Analysis, Vec<std::path::PathBuf>)> {
    use crate::dataset::integrity::refuse_output_inside;
    if let Some(s) = stats_dir {
        refuse_output_inside(dir, s, "stats-out")?;
    }
    refuse_output_inside(dir, report_dir, "out")?;
    let an = analyze(dir, opts)?;
    if let Some(s) = stats_dir {
        write_stats(s, &an)?;
    }
    let files = report::write_report(&an, report_dir)?;
    Ok((an, files))
}

/// Why the evidence does not support a pass: no gust verdict judged (naming why), or
/// cells whose gust theory applies but whose runs did not complete.
fn lacking_evidence(
    results: &[ChannelResult],
    runs_by_status: &BTreeMap<crate::sim::Status, u64>,
    frame: &Frame,
) -> Vec<String> {
    let mut why = vec![];
    let mut lacking: Vec<u64> = results
        .iter()
        .filter(|r| r.kind == VerdictKind::Gust && r.lacks_runs)
        .map(|r| r.cell_index)
        .collect();
    lacking.dedup();
    for cell in &lacking {
        let r = results
            .iter()
            .find(|r| r.cell_index == *cell)
            .expect("a result of the cell");
        why.push(format!(
            "cell {cell}: too few completed runs to judge its gusts ({} completed, {} failed)",
            r.n_runs, r.n_excluded
        ));
    }
    let judged = results
        .iter()
        .filter(|r| r.kind == VerdictKind::Gust && r.verdict.is_some() && !r.informative)
        .count();
    if judged == 0 {
        let n_runs: u64 = runs_by_status.values().sum();
        let reason = if n_runs == 0 {
            "the dataset has no runs".to_string()
        } else if !frame
            .theory
            .iter()
            .any(|c| crate::sim::GUST_CHANNELS.contains(c))
        {
            "campaign.psd.channels has no gust channel (ug_mps, vg_mps, wg_mps)".to_string()
        } else if !lacking.is_empty() {
            "no cell has enough completed runs".to_string()
        } else if results.iter().any(|r| r.informative && r.verdict.is_some()) {
            "only informative verdicts (per-step noise with variable steps has no exact theory)"
                .to_string()
        } else {
            "no cell has a gust theory (see each channel's note)".to_string()
        };
        why.push(format!("no gust verdict was judged: {reason}"));
    }
    why
}
