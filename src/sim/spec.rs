//! What one run is: its spec (operating point, duration, integrator, turbulence,
//! inputs, seed), the turbulence's enumerations, the envelope, validation, and how a
//! run ended ([`Status`]).

use super::channels::channel_index;
use super::initial::InitialCondition;
use super::signals::{ControlInput, DiscreteGust};
use crate::control::ControllerSpec;
use crate::error::{Error, Result};
use crate::fixed::FixedStates;
use crate::integrate::Settings;
use crate::integrate::Stats;
use crate::model::BetaDotMode;
use crate::trim::{TrimPoint, TrimSpec};
pub use crate::turbulence::Spectrum;
use crate::turbulence::{DrydenParams, LengthConvention};

/// Dryden filter variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FilterVariant {
    /// FDC UDRYD1/VDRYD1/WDRYD1: coefficients fixed at the trim airspeed.
    #[default]
    Constant,
    /// FDC UDRYD2/VDRYD2/WDRYD2: coefficients follow the airspeed state V(t).
    Varying,
    /// Exact (Van Loan) discretisation at `noise_dt`, outside the integrator.
    Discrete,
    /// MIL-HDBK-1797's first-order difference equations at `noise_dt` (JSBSim
    /// `ttMilspec`, the Aerospace Blockset's discrete Dryden block), outside the
    /// integrator ([`crate::turbulence::generators`]).
    Hdbk1797Discrete,
    /// JSBSim's Tustin form (`ttTustin`) at `noise_dt`, outside the integrator.
    JsbsimTustin,
    /// Forward-Euler integration of the continuous filters at `noise_dt`, outside the
    /// integrator.
    ForwardEuler,
}

crate::names::named!(FilterVariant, "filter" {
    Constant => "constant", Varying => "varying", Discrete => "discrete",
    Hdbk1797Discrete => "hdbk-1797-discrete", JsbsimTustin => "jsbsim-tustin",
    ForwardEuler => "forward-euler",
});

impl FilterVariant {
    /// The other tools' form this variant reproduces, if it is one.
    pub fn form(self) -> Option<crate::turbulence::generators::Form> {
        use crate::turbulence::generators::Form;
        match self {
            FilterVariant::Hdbk1797Discrete => Some(Form::Hdbk1797),
            FilterVariant::JsbsimTustin => Some(Form::JsbsimTustin),
            FilterVariant::ForwardEuler => Some(Form::ForwardEuler),
            _ => None,
        }
    }

    /// Generated as samples every `noise_dt` outside the integrator (the exact discrete
    /// filter or another tool's form), the gust interpolated linearly between them.
    pub fn is_sampled(self) -> bool {
        self == FilterVariant::Discrete || self.form().is_some()
    }
}

/// How the white noise meets the integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum NoiseMode {
    /// Band-limited: held over `noise_dt`, variance 1/noise_dt, breakpoints at boundaries.
    #[default]
    Held,
    /// New unscaled N(0,1) sample at every accepted step (historical FDC/Simulink).
    PerStep,
    /// New sample at every accepted step, variance 1/h.
    PerStepScaled,
}

crate::names::named!(NoiseMode, "noise" { Held => "held", PerStep => "per-step", PerStepScaled => "per-step-scaled" });

/// Initial state of the filters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FilterStart {
    /// Drawn from the stationary distribution (no warm-up transient).
    #[default]
    Stationary,
    /// Zero (as Simulink's transfer-function blocks).
    Zero,
}

crate::names::named!(FilterStart, "start" { Stationary => "stationary", Zero => "zero" });

/// The filters' start as users set it: `auto` (the default) or a given start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartSetting {
    /// The stationary state of the process as made where it has one (held noise, the
    /// discrete filter, per-step noise at a fixed step), else zero (per-step noise with
    /// adaptive steps, as FDC's Simulink filters started).
    Auto,
    /// As given.
    Given(FilterStart),
}

