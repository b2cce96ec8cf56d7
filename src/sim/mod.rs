//! The single run: trim → initial state → integrate aircraft + Dryden filter states
//! with the chosen integrator → channels recorded at a fixed output rate.
//!
//! # How noise meets the integrator (ARCHITECTURE.md "Noise and step size")
//! - `held`: a new sample every `noise_dt`, N(0, 1/noise_dt) (unit intensity); every
//!   sample boundary is a breakpoint and a restart (discontinuity) of the solver; inside a
//!   segment all stages see the same sample (left-continuous evaluation).
//! - `per-step`: a new unscaled N(0, 1) sample after every accepted step (FDC/Simulink's
//!   RandomNumber block): the gust intensity becomes σ·√h and depends on the integrator.
//! - `per-step-scaled`: as `per-step`, scaled by 1/√h with h the solver's next step.
//! - filter `discrete`: the exact discretisation at `noise_dt` outside the integrator;
//!   the aircraft sees the gust linearly interpolated between samples, and its slope as
//!   the rate, so ∫ rate = velocity.
//!
//! After a per-step draw the solver is restarted too (FSAL dropped, multistep methods at
//! order 1): every step is then its own smooth segment.

pub mod batch;
pub mod signals;

use crate::error::{Error, Result};
use crate::integrate::tableau::ConstTableau;
use crate::integrate::{
    all_finite, rk_stages_array, ArrayRhs, EmbeddedStages, FixedStages, Settings, Solver, Stats,
    StepError, System,
};
use crate::model::state::ix;
use crate::model::{Beaver, BetaDotMode, Vec12};
use crate::trim::{trim, TrimPoint, TrimSpec};
use crate::turbulence::dryden::{
    coeffs_u, coeffs_vw, stationary_u, stationary_vw, Coeffs, Discrete2,
};
use crate::turbulence::{DrydenParams, LengthConvention, NoiseStream, Stream};
use nalgebra::{SVector, Vector2};
pub use signals::{Control, ControlInput, DiscreteGust, Shape};

/// Dimension of the simulated system: 12 aircraft states + 5 filter states
/// [x_u, x_v1, x_v2, x_w1, x_w2].
pub const NZ: usize = 17;
type Z = SVector<f64, NZ>;

/// Dryden filter variant.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum FilterVariant {
    /// FDC UDRYD1/VDRYD1/WDRYD1: coefficients fixed at the trim airspeed.
    #[default]
    Constant,
    /// FDC UDRYD2/VDRYD2/WDRYD2: coefficients follow the airspeed state V(t).
    Varying,
    /// Exact (Van Loan) discretisation at `noise_dt`, outside the integrator.
    Discrete,
}

/// How the white noise meets the integrator.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseMode {
    /// Band-limited: held over `noise_dt`, variance 1/noise_dt, breakpoints at boundaries.
    #[default]
    Held,
    /// New unscaled N(0,1) sample at every accepted step (historical FDC/Simulink).
    PerStep,
    /// New sample at every accepted step, variance 1/h.
    PerStepScaled,
}

/// Initial state of the filters.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum FilterStart {
    /// Drawn from the stationary distribution (no warm-up transient).
    #[default]
    Stationary,
    /// Zero (as Simulink's transfer-function blocks).
    Zero,
}

macro_rules! names {
    ($t:ty { $($v:ident => $n:literal),* }) => {
        impl $t {
            /// Name used in campaign files, the CLI and outputs.
            pub fn name(self) -> &'static str { match self { $(<$t>::$v => $n),* } }
        }
        impl std::str::FromStr for $t {
            type Err = Error;
            fn from_str(s: &str) -> Result<Self> {
                match s { $($n => Ok(<$t>::$v),)* _ => Err(Error::invalid(stringify!($t), format!("unknown value '{s}', expected one of {}", [$($n),*].join(", ")))) }
            }
        }
    };
}
names!(FilterVariant { Constant => "constant", Varying => "varying", Discrete => "discrete" });
names!(NoiseMode { Held => "held", PerStep => "per-step", PerStepScaled => "per-step-scaled" });
names!(FilterStart { Stationary => "stationary", Zero => "zero" });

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
    /// Noise sample time [s] (held and discrete).
    pub noise_dt_s: f64,
    /// Filter initial state.
    pub start: FilterStart,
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
    /// Largest |α| [rad].
    pub alpha_max_rad: f64,
    /// Largest |β| [rad].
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
    /// Simulated time [s].
    pub duration_s: f64,
    /// Output rate [Hz].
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
        }
    }
}

impl RunSpec {
    /// Check every field; errors name it.
    pub fn validate(&self) -> Result<()> {
        let pos = |what: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(what, format!("must be > 0, got {v}")))
            }
        };
        pos("duration", self.duration_s)?;
        pos("output_rate", self.output_rate_hz)?;
        self.integrator.validate()?;
        if let Some(t) = &self.turbulence {
            DrydenParams::new(
                t.params.sigma(),
                t.params.length(),
                LengthConvention::Mil8785c,
            )?;
            pos("turbulence.noise_dt", t.noise_dt_s)?;
            if t.filter == FilterVariant::Discrete && t.noise != NoiseMode::Held {
                return Err(Error::invalid(
                    "turbulence.noise",
                    format!("filter 'discrete' is generated outside the integrator and needs noise 'held', got '{}'", t.noise.name()),
                ));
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

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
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
}

impl Status {
    /// Name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::TrimFailed => "trim_failed",
            Status::Diverged => "diverged",
            Status::EnvelopeExceeded => "envelope_exceeded",
            Status::StepSizeTooSmall => "step_size_too_small",
            Status::NewtonFailure => "newton_failure",
        }
    }
}

