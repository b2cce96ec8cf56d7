//! Judge: one cell's channels against their reference, with the statistics and the
//! tolerance rule of [`crate::stats::ensemble`].

use super::applicability::{
    gust_applicability, response_applicability, GustTheory, NoResponseTheory, NotApplicable,
};
use super::reference::{
    exact_psd, fit_max_abs_log, fixed_state_of, gust_reference, response_reference,
    rotational_reference, RotTheory,
};
use super::{AnalyzeOptions, ChannelResult, Frame, VerdictKind};
use crate::campaign::expand::Cell;
use crate::dataset::reader::RunSummary;
use crate::error::{Error, Result};
use crate::sim::{FilterStart, FilterVariant, GUST_CHANNELS};
use crate::stats::ensemble::{compare, CellSeries, Reference, Startup, Tolerances};
use crate::stats::response::{is_response_channel, ResponseModel};
use crate::trim::TrimPoint;
use crate::turbulence::per_step::{sample_variance, PerStepProcess};
use crate::turbulence::rotational::{filter_state_space, RotAxis};
use crate::turbulence::spectra::autocovariance;
use crate::turbulence::von_karman::{self, ModalFilter};
use crate::turbulence::{Axis, Spectrum};
use crate::welch::Welch;
use std::collections::BTreeMap;

/// Largest |ln(filter/exact)| a von Kármán cell's filters may have over the drawn bins
/// (issue 20's target; the shipped fit reaches 0.0146, docs/turbulence-von-karman.md).
pub const VK_FIT_LIMIT: f64 = 0.10;

/// The runs of one cell, as read.
pub struct CellRuns<'a> {
    /// Completed runs' indices.
    pub done: Vec<u64>,
    /// Runs excluded (not completed).
    pub excluded: usize,
    /// Every run's summary.
    pub runs: &'a BTreeMap<u64, RunSummary>,
    /// PSDs by (run, channel).
    pub psd: &'a BTreeMap<(u64, String), Vec<f64>>,
    /// Crossing statistics by (run, channel) (None: a dataset without `crossings/`).
    pub crossings: &'a super::crossings::CrossingRows,
}

/// Every theory channel of `cell`: its result, judged where theory applies.
pub fn judge_cell(
    frame: &Frame,
    welch: &mut Welch,
    opts: &AnalyzeOptions,
    cell: &Cell,
    trim_point: Option<&crate::error::Result<TrimPoint>>,
    data: &CellRuns,
) -> Result<Vec<ChannelResult>> {
    let applies = gust_applicability(cell, frame.fs_hz, data.done.len(), opts.force_held_theory);
    // The linear response model (aircraft channels), when it applies.
    let (response, response_note) = response_for(frame, welch, opts, cell, trim_point, &applies)?;
    let job = CellJob {
        frame,
        opts,
        cell,
        data,
        applies,
        response,
        response_note,
    };
    let mut results = vec![];
    for ch in &frame.theory {
        results.push(job.channel(welch, ch)?);
    }
    Ok(results)
}

/// A linear response model and the expected Welch estimate of each of its channels.
type ResponseTheory = (ResponseModel, BTreeMap<String, Vec<f64>>);

/// What every channel of one cell's judgement shares.
struct CellJob<'a> {
    frame: &'a Frame,
    opts: &'a AnalyzeOptions,
    cell: &'a Cell,
    data: &'a CellRuns<'a>,
    /// Which gust theory applies, or why none does.
    applies: std::result::Result<GustTheory, NotApplicable>,
    /// The response theory, when it applies, else why not (`response_note`).
    response: Option<ResponseTheory>,
    response_note: String,
}