impl StartSetting {
    /// The start of a run with `noise` and, when it has one, a fixed step.
    pub fn resolve(self, noise: NoiseMode, fixed_step: bool) -> FilterStart {
        match self {
            StartSetting::Given(s) => s,
            StartSetting::Auto if noise != NoiseMode::Held && !fixed_step => FilterStart::Zero,
            StartSetting::Auto => FilterStart::Stationary,
        }
    }
}

impl std::str::FromStr for StartSetting {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        if s == "auto" {
            return Ok(StartSetting::Auto);
        }
        s.parse::<FilterStart>()
            .map(StartSetting::Given)
            .map_err(|_| {
                Error::invalid(
                    "start",
                    format!("unknown value '{s}', expected one of auto, stationary, zero"),
                )
            })
    }
}

/// Turbulence of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TurbulenceSpec {
    /// Intensities and (8785C) scale lengths.
    pub params: DrydenParams,
    /// Where the parameters came from, e.g. `oloop2`, `custom`, `mil-f-8785c/moderate`.
    pub source: String,
    /// Convention the lengths were given in (labelled in outputs).
    pub convention: LengthConvention,
    /// Filter variant.
    pub filter: FilterVariant,
    /// Noise mode.
    pub noise: NoiseMode,
    /// Noise sample time \[s\] (held and discrete).
    pub noise_dt_s: f64,
    /// Filter initial state.
    pub start: FilterStart,
    /// Spectrum (Dryden: not serialised, so specs written before it read the same).
    #[serde(default, skip_serializing_if = "Spectrum::is_dryden")]
    pub spectrum: Spectrum,
    /// Rotational gusts p_g, q_g, r_g of MIL-F-8785C acting on the aerodynamics
    /// ([`crate::turbulence::rotational`]; off: not serialised, so specs written before
    /// it read the same).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub rotational: bool,
}

impl TurbulenceSpec {
    /// OLOOP2's turbulence (L = 150 m, σ = 1 m/s), constant coefficients, held noise at 0.01 s.
    pub fn oloop2() -> Self {
        TurbulenceSpec {
            params: DrydenParams::OLOOP2,
            source: "oloop2".into(),
            convention: LengthConvention::Mil8785c,
            filter: FilterVariant::Constant,
            noise: NoiseMode::Held,
            noise_dt_s: 0.01,
            start: FilterStart::Stationary,
            spectrum: Spectrum::Dryden,
            rotational: false,
        }
    }
}

/// Limits that end a run as diverged.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Envelope {
    /// Lowest airspeed [m/s].
    pub v_min_mps: f64,
    /// Highest airspeed [m/s].
    pub v_max_mps: f64,
    /// Largest |α| \[rad\].
    pub alpha_max_rad: f64,
    /// Largest |β| \[rad\].
    pub beta_max_rad: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Envelope {
            v_min_mps: 20.0,
            v_max_mps: 100.0,
            alpha_max_rad: 0.6,
            beta_max_rad: 0.6,
        }
    }
}

/// Everything one run needs.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunSpec {
    /// Operating point.
    pub trim: TrimSpec,
    /// Simulated time \[s\].
    pub duration_s: f64,
    /// Output rate \[Hz\].
    pub output_rate_hz: f64,
    /// Integrator.
    pub integrator: Settings,
    /// Turbulence (None = calm air).
    pub turbulence: Option<TurbulenceSpec>,
    /// Open-loop control inputs.
    pub inputs: Vec<ControlInput>,
    /// Discrete 1 − cos gusts.
    pub gusts: Vec<DiscreteGust>,
    /// Campaign seed.
    pub seed: u64,
    /// Replicate index (selects the noise streams).
    pub replicate: u64,
    /// Divergence limits.
    pub envelope: Envelope,
    /// β̇ treatment of the model.
    pub betadot_mode: BetaDotMode,
    /// States held at their initial values ([`crate::fixed`]); none by default (and
    /// then not written into the run spec's JSON).
    #[serde(default, skip_serializing_if = "FixedStates::is_empty")]
    pub fix_states: FixedStates,
    /// Nonlinear (default, not written) or the linear model at the trim
    /// ([`super::variant`]).
    #[serde(default, skip_serializing_if = "ModelKind::is_nonlinear")]
    pub model: ModelKind,
    /// Start from these states and inputs instead of trimming at `trim` (FDC's
    /// INCOLOAD; [`super::initial`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialCondition>,
    /// A closed-loop controller ([`crate::control`]); none (open loop, not written) by
    /// default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerSpec>,
}