/// Recorded channel names, in column order (ARCHITECTURE.md "Contracts").
pub const CHANNELS: [&str; 38] = [
    "time_s",
    "V_mps",
    "alpha_rad",
    "beta_rad",
    "p_radps",
    "q_radps",
    "r_radps",
    "psi_rad",
    "theta_rad",
    "phi_rad",
    "xe_m",
    "ye_m",
    "H_m",
    "de_rad",
    "da_rad",
    "dr_rad",
    "df_rad",
    "n_rpm",
    "pz_inhg",
    "uw_mps",
    "vw_mps",
    "ww_mps",
    "uwdot_mps2",
    "vwdot_mps2",
    "wwdot_mps2",
    "ug_mps",
    "vg_mps",
    "wg_mps",
    "ugdot_mps2",
    "vgdot_mps2",
    "wgdot_mps2",
    "noise_u",
    "noise_v",
    "noise_w",
    "nx_g",
    "ny_g",
    "nz_g",
    "gamma_rad",
];
#[cfg(test)]
mod tests {
    use super::*;

    /// CHANNELS spells the state and control names of the model exactly.
    #[test]
    fn channel_names_agree_with_the_model() {
        assert_eq!(&CHANNELS[1..13], &crate::model::STATE_NAMES[..]);
        assert_eq!(&CHANNELS[13..19], &crate::model::INPUT_NAMES[..6]);
        assert_eq!(&CHANNELS[19..25], &crate::model::INPUT_NAMES[6..]);
    }

    /// The trimmed start of `spec` (validated) and two fresh solvers for it.
    fn start_with_two_solvers(spec: &RunSpec) -> (Aircraft<'_>, Z, Solver<NZ>, Solver<NZ>) {
        spec.validate().unwrap();
        let tp = crate::trim::trim(&Beaver::fdc(), &spec.trim).unwrap();
        let (sys, z0) = Aircraft::at_start(spec, &tp);
        let solver = || Solver::<NZ>::new(spec.integrator).unwrap();
        (sys, z0, solver(), solver())
    }

    /// A single run's own adaptive steps (rk23, rk45, rk45-fehlberg: the stages with
    /// the model inlined, AVX-compiled on this CPU when it has AVX) equal the solver's
    /// generic steps through [`System::rhs`] bit for bit — steps, rejections, FSAL
    /// reuse and statistics — over 3 s of held noise with inputs crossing the run; and
    /// the portable form of the stages equals the dispatched one.
    #[test]
    fn own_adaptive_steps_equal_generic_solver_steps_bit_for_bit() {
        use crate::integrate::tableau::{Bs23Tab, Dopri5Tab, Rkf45Tab};
        use crate::integrate::Method;
        /// The dispatched (AVX on this CPU) and the portable embedded stages agree.
        fn portable_equal<const S: usize, F: ConstTableau<S>>(a: &Aircraft, t: f64, z: &Z) {
            let (t_new, h) = (t + 0.01, 0.01);
            let k0 = Z::from(a.rhs_array(t, &z.data.0[0]));
            let p = a.rk_step_inlined::<S, F>(t, t_new, h, z, Some(&k0));
            let d = a.embedded_stages::<S, F>(t, t_new, h, z, &k0);
            for (u, v) in [(p.0, d.0), (p.1, d.1), (p.2, d.2)] {
                assert!(u.iter().zip(&v).all(|(x, y)| x.to_bits() == y.to_bits()));
            }
            assert!(p.1.iter().any(|e| *e != 0.0), "an error estimate");
        }
        for method in [Method::Rk23, Method::Rk45, Method::Rk45Fehlberg] {
            for filter in [FilterVariant::Constant, FilterVariant::Varying] {
                let spec = RunSpec {
                    integrator: Settings::adaptive(method, 1e-7, 1e-7),
                    replicate: 5,
                    turbulence: Some(TurbulenceSpec {
                        filter,
                        ..TurbulenceSpec::oloop2()
                    }),
                    inputs: vec!["elevator:block:amplitude=-0.05,start=0.5,duration=1"
                        .parse()
                        .unwrap()],
                    ..RunSpec::default()
                };
                let (mut sys, z0, mut sa, mut sb) = start_with_two_solvers(&spec);
                let (mut za, mut zb) = (z0, z0);
                let (mut ta, mut tb) = (0.0, 0.0);
                let mut steps = 0;
                for k in 0..300u64 {
                    Plant::held(&mut sys, k, ta);
                    let t_stop = (k + 1) as f64 * 0.01;
                    sys.set_t_mid(0.5 * (ta + t_stop));
                    // A new noise sample: the derivative at the segment start changes.
                    sa.discontinuity();
                    sb.discontinuity();
                    match method {
                        Method::Rk23 => portable_equal::<4, Bs23Tab>(&sys, ta, &za),
                        Method::Rk45 => portable_equal::<7, Dopri5Tab>(&sys, ta, &za),
                        _ => portable_equal::<6, Rkf45Tab>(&sys, ta, &za),
                    }
                    while ta < t_stop {
                        sa.step(&mut sys, &mut ta, &mut za, t_stop).unwrap();
                        Plant::step(&mut sys, &mut sb, &mut tb, &mut zb, t_stop).unwrap();
                        steps += 1;
                        assert_eq!(ta.to_bits(), tb.to_bits(), "{method} t, segment {k}");
                        for i in 0..NZ {
                            assert_eq!(
                                za[i].to_bits(),
                                zb[i].to_bits(),
                                "{method} {filter:?} segment {k} state {i}"
                            );
                        }
                    }
                }
                assert_eq!(sa.stats(), sb.stats(), "{method}");
                assert!(steps >= 300);
                assert_ne!(za[ix::Q], z0[ix::Q]);
            }
        }
    }