impl CellJob<'_> {
    /// Channel `ch`'s result: judged where its theory applies, else with the reason.
    fn channel(&self, welch: &mut Welch, ch: &str) -> Result<ChannelResult> {
        let (cell, data) = (self.cell, self.data);
        let gust_axis = GUST_CHANNELS.iter().position(|g| *g == ch);
        let rot_axis = RotAxis::of_channel(ch);
        let mut res = self.blank(ch, gust_axis.is_some() || rot_axis.is_some());
        let psds = self.psds(ch)?;
        if rot_axis.is_some() && !cell.rotational {
            res.note = "the cell has no rotational gusts (turbulence.rotational = false): its channel is zero".into();
            res.lacks_runs = false;
            return Ok(res);
        }
        // Per-run mean and mean square of a gust (its variance and mean tests, and the
        // observed variance ratio of every turbulent cell).
        let (series_means, series_ms): (Vec<f64>, Vec<f64>) =
            if gust_axis.is_some() || rot_axis.is_some() {
                data.done
                    .iter()
                    .map(|k| {
                        let (m, v) = data.runs[k].stats[ch];
                        (m, v + m * m)
                    })
                    .unzip()
            } else {
                (vec![], vec![])
            };
        if let (Some(a), Some(t)) = (gust_axis, cell.run.turbulence.as_ref()) {
            if !data.done.is_empty() {
                let s2 = t.params.sigma()[a].powi(2);
                res.variance_ratio_observed =
                    series_ms.iter().sum::<f64>() / data.done.len() as f64 / s2;
            }
        }
        let Ok(a) = self.applies else {
            return Ok(res);
        };
        if a == GustTheory::PerStepVariable
            && gust_axis.is_some_and(|g| {
                data.done
                    .iter()
                    .any(|k| !data.runs[k].predicted[g].is_finite())
            })
        {
            res.note = NotApplicable::NoPrediction.to_string();
            return Ok(res);
        }
        let series = CellSeries {
            means: &series_means,
            mean_squares: &series_ms,
            psds: &psds,
            n_samples: self.frame.n_samples,
            segments: self.frame.segments,
        };
        let (frame, opts) = (self.frame, self.opts);
        let verdict = match (gust_axis, rot_axis) {
            (Some(axis), _) => {
                judge_gust(frame, welch, opts, cell, data, a, axis, &series, &mut res)?
            }
            (None, Some(rot)) => {
                let Some(theory) = self.rot_theory(a) else {
                    res.note = "per-step noise with variable steps: the runs keep predicted mean squares of u, v, w only, none of the rotational gusts; no theory".into();
                    return Ok(res);
                };
                judge_rotational(
                    frame, welch, opts, cell, data, theory, rot, &series, &mut res,
                )?
            }
            (None, None) => match self.judge_response(welch, ch, &series, &mut res) {
                Some(v) => v,
                None => return Ok(res),
            },
        };
        res.applicable = true;
        res.verdict = Some(verdict);
        Ok(res)
    }

    /// The result of channel `ch` before any judgement (a gust or a response channel).
    fn blank(&self, ch: &str, gust: bool) -> ChannelResult {
        ChannelResult {
            cell_index: self.cell.cell_index,
            channel: ch.to_string(),
            kind: if gust {
                VerdictKind::Gust
            } else {
                VerdictKind::Response
            },
            n_runs: self.data.done.len(),
            n_excluded: self.data.excluded,
            applicable: false,
            note: self
                .applies
                .as_ref()
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default(),
            v_theory_mps: f64::NAN,
            variance_ratio_observed: f64::NAN,
            variance_ratio_predicted: f64::NAN,
            spectrum_fit_max_abs_log: f64::NAN,
            informative: false,
            verdict: None,
            crossings: None,
            lacks_runs: matches!(self.applies, Err(NotApplicable::TooFewRuns)),
            expected: vec![],
            continuous: vec![],
        }
    }

    /// The PSD of `ch` of every completed run; a run without one is an error.
    fn psds(&self, ch: &str) -> Result<Vec<Vec<f64>>> {
        let data = self.data;
        let psds: Vec<Vec<f64>> = data
            .done
            .iter()
            .filter_map(|k| data.psd.get(&(*k, ch.to_string())).cloned())
            .collect();
        if psds.len() != data.done.len() {
            return Err(Error::Content {
                path: None,
                what: format!(
                    "cell {}: {} completed runs but {} PSDs of {ch}",
                    self.cell.cell_index,
                    data.done.len(),
                    psds.len()
                ),
            });
        }
        Ok(psds)
    }

    /// The rotational gusts' theory of gust theory `a` (none for per-step noise with
    /// variable steps: the runs predict u, v, w only).
    fn rot_theory(&self, a: GustTheory) -> Option<RotTheory> {
        let t = self
            .cell
            .run
            .turbulence
            .as_ref()
            .expect("applies: turbulent");
        match a {
            GustTheory::BandLimited(applies) => Some(RotTheory::Held {
                applies,
                noise_dt_s: t.noise_dt_s,
            }),
            GustTheory::PerStepFixed { h_s, mstep, scaled } => Some(RotTheory::PerStepFixed {
                h_s,
                mstep,
                scaled,
                stationary: t.start == FilterStart::Stationary,
            }),
            GustTheory::PerStepVariable => None,
        }
    }

    /// An aircraft channel against the linear response theory; none (the reason in
    /// `res.note`) where it has none.
    fn judge_response(
        &self,
        welch: &mut Welch,
        ch: &str,
        series: &CellSeries,
        res: &mut ChannelResult,
    ) -> Option<crate::stats::ensemble::CellVerdict> {
        res.note = self.response_note.clone();
        if let Some(state) = fixed_state_of(self.cell, ch) {
            res.note = format!("state {state} is fixed: a constant, no spectrum");
            return None;
        }
        let (rm, expected) = self
            .response
            .as_ref()
            .and_then(|(rm, e)| e.get(ch).map(|e| (rm, e)))?;
        if rm.reaches(ch) == Some(false) {
            res.note = "no path from the turbulence to this channel with the cell's fixed states held: the linear theory predicts a constant".into();
            return None;
        }
        debug_assert!(is_response_channel(ch));
        let reference = Reference {
            r: None,
            expected,
            sigma: f64::NAN,
            startup: None,
            tol: Tolerances::RESPONSE,
            expected_mean_square: None,
        };
        res.v_theory_mps = self.cell.speed_mps;
        res.continuous = self
            .frame
            .freqs
            .iter()
            .map(|&f| rm.continuous_psd(ch, f).unwrap_or(f64::NAN))
            .collect();
        res.expected = expected.clone();
        Some(compare(series, &reference, welch))
    }
}