impl Default for RunSpec {
    /// OLOOP2: CR4520 trim, 60 s, rk45 rtol 1e-7, OLOOP2 turbulence, 50 Hz output.
    fn default() -> Self {
        RunSpec {
            trim: TrimSpec::default(),
            duration_s: 60.0,
            output_rate_hz: 50.0,
            integrator: Settings::default(),
            turbulence: Some(TurbulenceSpec::oloop2()),
            inputs: vec![],
            gusts: vec![],
            seed: 1,
            replicate: 0,
            envelope: Envelope::default(),
            betadot_mode: BetaDotMode::Fdc,
            fix_states: FixedStates::NONE,
            model: ModelKind::Nonlinear,
            initial: None,
            controller: None,
        }
    }
}

impl RunSpec {
    /// Event times: the edges of the control inputs and discrete gusts inside
    /// (0, duration), sorted, each once (the integration never steps across them).
    pub fn event_times(&self) -> Vec<f64> {
        let t_end = self.duration_s;
        let mut events: Vec<f64> = self
            .inputs
            .iter()
            .flat_map(|i| i.events())
            .chain(self.gusts.iter().flat_map(|g| g.events()))
            .chain(self.controller.iter().flat_map(|c| c.events()))
            .filter(|&e| e > 0.0 && e < t_end)
            .collect();
        events.sort_by(f64::total_cmp);
        events.dedup();
        events
    }

    /// Does the run have rotational gusts?
    pub fn rotational(&self) -> bool {
        self.turbulence.as_ref().is_some_and(|t| t.rotational)
    }

    /// Does the run need the fixed-state/linear aircraft ([`super::variant`])?
    pub fn is_variant(&self) -> bool {
        !self.fix_states.is_empty() || self.model != ModelKind::Nonlinear
    }

    /// Every numeric setting within its documented range ([`super::limits`]).
    fn check_limits(&self) -> Result<()> {
        use super::limits::*;
        DURATION.check(self.duration_s)?;
        OUTPUT_RATE.check(self.output_rate_hz)?;
        check_recorded_samples(self.duration_s, self.output_rate_hz)?;
        let i = &self.integrator;
        if let Some(h) = i.step {
            STEP.check(h)?;
        }
        RTOL.check(i.rtol)?;
        ATOL.check(i.atol)?;
        MIN_STEP.check(i.min_step)?;
        MAX_STEP.check(i.max_step)?;
        if let Some(h0) = i.initial_step {
            INITIAL_STEP.check(h0)?;
        }
        if let Some(t) = &self.turbulence {
            NOISE_DT.check(t.noise_dt_s)?;
            for (a, (s, l)) in ["u", "v", "w"]
                .iter()
                .zip(t.params.sigma().into_iter().zip(t.params.length()))
            {
                let named = |lim: Limit, key: &'static str| Limit { key, ..lim };
                let (ks, kl) = match *a {
                    "u" => ("turbulence.sigma_u", "turbulence.length_u"),
                    "v" => ("turbulence.sigma_v", "turbulence.length_v"),
                    _ => ("turbulence.sigma_w", "turbulence.length_w"),
                };
                named(SIGMA, ks).check(s)?;
                named(LENGTH, kl).check(l)?;
            }
        }
        Ok(())
    }