    /// A single run's own fixed steps (the model inlined, AVX-compiled on this CPU when
    /// it has AVX; and the portable form) equal the solver's generic step through
    /// [`System::rhs`] bit for bit: rk4 and euler, every filter variant, held and
    /// per-step noise, no turbulence, with a block and a ramp input crossing the run.
    #[test]
    fn own_fixed_steps_equal_generic_solver_steps_bit_for_bit() {
        use crate::integrate::tableau::{EulerTab, Rk4Tab};
        let turbs = [
            None,
            Some((FilterVariant::Constant, NoiseMode::Held)),
            Some((FilterVariant::Varying, NoiseMode::Held)),
            Some((FilterVariant::Discrete, NoiseMode::Held)),
            Some((FilterVariant::Varying, NoiseMode::PerStepScaled)),
        ];
        for (method, h) in [
            (crate::integrate::Method::Rk4, 0.01),
            (crate::integrate::Method::Euler, 0.005),
        ] {
            for turb in turbs {
                let spec = RunSpec {
                    integrator: Settings::fixed(method, h),
                    replicate: 3,
                    turbulence: turb.map(|(filter, noise)| TurbulenceSpec {
                        filter,
                        noise,
                        ..TurbulenceSpec::oloop2()
                    }),
                    inputs: vec![
                        "elevator:block:amplitude=-0.05,start=0.5,duration=1"
                            .parse()
                            .unwrap(),
                        "aileron:ramp:amplitude=0.02,start=0.2,duration=1"
                            .parse()
                            .unwrap(),
                    ],
                    ..RunSpec::default()
                };
                let (mut sys, z0, mut sa, mut sb) = start_with_two_solvers(&spec);
                let (mut za, mut zb) = (z0, z0);
                let (mut ta, mut tb) = (0.0, 0.0);
                let per_step = matches!(turb, Some((_, NoiseMode::PerStepScaled)));
                for k in 0..300u64 {
                    if per_step {
                        Plant::per_step(&mut sys, Some(h));
                    } else {
                        Plant::held(&mut sys, k, ta);
                    }
                    let t_stop = (k + 1) as f64 * h;
                    sys.set_t_mid(0.5 * (ta + t_stop));
                    // The portable form of the same step (before either solver moves).
                    let zp = if method == crate::integrate::Method::Rk4 {
                        sys.rk_step_inlined::<4, Rk4Tab>(ta, t_stop, t_stop - ta, &za, None)
                            .0
                    } else {
                        sys.rk_step_inlined::<1, EulerTab>(ta, t_stop, t_stop - ta, &za, None)
                            .0
                    };
                    sa.step(&mut sys, &mut ta, &mut za, t_stop).unwrap();
                    Plant::step(&mut sys, &mut sb, &mut tb, &mut zb, t_stop).unwrap();
                    assert_eq!(ta.to_bits(), tb.to_bits());
                    for i in 0..NZ {
                        let what = format!("{method} {turb:?} step {k} state {i}");
                        assert_eq!(za[i].to_bits(), zb[i].to_bits(), "{what}");
                        assert_eq!(za[i].to_bits(), zp[i].to_bits(), "portable {what}");
                    }
                }
                assert_eq!(sa.stats(), sb.stats());
                // The inputs and the noise reached the states (the discrete filters keep
                // their states outside z).
                assert_ne!(za[ix::P], z0[ix::P]);
                if turb.is_some_and(|(f, _)| f != FilterVariant::Discrete) {
                    assert_ne!(za[12], z0[12]);
                }
            }
        }
    }
}

/// Column index of a channel.
pub fn channel_index(name: &str) -> Option<usize> {
    CHANNELS.iter().position(|c| *c == name)
}

/// Result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// How it ended.
    pub status: Status,
    /// Why, when not completed.
    pub message: String,
    /// Time reached [s].
    pub t_end_s: f64,
    /// Solver statistics.
    pub stats: Stats,
    /// The trim it started from.
    pub trim: Option<TrimPoint>,
    /// One vector per entry of [`CHANNELS`], one value per output time.
    pub channels: Vec<Vec<f64>>,
}

impl RunOutput {
    /// The recorded values of `name`.
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        channel_index(name).map(|i| self.channels[i].as_slice())
    }
}

/// Turbulence machinery of a run.
struct Turb {
    spec: TurbulenceSpec,
    /// Constant-coefficient filters (or the discrete design speed).
    c0: [Coeffs; 3],
    streams: [NoiseStream; 3],
    /// White noise in force on the current segment, per axis (filter input).
    w: [f64; 3],
    /// Discrete variant: filter states at sample k and k+1, outputs g_k, g_{k+1}.
    disc: Option<[Discrete2; 3]>,
    dx: [Vector2<f64>; 3],
    dx_next: [Vector2<f64>; 3],
    t_k: f64,
}