/// What the judgement of one gust channel shares across its theories.
struct GustJob<'a> {
    frame: &'a Frame,
    cell: &'a Cell,
    data: &'a CellRuns<'a>,
    t: &'a crate::sim::TurbulenceSpec,
    /// The theory's parameters (the cell's, or the override).
    params: crate::turbulence::DrydenParams,
    /// Axis index, axis, and the simulated σ².
    a: usize,
    axis: Axis,
    s2: f64,
    series: &'a CellSeries<'a>,
    /// The runs' start-up mean squares, the window, and whether the test applies.
    startup_ms: Vec<f64>,
    n0: usize,
    startup_ok: bool,
}

/// One gust channel (axis index `a`) against its theory.
#[allow(clippy::too_many_arguments)]
fn judge_gust(
    frame: &Frame,
    welch: &mut Welch,
    opts: &AnalyzeOptions,
    cell: &Cell,
    data: &CellRuns,
    theory: GustTheory,
    a: usize,
    series: &CellSeries,
    res: &mut ChannelResult,
) -> Result<crate::stats::ensemble::CellVerdict> {
    let t = cell.run.turbulence.as_ref().expect("applies: turbulent");
    let startup_ms: Vec<f64> = data.done.iter().map(|k| data.runs[k].startup[a]).collect();
    let n0 = frame.startup_samples[cell.cell_index as usize].map_or(0, |n| n[a]);
    let startup_ok = n0 > 0 && n0 <= frame.n_samples && startup_ms.iter().all(|x| x.is_finite());
    let job = GustJob {
        frame,
        cell,
        data,
        t,
        params: opts.theory_override.unwrap_or(t.params),
        a,
        axis: Axis::ALL[a],
        s2: t.params.sigma()[a].powi(2),
        series,
        startup_ms,
        n0,
        startup_ok,
    };
    match theory {
        GustTheory::BandLimited(applies) => judge_band_limited(&job, welch, applies, res),
        GustTheory::PerStepFixed { h_s, mstep, scaled } => {
            Ok(judge_per_step_fixed(&job, welch, (h_s, mstep, scaled), res))
        }
        GustTheory::PerStepVariable => Ok(judge_per_step_variable(&job, welch, res)),
    }
}