    /// Check every field; errors name it.
    pub fn validate(&self) -> Result<()> {
        let pos = |what: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(
                    what,
                    format!("must be > 0, got {}", super::limits::num(v)),
                ))
            }
        };
        pos("duration", self.duration_s)?;
        pos("output_rate", self.output_rate_hz)?;
        self.integrator.validate()?;
        self.check_limits()?;
        if let Some(t) = &self.turbulence {
            DrydenParams::new(
                t.params.sigma(),
                t.params.length(),
                LengthConvention::Mil8785c,
            )?;
            pos("turbulence.noise_dt", t.noise_dt_s)?;
            if t.noise != NoiseMode::Held
                && t.start == FilterStart::Stationary
                && self.integrator.step.is_none()
            {
                return Err(Error::invalid(
                    "turbulence.start",
                    "'stationary' with per-step noise needs a fixed step: with adaptive steps the hold of every sample varies and the process has no stationary state; use start = zero (or auto)",
                ));
            }
            if t.spectrum == Spectrum::VonKarman && t.filter.form().is_some() {
                return Err(Error::invalid(
                    "turbulence.filter",
                    format!("filter '{}' reproduces a discrete Dryden form and has no von Kármán counterpart; use spectrum = dryden, or filter = constant or discrete", t.filter.name()),
                ));
            }
            if t.rotational && t.filter.form().is_some() {
                return Err(Error::invalid(
                    "turbulence.filter",
                    format!("rotational gusts are implemented for the engine's filters (constant, varying, discrete), not for another tool's form, got filter '{}'", t.filter.name()),
                ));
            }
            if t.filter.is_sampled() && t.noise != NoiseMode::Held {
                return Err(Error::invalid(
                    "turbulence.noise",
                    format!("filter '{}' is generated outside the integrator and needs noise 'held', got '{}'", t.filter.name(), t.noise.name()),
                ));
            }
            if t.filter.form().is_some() && self.initial.is_none() {
                check_form_stable(t, self.trim.v_mps)?;
            }
        }
        // A fixed step is never silently shortened: output times and held-noise sample
        // boundaries are breakpoints, so the step must fit between them.
        if let Some(h) = self.integrator.step {
            let out_dt = 1.0 / self.output_rate_hz;
            if h > out_dt * (1.0 + 1e-9) {
                return Err(Error::invalid(
                    "integrator.step",
                    format!("fixed step {h} s exceeds the output interval {out_dt} s (output times are breakpoints); lower the output rate or the step"),
                ));
            }
            if let Some(t) = self
                .turbulence
                .as_ref()
                .filter(|t| t.noise == NoiseMode::Held)
            {
                if h > t.noise_dt_s * (1.0 + 1e-9) {
                    return Err(Error::invalid(
                        "integrator.step",
                        format!("fixed step {h} s exceeds the held-noise sample time {} s (every sample boundary is a breakpoint); use step <= noise_dt", t.noise_dt_s),
                    ));
                }
            }
        }
        if self.model == ModelKind::Linear && self.initial.is_some() {
            return Err(Error::invalid(
                "model",
                "the linear model is linearised at a trim, and an initial-condition file gives none; use trim flags with the linear model",
            ));
        }
        if let Some(c) = &self.controller {
            if self.rotational() {
                return Err(Error::invalid(
                    "controller",
                    "a controller with rotational gusts is not implemented (the run's states would not hold both); leave one of them out",
                ));
            }
            // Names, sizes and settings (the stability at the trim is judged where the
            // trim is known: `simulate_from`, a campaign's cells).
            crate::control::Law::new(c, &[0.0; 12])?;
        }
        let e = &self.envelope;
        if !(e.v_min_mps < e.v_max_mps && e.alpha_max_rad > 0.0 && e.beta_max_rad > 0.0) {
            return Err(Error::invalid(
                "envelope",
                format!("inconsistent limits {e:?}"),
            ));
        }
        Ok(())
    }
}