impl Turb {
    fn new(spec: &TurbulenceSpec, v0: f64, seed: u64, replicate: u64) -> Self {
        let p = &spec.params;
        let c0 = [
            coeffs_u(p.sigma_u_mps, p.l_u_m, v0),
            coeffs_vw(p.sigma_v_mps, p.l_v_m, v0),
            coeffs_vw(p.sigma_w_mps, p.l_w_m, v0),
        ];
        let streams = [
            NoiseStream::new(seed, replicate, Stream::TurbU),
            NoiseStream::new(seed, replicate, Stream::TurbV),
            NoiseStream::new(seed, replicate, Stream::TurbW),
        ];
        let disc = (spec.filter == FilterVariant::Discrete).then(|| {
            [
                Discrete2::u(&c0[0], spec.noise_dt_s),
                Discrete2::vw(&c0[1], spec.noise_dt_s),
                Discrete2::vw(&c0[2], spec.noise_dt_s),
            ]
        });
        Turb {
            spec: spec.clone(),
            c0,
            streams,
            w: [0.0; 3],
            disc,
            dx: [Vector2::zeros(); 3],
            dx_next: [Vector2::zeros(); 3],
            t_k: 0.0,
        }
    }

    /// Initial filter state (continuous variants: into z; discrete: internal).
    fn init(&mut self, z: &mut Z, seed: u64, replicate: u64) {
        let stationary = self.spec.start == FilterStart::Stationary;
        let mut init = [
            NoiseStream::new(seed, replicate, Stream::InitU),
            NoiseStream::new(seed, replicate, Stream::InitV),
            NoiseStream::new(seed, replicate, Stream::InitW),
        ];
        let mut x0 = [Vector2::zeros(); 3];
        if stationary {
            x0[0][0] = stationary_u(&self.c0[0]).sqrt() * init[0].next();
            for a in 1..3 {
                let p = stationary_vw(&self.c0[a]);
                x0[a] = Vector2::new(p[0].sqrt() * init[a].next(), p[1].sqrt() * init[a].next());
            }
        }
        if self.disc.is_some() {
            self.dx = x0;
            self.t_k = 0.0;
            self.dx_next = self.disc_step(&x0);
        } else {
            z[12] = x0[0][0];
            z[13] = x0[1][0];
            z[14] = x0[1][1];
            z[15] = x0[2][0];
            z[16] = x0[2][1];
        }
    }

    fn disc_step(&mut self, x: &[Vector2<f64>; 3]) -> [Vector2<f64>; 3] {
        let d = self.disc.as_ref().expect("discrete variant");
        let mut out = [Vector2::zeros(); 3];
        for a in 0..3 {
            let eta = if d[a].order == 1 {
                Vector2::new(self.streams[a].next(), 0.0)
            } else {
                Vector2::new(self.streams[a].next(), self.streams[a].next())
            };
            out[a] = d[a].phi * x[a] + d[a].chol_q * eta;
        }
        out
    }

    /// Held noise / discrete: the sample for the segment starting at sample k.
    fn held(&mut self, k: u64, t: f64) {
        if self.disc.is_some() {
            if k > 0 {
                self.dx = self.dx_next;
                let x = self.dx;
                self.dx_next = self.disc_step(&x);
            }
            self.t_k = t;
        } else {
            let s = 1.0 / self.spec.noise_dt_s.sqrt();
            for a in 0..3 {
                // Sample k of the axis stream; sequential access needs no seek (a seek
                // regenerates a ChaCha block: 17 % of a run before this check).
                if self.streams[a].position() != k {
                    self.streams[a].seek(k);
                }
                self.w[a] = self.streams[a].next() * s;
            }
        }
    }

    /// Per-step modes: a fresh sample (scaled by 1/√h when asked).
    fn per_step(&mut self, h: Option<f64>) {
        let s = match (self.spec.noise, h) {
            (NoiseMode::PerStepScaled, Some(h)) if h > 0.0 => 1.0 / h.sqrt(),
            _ => 1.0,
        };
        for a in 0..3 {
            self.w[a] = self.streams[a].next() * s;
        }
    }

    /// Gust velocities and rates (body axes) and filter-state derivatives at (t, z).
    #[inline(always)]
    fn eval(&self, t: f64, z: &Z, dz: &mut Z) -> ([f64; 3], [f64; 3]) {
        if let Some(d) = &self.disc {
            let dt = self.spec.noise_dt_s;
            let mut g = [0.0; 3];
            let mut gd = [0.0; 3];
            for a in 0..3 {
                let g0 = d[a].c.dot(&self.dx[a]);
                let g1 = d[a].c.dot(&self.dx_next[a]);
                gd[a] = (g1 - g0) / dt;
                g[a] = g0 + gd[a] * (t - self.t_k);
            }
            return (g, gd);
        }
        let p = &self.spec.params;
        let c = if self.spec.filter == FilterVariant::Varying {
            let v = z[ix::V];
            [
                coeffs_u(p.sigma_u_mps, p.l_u_m, v),
                coeffs_vw(p.sigma_v_mps, p.l_v_m, v),
                coeffs_vw(p.sigma_w_mps, p.l_w_m, v),
            ]
        } else {
            self.c0
        };
        let x = [z[12], z[13], z[14], z[15], z[16]];
        let (dx, g, gd) = continuous_filters(&c, self.w, x);
        for (k, d) in dx.into_iter().enumerate() {
            dz[12 + k] = d;
        }
        (g, gd)
    }
}