/// A gust against the band-limited theory (held noise, the discrete filter).
fn judge_band_limited(
    job: &GustJob,
    welch: &mut Welch,
    applies: super::applicability::Applies,
    res: &mut ChannelResult,
) -> Result<crate::stats::ensemble::CellVerdict> {
    // Constant and discrete filters at the trim airspeed, varying filters at the
    // cell's mean airspeed.
    let v = if job.t.filter == FilterVariant::Varying {
        mean_speed(job.data)
    } else {
        job.cell.speed_mps
    };
    let gr = gust_reference(
        job.frame,
        welch,
        &job.params,
        job.axis,
        v,
        job.t.noise_dt_s,
        applies,
        job.t.spectrum,
    )?;
    res.spectrum_fit_max_abs_log = gr.fit_max_abs_log;
    let reference = Reference {
        r: Some(&gr.r),
        expected: &gr.expected,
        sigma: job.params.sigma()[job.a],
        startup: job.startup_ok.then_some(Startup {
            mean_squares: &job.startup_ms,
            expected: gr.r[0],
            n: job.n0,
        }),
        tol: Tolerances::GUST,
        expected_mean_square: None,
    };
    let mut verdict = compare(job.series, &reference, welch);
    if !job.t.spectrum.is_dryden() {
        // The reference is the filters as simulated, so their distance from the
        // exact spectrum must be judged too: within the 0.10 target.
        judge_fit(&mut verdict, gr.fit_max_abs_log);
    }
    // Crossings, moments, distribution: the stationary process (not from a zero start).
    if job.t.start == FilterStart::Stationary {
        let ch = GUST_CHANNELS[job.a];
        res.crossings = super::crossings::judge_channel(
            job.data.crossings,
            &job.data.done,
            ch,
            &gr.r,
            &mut verdict,
        )?;
    }
    res.v_theory_mps = gr.v_mps;
    res.continuous = gr.continuous;
    res.expected = gr.expected;
    Ok(verdict)
}

/// A gust under per-step noise at a fixed step `h_s` (`mstep` steps per output
/// interval, `scaled` or not): against the per-step process from its start.
fn judge_per_step_fixed(
    job: &GustJob,
    welch: &mut Welch,
    (h_s, mstep, scaled): (f64, usize, bool),
    res: &mut ChannelResult,
) -> crate::stats::ensemble::CellVerdict {
    let v = job.cell.speed_mps;
    let stationary = job.t.start == FilterStart::Stationary;
    let ps = match job.t.spectrum {
        Spectrum::Dryden => PerStepStats::of(
            &PerStepProcess::new(&job.params, job.axis, v, h_s, mstep, scaled, stationary),
            job.frame,
            welch,
            job.n0,
        ),
        Spectrum::VonKarman => PerStepStats::of(
            &PerStepProcess::from_state_space(
                &filter_state_space(&job.params, job.t.spectrum, job.axis, v),
                h_s,
                mstep,
                scaled,
                stationary,
            ),
            job.frame,
            welch,
            job.n0,
        ),
    };
    let reference = Reference {
        r: Some(&ps.r),
        expected: &ps.expected,
        sigma: ps.ms.sqrt(),
        startup: job.startup_ok.then_some(Startup {
            mean_squares: &job.startup_ms,
            expected: ps.ms0,
            n: job.n0,
        }),
        tol: Tolerances::GUST,
        expected_mean_square: Some(ps.ms),
    };
    let mut verdict = compare(job.series, &reference, welch);
    // Φ(f) at the process's intensity s²·h (the continuous law it approaches).
    let intensity = h_s * sample_variance(scaled, h_s);
    res.v_theory_mps = v;
    res.variance_ratio_predicted = ps.ms / job.s2;
    res.continuous = exact_psd(job.frame, &job.params, job.axis, v, job.t.spectrum);
    if !job.t.spectrum.is_dryden() {
        let f = ModalFilter::new(&job.params, job.axis, v);
        let fit = fit_max_abs_log(job.frame, |f_hz| f.psd_per_hz(f_hz), &res.continuous);
        res.spectrum_fit_max_abs_log = fit;
        judge_fit(&mut verdict, fit);
    }
    res.continuous.iter_mut().for_each(|x| *x *= intensity);
    res.expected = ps.expected;
    res.note = format!(
        "per-step noise at a fixed step {h_s} s: the per-step process from its {} start",
        job.t.start.name()
    );
    verdict
}