/// Another tool's form at the trim airspeed `v` and sample time noise_dt must have a
/// stationary state (the published recursions diverge when V·T/L is too large), and
/// the Tustin prewarp ω T/2 must stay below π/2 (C = ω / tan(ωT/2) > 0).
fn check_form_stable(t: &TurbulenceSpec, v: f64) -> Result<()> {
    use crate::turbulence::generators::{Form, Recursion};
    let form = t.filter.form().expect("a form");
    let dt = t.noise_dt_s;
    let bad = |why: String| {
        Err(Error::invalid(
            "turbulence.noise_dt",
            format!(
                "filter '{}' at V = {v} m/s and noise_dt = {dt} s {why}; lower noise_dt",
                t.filter.name()
            ),
        ))
    };
    if form == Form::JsbsimTustin && v * dt / t.params.l_u_m >= std::f64::consts::PI {
        return bad(format!(
            "puts the prewarp frequency V/L_u above the Nyquist frequency (V T/L_u = {:.3} >= pi)",
            v * dt / t.params.l_u_m
        ));
    }
    for (a, ax) in ["u", "v", "w"].iter().enumerate() {
        if !Recursion::new(form, &t.params, a, v, dt).is_stable() {
            return bad(format!(
                "is unstable on axis {ax} (the recursion has no stationary state)"
            ));
        }
    }
    Ok(())
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// Reached the end time.
    Completed,
    /// Trim failed: the operating point does not exist.
    TrimFailed,
    /// The state became non-finite.
    Diverged,
    /// V, α or β left the envelope.
    EnvelopeExceeded,
    /// The controller wanted a step below min_step (policy fail).
    StepSizeTooSmall,
    /// Newton failed (gear).
    NewtonFailure,
    /// The run took [`super::limits::STEP_BUDGET`] steps without reaching its end.
    StepBudgetExceeded,
}

crate::names::named!(Status, "status" {
    Completed => "completed", TrimFailed => "trim_failed", Diverged => "diverged",
    EnvelopeExceeded => "envelope_exceeded", StepSizeTooSmall => "step_size_too_small",
    NewtonFailure => "newton_failure", StepBudgetExceeded => "step_budget_exceeded",
});

/// Statuses order by name, as outputs list them (maps of runs by status).
impl Ord for Status {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.name().cmp(other.name())
    }
}

impl PartialOrd for Status {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// `{"completed": 48, …}`: a map of runs by status as the CLI prints it.
pub fn status_counts_text(by: &std::collections::BTreeMap<Status, u64>) -> String {
    let items: Vec<String> = by
        .iter()
        .map(|(k, v)| format!("{:?}: {v}", k.name()))
        .collect();
    format!("{{{}}}", items.join(", "))
}

/// Which aircraft model a run integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ModelKind {
    /// The nonlinear FDC Beaver (OLOOP1, OLOOP2).
    #[default]
    Nonlinear,
    /// Its linearisation at the run's trim (OLOOP1-L).
    Linear,
}

crate::names::named!(ModelKind, "model" { Nonlinear => "nonlinear", Linear => "linear" });

impl ModelKind {
    /// Is it the nonlinear model (the default, not written into run specs)?
    pub fn is_nonlinear(&self) -> bool {
        *self == ModelKind::Nonlinear
    }
}

/// Result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// How it ended.
    pub status: Status,
    /// Why, when not completed.
    pub message: String,
    /// Time reached \[s\].
    pub t_end_s: f64,
    /// Solver statistics.
    pub stats: Stats,
    /// The trim it started from.
    pub trim: Option<TrimPoint>,
    /// One vector per entry of [`super::CHANNELS`], one value per output time.
    pub channels: Vec<Vec<f64>>,
    /// Per-step noise through constant filters: the exact expected mean square of the
    /// gusts u, v, w at every output time, from the filter covariance propagated over
    /// the run's own steps ([`crate::turbulence::per_step::Predictor`]); empty otherwise.
    pub predicted_ms: Vec<[f64; 3]>,
    /// A closed-loop run's controller record (none in open loop).
    pub control: Option<ControlRecord>,
}

/// What a closed-loop run records of its controller.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlRecord {
    /// Channel names: each driven input's command (`de_cmd_rad`: trim + open-loop +
    /// the law's command, before the actuator), then the controller's states `xc1` …
    pub names: Vec<String>,
    /// One vector per name, one value per output time.
    pub channels: Vec<Vec<f64>>,
    /// The fraction of output times at which an actuator was at a position or rate
    /// limit.
    pub saturated_fraction: f64,
}

impl RunOutput {
    /// The recorded values of `name`.
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        channel_index(name).map(|i| self.channels[i].as_slice())
    }
}