/// The continuous Dryden filters with coefficients `c` (u, v, w), white noise `w` in
/// force and states `x` = z[12..17] (u: x; v, w: x1, x2): state derivatives, gust
/// velocities and gust rates — for one run (`f64`) or runs in lanes.
#[inline(always)]
fn continuous_filters<T: crate::model::real::Real>(
    c: &[Coeffs; 3],
    w: [T; 3],
    x: [T; 5],
) -> ([T; 5], [T; 3], [T; 3]) {
    // u: ẋ = w − a x, g = b0 x.
    let xd = w[0] - x[0] * c[0].a0;
    let mut dx = [xd; 5];
    let mut g = [x[0] * c[0].b0; 3];
    let mut gd = [xd * c[0].b0; 3];
    // v, w: ẋ1 = x2, ẋ2 = w − a0 x1 − a1 x2, g = b0 x1 + b1 x2.
    for (a, i) in [(1usize, 1usize), (2, 3)] {
        let (x1, x2) = (x[i], x[i + 1]);
        let x2d = w[a] - x1 * c[a].a0 - x2 * c[a].a1;
        dx[i] = x2;
        dx[i + 1] = x2d;
        g[a] = x1 * c[a].b0 + x2 * c[a].b1;
        gd[a] = x2 * c[a].b0 + x2d * c[a].b1;
    }
    (dx, g, gd)
}

/// The aircraft + filters as one ODE system.
struct Aircraft<'a> {
    model: Beaver,
    u0: Vec12,
    inputs: &'a [ControlInput],
    gusts: &'a [DiscreteGust],
    turb: Option<Turb>,
    /// Midpoint of the current segment: discontinuous inputs are evaluated there.
    t_mid: f64,
}

impl<'a> Aircraft<'a> {
    /// The aircraft of run `spec` at its start: trimmed, filters initialised as the spec
    /// says (from the run's own initial-state streams).
    fn at_start(spec: &'a RunSpec, trim_point: &TrimPoint) -> (Self, Z) {
        let model = Beaver {
            betadot_mode: spec.betadot_mode,
        };
        let (x0, u0) = (trim_point.x.to_vector(), trim_point.u.to_vector());
        let mut z = Z::zeros();
        z.fixed_rows_mut::<12>(0).copy_from(&x0);
        let mut turb = spec
            .turbulence
            .as_ref()
            .map(|t| Turb::new(t, x0[ix::V], spec.seed, spec.replicate));
        if let Some(tb) = turb.as_mut() {
            tb.init(&mut z, spec.seed, spec.replicate);
        }
        let sys = Aircraft {
            model,
            u0,
            inputs: &spec.inputs,
            gusts: &spec.gusts,
            turb,
            t_mid: 0.0,
        };
        (sys, z)
    }

    /// Full input vector and turbulence-only (g, ġ) at time t for state z; filter
    /// derivatives into dz. `t_sig` is where discontinuous signals are evaluated.
    #[inline(always)]
    fn inputs_at(&self, t: f64, t_sig: f64, z: &Z, dz: &mut Z) -> (Vec12, [f64; 3], [f64; 3]) {
        let mut u = self.u0;
        for i in self.inputs {
            let ts = if i.shape == Shape::Block { t_sig } else { t };
            u[i.control.index()] += i.value(ts);
        }
        let (g, gd) = match &self.turb {
            Some(tb) => tb.eval(t, z, dz),
            None => ([0.0; 3], [0.0; 3]),
        };
        for a in 0..3 {
            u[6 + a] += g[a];
            u[9 + a] += gd[a];
        }
        for gu in self.gusts {
            let (w, wd) = gu.value(t);
            u[6 + gu.axis.index()] += w;
            u[9 + gu.axis.index()] += wd;
        }
        (u, g, gd)
    }
}

impl Aircraft<'_> {
    /// Right-hand side at (t, z): the model through [`Beaver::derivatives`] (its own
    /// CPU dispatch), or with `INLINED` its equations inlined into the caller.
    #[inline(always)]
    fn rhs_by<const INLINED: bool>(&self, t: f64, z: &Z) -> Z {
        let mut dz = Z::zeros();
        let (u, _, _) = self.inputs_at(t, self.t_mid, z, &mut dz);
        let x: [f64; 12] = std::array::from_fn(|i| z[i]);
        let xd = if INLINED {
            self.model.derivatives_t(&x, &u.data.0[0])
        } else {
            self.model.derivatives(&Vec12::from(x), &u).data.0[0]
        };
        dz.as_mut_slice()[..12].copy_from_slice(&xd);
        dz
    }

    /// (x_new, error, last stage) of one step of tableau `F` from (t, z), all stages
    /// with the model inlined ([`rk_stages_array`]: the solver's own operations, so
    /// the same bits); the first stage `k0` when given, else evaluated.
    #[inline(always)]
    fn rk_step_inlined<const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &Z,
        k0: Option<&Z>,
    ) -> (Z, Z, Z) {
        let x = &z.data.0[0];
        let k0 = match k0 {
            Some(k) => k.data.0[0],
            None => self.rhs_array(t, x),
        };
        let (x_new, err, k_last) = rk_stages_array::<f64, NZ, S, F>(t, t_new, h, x, k0, self);
        (Z::from(x_new), Z::from(err), Z::from(k_last))
    }

    /// A fixed step ([`Aircraft::rk_step_inlined`]) compiled with AVX (the model's
    /// equations inlined: 18 % fewer instructions than SSE2, the same IEEE operations).
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
    #[target_feature(enable = "avx")]
    fn fixed_step_avx<const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &Z,
    ) -> Z {
        self.rk_step_inlined::<S, F>(t, t_new, h, z, None).0
    }

    /// An embedded step from the first stage `k0` ([`Aircraft::rk_step_inlined`])
    /// compiled with AVX.
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
    #[target_feature(enable = "avx")]
    fn embedded_step_avx<const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &Z,
        k0: &Z,
    ) -> (Z, Z, Z) {
        self.rk_step_inlined::<S, F>(t, t_new, h, z, Some(k0))
    }
}

