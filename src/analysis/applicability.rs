//! Applicability: whether, and with which sampled model, theory applies to a cell —
//! as a type with its reasons, never a bare string.

use crate::campaign::expand::Cell;
use crate::sim::{FilterVariant, NoiseMode};
use crate::turbulence::spectra::SampledModel;

/// Why the turbulence theory does not apply to a cell.
#[derive(Debug, Clone, PartialEq)]
pub enum NotApplicable {
    /// Calm air.
    NoTurbulence,
    /// The noise mode has no band-limited theory here.
    NoBandLimitedTheory(NoiseMode),
    /// The output interval is not a whole multiple of noise_dt.
    OutputNotMultiple {
        /// Output interval \[s\].
        output_dt_s: f64,
        /// Noise sample time \[s\].
        noise_dt_s: f64,
    },
    /// Fewer than 2 completed runs.
    TooFewRuns,
    /// Per-step noise through airspeed-varying filters: the per-step theory propagates
    /// constant coefficients.
    PerStepVarying,
    /// Per-step noise with variable steps in a dataset whose runs carry no prediction
    /// (written by a build before the prediction existed).
    NoPrediction,
}

impl std::fmt::Display for NotApplicable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotApplicable::NoTurbulence => write!(f, "no turbulence"),
            NotApplicable::NoBandLimitedTheory(n) => write!(
                f,
                "noise '{}' has no band-limited theory (intensity depends on the step)",
                n.name()
            ),
            NotApplicable::OutputNotMultiple {
                output_dt_s,
                noise_dt_s,
            } => write!(
                f,
                "output interval {output_dt_s} s is not a multiple of noise_dt {noise_dt_s} s"
            ),
            NotApplicable::TooFewRuns => write!(f, "fewer than 2 completed runs"),
            NotApplicable::PerStepVarying => write!(
                f,
                "per-step noise through airspeed-varying filters has no exact theory here (constant coefficients only)"
            ),
            NotApplicable::NoPrediction => write!(
                f,
                "per-step noise with variable steps: the runs carry no predicted mean square (a dataset of an older build)"
            ),
        }
    }
}

/// How the theory applies to a cell's gusts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applies {
    /// The sampled process: ZOH-driven filter (held noise) or exact samples (discrete).
    pub model: SampledModel,
    /// Output interval / noise_dt (a whole number).
    pub mstep: usize,
}

/// The theory a cell's gusts are judged against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GustTheory {
    /// Held noise (ZOH-driven filters) or the discrete filter (exact samples).
    BandLimited(Applies),
    /// Per-step noise at a fixed step `h_s` that divides the output interval
    /// (`mstep` steps each): the per-step process sampled at the output times, from the
    /// filters' start — every statistic ([`crate::turbulence::per_step::PerStepProcess`]).
    PerStepFixed {
        /// Step \[s\].
        h_s: f64,
        /// Steps per output interval.
        mstep: usize,
        /// `per-step-scaled` (sample variance 1/h) rather than `per-step` (1).
        scaled: bool,
    },
    /// Per-step noise with variable steps (adaptive, or steps split by input edges):
    /// the mean square and mean against the runs' own predictions; no spectral theory.
    PerStepVariable,
}

impl GustTheory {
    /// The band-limited form, if it is one (the response theory needs it).
    pub fn band_limited(&self) -> Option<Applies> {
        match self {
            GustTheory::BandLimited(a) => Some(*a),
            _ => None,
        }
    }
}