/// A gust under per-step noise with variable steps: against the runs' own predictions.
fn judge_per_step_variable(
    job: &GustJob,
    welch: &mut Welch,
    res: &mut ChannelResult,
) -> crate::stats::ensemble::CellVerdict {
    // The runs' own predictions (the filter covariance over their steps, scaled
    // to the theory's intensities). Informative: an adaptive controller makes
    // steps and samples dependent, which this prediction does not model.
    let k = (job.params.sigma()[job.a] / job.t.params.sigma()[job.a]).powi(2);
    let ms = job
        .data
        .done
        .iter()
        .map(|r| job.data.runs[r].predicted[job.a] * k)
        .sum::<f64>()
        / job.data.done.len() as f64;
    let v = job.cell.speed_mps;
    // Standard errors from the continuous autocovariance at the runs' intensity
    // (the steps are far below the correlation time where this theory is used).
    let r: Vec<f64> = (0..job.frame.cfg.nperseg.max(job.frame.n_samples))
        .map(|i| {
            let tau = i as f64 / job.frame.fs_hz;
            let r = match job.t.spectrum {
                Spectrum::Dryden => autocovariance(&job.params, job.axis, tau, v),
                Spectrum::VonKarman => von_karman::autocovariance(&job.params, job.axis, tau, v),
            };
            r * ms / job.params.sigma()[job.a].powi(2)
        })
        .collect();
    let reference = Reference {
        r: Some(&r),
        expected: &[],
        sigma: ms.sqrt(),
        startup: None,
        tol: Tolerances::GUST,
        expected_mean_square: Some(ms),
    };
    res.v_theory_mps = v;
    res.variance_ratio_predicted = ms / job.s2;
    res.informative = true;
    res.note = "per-step noise with variable steps: mean square and mean against the runs' own predictions over their steps, informative (an adaptive controller's steps depend on the samples they hold); no spectral theory".into();
    compare(job.series, &reference, welch)
}

/// What the judge needs of a per-step process at a fixed step ([`PerStepProcess`]).
struct PerStepStats {
    /// Expected Welch estimate of the records.
    expected: Vec<f64>,
    /// Stationary autocovariance at the output lags.
    r: Vec<f64>,
    /// Expected mean square of the records, and of the first `n0` samples.
    ms: f64,
    ms0: f64,
}

impl PerStepStats {
    fn of<const D: usize>(
        ps: &PerStepProcess<D>,
        frame: &Frame,
        welch: &mut Welch,
        n0: usize,
    ) -> Self {
        PerStepStats {
            expected: ps.expected_welch(welch, frame.fs_hz, frame.skip, frame.n_samples),
            r: ps.stationary_autocovariance(frame.cfg.nperseg.max(frame.n_samples)),
            ms: ps.expected_mean_square(frame.skip, frame.n_samples),
            ms0: ps.expected_mean_square(frame.skip, n0.max(1)),
        }
    }
}

/// The gating `spectrum_fit` check of von Kármán filters: their largest |ln(filter /
/// exact)| over the drawn bins within [`VK_FIT_LIMIT`] (NaN, no bin to measure: fails).
fn judge_fit(verdict: &mut crate::stats::ensemble::CellVerdict, fit: f64) {
    let pass = fit.is_finite() && fit <= VK_FIT_LIMIT;
    verdict.checks.push(crate::stats::ensemble::Check {
        name: "spectrum_fit".into(),
        value: fit,
        se: f64::NAN,
        limit: VK_FIT_LIMIT,
        pass,
    });
    verdict.pass &= pass;
}

/// The cell's mean airspeed over its completed runs (the varying filters' theory speed).
fn mean_speed(data: &CellRuns) -> f64 {
    data.done
        .iter()
        .map(|k| data.runs[k].stats["V_mps"].0)
        .sum::<f64>()
        / data.done.len() as f64
}