// Both AVX-compiled when the CPU has AVX (and the build does not assume it), else
// portable; the same bits either way.
impl FixedStages<NZ> for Aircraft<'_> {
    #[inline(always)]
    fn fixed_stages<const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &Z,
    ) -> Z {
        #[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
        if crate::model::real::avx_available() {
            // SAFETY: the CPU has AVX.
            return unsafe { self.fixed_step_avx::<S, F>(t, t_new, h, z) };
        }
        self.rk_step_inlined::<S, F>(t, t_new, h, z, None).0
    }
}

impl EmbeddedStages<NZ> for Aircraft<'_> {
    #[inline(always)]
    fn embedded_stages<const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &Z,
        k0: &Z,
    ) -> (Z, Z, Z) {
        #[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
        if crate::model::real::avx_available() {
            // SAFETY: the CPU has AVX.
            return unsafe { self.embedded_step_avx::<S, F>(t, t_new, h, z, k0) };
        }
        self.rk_step_inlined::<S, F>(t, t_new, h, z, Some(k0))
    }
}

impl ArrayRhs<f64, NZ> for Aircraft<'_> {
    #[inline(always)]
    fn rhs_array(&self, t: f64, z: &[f64; NZ]) -> [f64; NZ] {
        self.rhs_by::<true>(t, &Z::from(*z)).data.0[0]
    }
}

impl System<NZ> for Aircraft<'_> {
    #[inline(always)]
    fn rhs(&mut self, t: f64, z: &Z) -> Z {
        self.rhs_by::<false>(t, z)
    }
}

/// Trim at `spec.trim`, then run.
pub fn simulate(spec: &RunSpec) -> Result<RunOutput> {
    spec.validate()?;
    let model = Beaver {
        betadot_mode: spec.betadot_mode,
    };
    match trim(&model, &spec.trim) {
        Ok(t) => simulate_from(spec, &t),
        Err(e @ (Error::TrimImpossible(_) | Error::TrimNoConvergence { .. })) => Ok(RunOutput {
            status: Status::TrimFailed,
            message: e.to_string(),
            t_end_s: 0.0,
            stats: Stats::default(),
            trim: None,
            channels: vec![Vec::new(); CHANNELS.len()],
        }),
        Err(e) => Err(e),
    }
}

/// Run from an already computed trim point (campaigns trim once per operating point).
pub fn simulate_from(spec: &RunSpec, trim_point: &TrimPoint) -> Result<RunOutput> {
    spec.validate()?;
    let (mut sys, mut z) = Aircraft::at_start(spec, trim_point);
    let mut run = integrate(spec, &mut sys, &mut z)?;
    Ok(RunOutput {
        status: run.status,
        message: run.message,
        t_end_s: run.t_end_s,
        stats: run.stats,
        trim: Some(trim_point.clone()),
        channels: run.records.swap_remove(0),
    })
}

/// What the integration loop drives: one run, or several in SIMD lanes ([`batch`]).
trait Plant<const N: usize>: System<N> {
    /// Runs driven (records kept).
    fn lanes(&self) -> usize;
    /// The turbulence's noise mode and sample time, if any.
    fn noise(&self) -> Option<(NoiseMode, f64)>;
    /// Held noise / discrete filter: the sample of the segment starting at sample k.
    fn held(&mut self, k: u64, t: f64);
    /// Per-step noise: a fresh sample (for a step of h).
    fn per_step(&mut self, h: Option<f64>);
    /// Where discontinuous inputs are evaluated on the current segment.
    fn set_t_mid(&mut self, t_mid: f64);
    /// Append the output of every lane at (t, z) to its record.
    fn record(&self, t: f64, z: &SVector<f64, N>, records: &mut [Recorder]);
    /// One accepted step of `solver` from (t, z) towards `t_stop` (the solver's own
    /// step unless the plant computes the stages itself).
    fn step(
        &mut self,
        solver: &mut Solver<N>,
        t: &mut f64,
        z: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> std::result::Result<(), StepError>
    where
        Self: Sized,
        nalgebra::Const<N>: nalgebra::DimMin<nalgebra::Const<N>, Output = nalgebra::Const<N>>,
    {
        solver.step(self, t, z, t_stop)
    }
    /// Why (some lane of) z is outside the envelope, if it is.
    fn check(&self, z: &SVector<f64, N>, e: &Envelope) -> Option<String>;
}

impl Plant<NZ> for Aircraft<'_> {
    fn lanes(&self) -> usize {
        1
    }
    fn noise(&self) -> Option<(NoiseMode, f64)> {
        self.turb
            .as_ref()
            .map(|t| (t.spec.noise, t.spec.noise_dt_s))
    }
    fn held(&mut self, k: u64, t: f64) {
        if let Some(tb) = self.turb.as_mut() {
            tb.held(k, t);
        }
    }
    fn per_step(&mut self, h: Option<f64>) {
        if let Some(tb) = self.turb.as_mut() {
            tb.per_step(h);
        }
    }
    fn set_t_mid(&mut self, t_mid: f64) {
        self.t_mid = t_mid;
    }
    fn record(&self, t: f64, z: &Z, records: &mut [Recorder]) {
        record(self, t, z, &mut records[0]);
    }
    fn step(
        &mut self,
        solver: &mut Solver<NZ>,
        t: &mut f64,
        z: &mut Z,
        t_stop: f64,
    ) -> std::result::Result<(), StepError> {
        // The explicit Runge–Kutta methods with the stages computed here, the model
        // inlined (the solver's own step calls f through `System::rhs` per stage).
        solver.step_own_stages(self, t, z, t_stop)
    }
    fn check(&self, z: &Z, e: &Envelope) -> Option<String> {
        check_envelope(z, e)
    }
}