/// Does the turbulence theory apply to `cell` (output rate `fs_hz`, `completed` runs)?
/// `force_held` judges every cell as if its noise were held.
pub fn gust_applicability(
    cell: &Cell,
    fs_hz: f64,
    completed: usize,
    force_held: bool,
) -> Result<GustTheory, NotApplicable> {
    let t = cell
        .run
        .turbulence
        .as_ref()
        .ok_or(NotApplicable::NoTurbulence)?;
    let noise = if force_held { NoiseMode::Held } else { t.noise };
    let model = match (t.filter, noise) {
        // The exact discrete filter, and other tools' forms judged as what they claim
        // to be: samples of the continuous Dryden process (docs/generators.md).
        (f, _) if f.is_sampled() => SampledModel::Exact,
        (_, NoiseMode::Held) => SampledModel::Zoh,
        (FilterVariant::Varying, _) => return Err(NotApplicable::PerStepVarying),
        _ => {
            if completed < 2 {
                return Err(NotApplicable::TooFewRuns);
            }
            return Ok(per_step_theory(cell, fs_hz, noise));
        }
    };
    let ratio = (1.0 / fs_hz) / t.noise_dt_s;
    let mstep = ratio.round() as usize;
    if mstep < 1 || (ratio - mstep as f64).abs() > 1e-9 {
        return Err(NotApplicable::OutputNotMultiple {
            output_dt_s: 1.0 / fs_hz,
            noise_dt_s: t.noise_dt_s,
        });
    }
    if completed < 2 {
        return Err(NotApplicable::TooFewRuns);
    }
    Ok(GustTheory::BandLimited(Applies { model, mstep }))
}

/// Per-step noise through constant filters: at a fixed step dividing the output
/// interval, with no input edges to split steps, the fixed-step theory; else the
/// runs' own predictions.
fn per_step_theory(cell: &Cell, fs_hz: f64, noise: NoiseMode) -> GustTheory {
    let scaled = noise == NoiseMode::PerStepScaled;
    let no_edges = cell.run.inputs.is_empty() && cell.run.gusts.is_empty();
    if let (Some(h), true) = (cell.run.integrator.step, no_edges) {
        let ratio = (1.0 / fs_hz) / h;
        let mstep = ratio.round() as usize;
        if mstep >= 1 && (ratio - mstep as f64).abs() <= 1e-9 * ratio {
            return GustTheory::PerStepFixed {
                h_s: h,
                mstep,
                scaled,
            };
        }
    }
    GustTheory::PerStepVariable
}

/// Why the linear-response theory does not apply to a cell whose gust theory does.
#[derive(Debug, Clone, PartialEq)]
pub enum NoResponseTheory {
    /// The discrete filter's (or another tool's form's) interpolated gust.
    DiscreteFilter,
    /// Control inputs or discrete gusts besides the turbulence.
    NotTurbulenceAlone,
    /// The cell's trim failed.
    TrimFailed(String),
    /// A closed-loop cell: the response theory here is the open-loop aircraft's.
    ClosedLoop,
}

impl std::fmt::Display for NoResponseTheory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoResponseTheory::DiscreteFilter => write!(
                f,
                "the discrete filter's interpolated gust has no linear-response theory here"
            ),
            NoResponseTheory::NotTurbulenceAlone => write!(
                f,
                "control inputs or discrete gusts: the response is not turbulence alone"
            ),
            NoResponseTheory::TrimFailed(e) => write!(f, "trim failed: {e}"),
            NoResponseTheory::ClosedLoop => write!(
                f,
                "closed loop: the response theory is the open-loop aircraft's (no closed-loop response theory yet)"
            ),
        }
    }
}

/// Does the linear-response theory apply to `cell` (its gust theory applying)?
pub fn response_applicability(cell: &Cell) -> Result<(), NoResponseTheory> {
    let t = cell.run.turbulence.as_ref();
    if t.is_some_and(|t| t.filter.is_sampled()) {
        return Err(NoResponseTheory::DiscreteFilter);
    }
    if !cell.run.inputs.is_empty() || !cell.run.gusts.is_empty() {
        return Err(NoResponseTheory::NotTurbulenceAlone);
    }
    if cell.run.controller.is_some() {
        return Err(NoResponseTheory::ClosedLoop);
    }
    Ok(())
}