/// One rotational gust against its filter's expected Welch estimate (held noise or the
/// discrete filter: the band-limited theory; per-step noise at a fixed step: the
/// per-step process; the constant filters at the trim airspeed, the varying ones at the
/// cell's mean airspeed), with its start-up test (the mean square of its first start-up
/// window, as for u, v, w) and — von Kármán q and r — the gating `spectrum_fit` check of
/// the filters against the standard's spectrum.
#[allow(clippy::too_many_arguments)]
fn judge_rotational(
    frame: &Frame,
    welch: &mut Welch,
    opts: &AnalyzeOptions,
    cell: &Cell,
    data: &CellRuns,
    theory: RotTheory,
    rot: RotAxis,
    series: &CellSeries,
    res: &mut ChannelResult,
) -> Result<crate::stats::ensemble::CellVerdict> {
    let t = cell.run.turbulence.as_ref().expect("applies: turbulent");
    let params = opts.theory_override.unwrap_or(t.params);
    let v = if t.filter == FilterVariant::Varying {
        mean_speed(data)
    } else {
        cell.speed_mps
    };
    // The start-up window: the 4th to 6th of the cell's start-up channels.
    let k = 3 + rot.index();
    let startup_ms: Vec<f64> = data.done.iter().map(|r| data.runs[r].startup[k]).collect();
    let n0 = frame.startup_samples[cell.cell_index as usize].map_or(0, |n| n[k]);
    let startup_ok = n0 > 0 && n0 <= frame.n_samples && startup_ms.iter().all(|x| x.is_finite());
    let (gr, variance, startup_expected) =
        rotational_reference(frame, welch, &params, rot, v, theory, t.spectrum, n0)?;
    // The observed ratio against the simulated parameters' own variance (the theory's,
    // unless the theory's parameters are overridden).
    let own_variance = match opts.theory_override {
        None => variance,
        Some(_) => rotational_reference(frame, welch, &t.params, rot, v, theory, t.spectrum, n0)?.1,
    };
    res.variance_ratio_observed = series.mean_squares.iter().sum::<f64>()
        / series.mean_squares.len().max(1) as f64
        / own_variance;
    let reference = Reference {
        r: Some(&gr.r),
        expected: &gr.expected,
        sigma: variance.sqrt(),
        startup: startup_ok.then_some(Startup {
            mean_squares: &startup_ms,
            expected: startup_expected,
            n: n0,
        }),
        tol: Tolerances::GUST,
        // Per-step noise: the records' expected mean square from the process's own
        // start (zero or stationary), as for u, v, w; held noise: the stationary r[0].
        expected_mean_square: match theory {
            RotTheory::PerStepFixed { .. } => Some(variance),
            RotTheory::Held { .. } => None,
        },
    };
    let mut verdict = compare(series, &reference, welch);
    res.spectrum_fit_max_abs_log = gr.fit_max_abs_log;
    if !gr.fit_max_abs_log.is_nan() {
        judge_fit(&mut verdict, gr.fit_max_abs_log);
    }
    res.v_theory_mps = gr.v_mps;
    res.continuous = gr.continuous;
    res.expected = gr.expected;
    res.note = format!(
        "rotational gust ({}): the filter of docs/rotational-gusts.md driven by the cell's {} noise",
        t.spectrum.name(),
        t.noise.name()
    );
    Ok(verdict)
}

/// The linear response model of `cell` and its expected estimates, when the response
/// theory applies (else none), and the note its channels carry.
#[allow(clippy::type_complexity)]
fn response_for(
    frame: &Frame,
    welch: &mut Welch,
    opts: &AnalyzeOptions,
    cell: &Cell,
    trim_point: Option<&crate::error::Result<TrimPoint>>,
    applies: &std::result::Result<GustTheory, NotApplicable>,
) -> Result<(Option<ResponseTheory>, String)> {
    let mut response: Option<ResponseTheory> = None;
    let mut response_note = String::new();
    if let (Ok(theory), Some(_)) = (applies, trim_point) {
        if theory.band_limited().is_none() {
            response_note =
                "per-step noise: the linear-response theory is derived for held noise only".into();
        }
    }
    if let (Some(a), Some(tp)) = (
        applies.as_ref().ok().and_then(GustTheory::band_limited),
        trim_point,
    ) {
        let t = cell.run.turbulence.as_ref().expect("applies: turbulent");
        let why = response_applicability(cell).and_then(|()| {
            tp.as_ref()
                .map_err(|e| NoResponseTheory::TrimFailed(e.to_string()))
        });
        match why {
            Ok(tp) => {
                let params = opts.theory_override.unwrap_or(t.params);
                response = Some(response_reference(
                    frame,
                    welch,
                    cell,
                    tp,
                    &params,
                    a,
                    &frame.theory,
                )?);
                if t.filter == FilterVariant::Varying {
                    response_note = "varying filter: response theory uses the coefficients at the trim airspeed".into();
                }
            }
            Err(e) => response_note = e.to_string(),
        }
    }
    Ok((response, response_note))
}