/// One output row, in the order of [`CHANNELS`].
type Row = [f64; CHANNELS.len()];

/// Rows a [`Recorder`] gathers before moving them into its channels.
const ROW_BLOCK: usize = 8;

/// A run's record: rows are pushed one per output time (one small copy each) and moved
/// into the channels (columns) eight at a time — no per-value capacity checks, and no
/// run-sized row buffer (which, allocated per run, cost a page fault per 4 kB).
struct Recorder {
    cols: Vec<Vec<f64>>,
    block: [Row; ROW_BLOCK],
    len: usize,
}

impl Recorder {
    fn with_capacity(n: usize) -> Self {
        Recorder {
            cols: (0..CHANNELS.len()).map(|_| Vec::with_capacity(n)).collect(),
            block: [[0.0; CHANNELS.len()]; ROW_BLOCK],
            len: 0,
        }
    }

    #[inline(always)]
    fn push(&mut self, row: Row) {
        self.block[self.len] = row;
        self.len += 1;
        if self.len == ROW_BLOCK {
            self.flush();
        }
    }

    fn flush(&mut self) {
        let b = &self.block;
        if self.len == ROW_BLOCK {
            for (c, col) in self.cols.iter_mut().enumerate().take(CHANNELS.len()) {
                let vals: [f64; ROW_BLOCK] = std::array::from_fn(|r| b[r][c]);
                col.extend_from_slice(&vals);
            }
        } else {
            for r in &b[..self.len] {
                for (col, &v) in self.cols.iter_mut().zip(r) {
                    col.push(v);
                }
            }
        }
        self.len = 0;
    }

    /// The channels, in the order of [`CHANNELS`].
    fn into_channels(mut self) -> Vec<Vec<f64>> {
        self.flush();
        self.cols
    }
}

/// How an integration ended, with the records of every lane.
struct Integrated {
    status: Status,
    message: String,
    t_end_s: f64,
    stats: Stats,
    records: Vec<Vec<Vec<f64>>>,
}

/// Integrate `sys` from z over the run's duration: stops at every output time, noise
/// sample boundary and input edge (never crossed; a restart at each), records at the
/// output times, checks the envelope after every step.
fn integrate<const N: usize, P: Plant<N>>(
    spec: &RunSpec,
    sys: &mut P,
    z: &mut SVector<f64, N>,
) -> Result<Integrated>
where
    nalgebra::Const<N>: nalgebra::DimMin<nalgebra::Const<N>, Output = nalgebra::Const<N>>,
{
    let mut solver = Solver::<N>::new(spec.integrator)?;

    // Event times: input edges inside (0, T), sorted.
    let t_end = spec.duration_s;
    let mut events: Vec<f64> = spec
        .inputs
        .iter()
        .flat_map(|i| i.events())
        .chain(spec.gusts.iter().flat_map(|g| g.events()))
        .filter(|&e| e > 0.0 && e < t_end)
        .collect();
    events.sort_by(f64::total_cmp);
    events.dedup();
    let out_dt = 1.0 / spec.output_rate_hz;
    let n_out = (t_end * spec.output_rate_hz + 1e-9).floor() as usize + 1;
    let mut records: Vec<Recorder> = (0..sys.lanes())
        .map(|_| Recorder::with_capacity(n_out))
        .collect();
    let noise = sys.noise();
    let per_step = noise.is_some_and(|(m, _)| m != NoiseMode::Held);
    let noise_dt = noise
        .filter(|(m, _)| *m == NoiseMode::Held)
        .map(|(_, dt)| dt);

    // First noise sample / per-step sample.
    if noise.is_some() {
        if per_step {
            sys.per_step(solver.proposed_step());
        } else {
            sys.held(0, 0.0);
        }
    }
    let mut t = 0.0f64;
    sys.record(t, z, &mut records);
    let (mut k_out, mut k_noise, mut k_ev) = (1usize, 1u64, 0usize);
    let same = |a: f64, b: f64| a.is_finite() && (a - b).abs() <= 1e-9 * a.abs().max(1.0);
    let mut status = Status::Completed;
    let mut message = String::new();
    'outer: while t < t_end && !same(t, t_end) {
        let t_out = k_out as f64 * out_dt;
        let t_noise = noise_dt.map_or(f64::INFINITY, |dt| k_noise as f64 * dt);
        let t_ev = events.get(k_ev).copied().unwrap_or(f64::INFINITY);
        let t_stop = t_out.min(t_noise).min(t_ev).min(t_end);
        sys.set_t_mid(0.5 * (t + t_stop));
        while t < t_stop {
            if let Err(e) = sys.step(&mut solver, &mut t, z, t_stop) {
                status = match e {
                    StepError::StepSizeTooSmall { .. } => Status::StepSizeTooSmall,
                    StepError::NonFinite { .. } => Status::Diverged,
                    StepError::NewtonFailure { .. } => Status::NewtonFailure,
                };
                message = e.to_string();
                break 'outer;
            }
            if let Some(why) = sys.check(z, &spec.envelope) {
                status = if why.contains("non-finite") {
                    Status::Diverged
                } else {
                    Status::EnvelopeExceeded
                };
                message = format!("{why} at t = {t:.4} s");
                break 'outer;
            }
            if per_step {
                let h = solver.proposed_step();
                sys.per_step(h);
                solver.discontinuity();
            }
        }
        let mut restart = false;
        if same(t_noise, t_stop) {
            sys.held(k_noise, t);
            k_noise += 1;
            restart = true;
        }
        while k_ev < events.len() && same(events[k_ev], t_stop) {
            k_ev += 1;
            restart = true;
        }
        if restart {
            solver.discontinuity();
        }
        if same(t_out, t_stop) {
            sys.record(t, z, &mut records);
            k_out += 1;
        }
    }
    Ok(Integrated {
        status,
        message,
        t_end_s: t,
        stats: *solver.stats(),
        records: records.into_iter().map(Recorder::into_channels).collect(),
    })
}

fn check_envelope(z: &Z, e: &Envelope) -> Option<String> {
    if !all_finite(z) {
        return Some("non-finite state".into());
    }
    envelope_violation(z[ix::V], z[ix::ALPHA], z[ix::BETA], e)
}

/// Why (V, α, β) is outside the envelope, if it is (NaN compares as inside).
#[inline(always)]
fn envelope_violation(v: f64, a: f64, b: f64, e: &Envelope) -> Option<String> {
    if v < e.v_min_mps || v > e.v_max_mps {
        return Some(format!(
            "airspeed {v:.3} m/s outside [{}, {}]",
            e.v_min_mps, e.v_max_mps
        ));
    }
    if a.abs() > e.alpha_max_rad {
        return Some(format!(
            "|alpha| = {:.4} rad > {}",
            a.abs(),
            e.alpha_max_rad
        ));
    }
    if b.abs() > e.beta_max_rad {
        return Some(format!("|beta| = {:.4} rad > {}", b.abs(), e.beta_max_rad));
    }
    None
}

fn record(sys: &Aircraft, t: f64, z: &Z, rec: &mut Recorder) {
    let mut dz = Z::zeros();
    // Right-continuous: the inputs in force from t on.
    let (u, g, gd) = sys.inputs_at(t, t, z, &mut dz);
    let x: Vec12 = z.fixed_rows::<12>(0).into_owned();
    let outputs = sys.model.recorded_outputs(&x, &u);
    let w = sys.turb.as_ref().map_or([0.0; 3], |tb| tb.w);
    push_record(rec, t, &x.into(), &u.into(), g, gd, w, outputs);
}

/// Append one output row (in the order of [`CHANNELS`]) to a run's record.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn push_record(
    rec: &mut Recorder,
    t: f64,
    x: &[f64; 12],
    u: &[f64; 12],
    g: [f64; 3],
    gd: [f64; 3],
    w: [f64; 3],
    outputs: [f64; 4],
) {
    let mut row = [0.0; CHANNELS.len()];
    row[0] = t;
    row[1..13].copy_from_slice(x);
    row[13..25].copy_from_slice(u);
    row[25..28].copy_from_slice(&g);
    row[28..31].copy_from_slice(&gd);
    row[31..34].copy_from_slice(&w);
    row[34..38].copy_from_slice(&outputs);
    rec.push(row);
}

/// Write a run's time series to `path` (one row per output time, one column per
/// channel of [`CHANNELS`]), with the spec, status and solver statistics as metadata.
pub fn write_run(path: &std::path::Path, spec: &RunSpec, out: &RunOutput) -> Result<()> {
    let cols: Vec<&[f64]> = out.channels.iter().map(|c| c.as_slice()).collect();
    let mut meta = vec![
        (
            "beaver_mc.run_spec".to_string(),
            serde_json::to_string(spec).unwrap_or_default(),
        ),
        (
            "beaver_mc.status".to_string(),
            out.status.name().to_string(),
        ),
        ("beaver_mc.message".to_string(), out.message.clone()),
        (
            "beaver_mc.stats".to_string(),
            serde_json::to_string(&out.stats).unwrap_or_default(),
        ),
    ];
    if let Some(t) = &spec.turbulence {
        meta.push((
            "beaver_mc.turbulence.convention".into(),
            t.convention.label().into(),
        ));
        meta.push(("beaver_mc.turbulence.source".into(), t.source.clone()));
        meta.push((
            "beaver_mc.turbulence.lengths_in_convention_m".into(),
            format!("{:?}", t.params.length_in(t.convention)),
        ));
    }
    crate::output::write_f64_table(path, &CHANNELS, &cols, &meta)
}
