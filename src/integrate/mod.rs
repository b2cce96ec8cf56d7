//! Integrators written for this project: Euler, RK4, RK23 (Bogacki–Shampine),
//! RK45 (Dormand–Prince; Fehlberg variant), Adams (variable-step, variable-order
//! Adams–Bashforth–Moulton PECE, orders 1–12) and Gear (variable-step BDF 1–5 with
//! Newton iteration) behind one [`Solver`].
//!
//! # Breakpoints
//! A [`Solver`] takes one accepted step at a time towards a stop time it never steps
//! across ([`Solver::step`]); the caller places stops at noise sample boundaries, input
//! discontinuities and output times. After a *discontinuity* the caller calls
//! [`Solver::discontinuity`]: FSAL stages are dropped and multistep methods restart at
//! order 1. A plain stop (an output time) keeps all history.
//!
//! # Step-size control
//! Error norm: max over components of |e_i| / (atol + rtol·max(|x_i|, |x̂_i|)) — the
//! MATLAB/Simulink convention. Step factor 0.9·err^(−1/(q+1)) limited to [0.2, 5] for
//! the explicit Runge–Kutta pairs and to [0.2, 2] for the multistep methods (growth 1
//! after a rejection; a rejected multistep trial shrinks by at least 0.9). A step the controller wants below `min_step` is either
//! taken at `min_step` and counted ([`MinStepPolicy::Accept`], as Simulink did) or ends
//! the run with [`StepError::StepSizeTooSmall`] ([`MinStepPolicy::Fail`]).
//!
//! # Structure
//! [`Solver`] is the facade: the settings, the statistics, the step-size controller
//! shared by the adaptive families (`control`: error norm, starting step, step factor,
//! min/max step policy), and one stepper per method family owning that family's state
//! only — explicit Runge–Kutta by tableau (`erk`, which also takes the stages a system
//! computes itself, `FixedStages` and `EmbeddedStages`), Adams (`adams`) and BDF
//! (`bdf`). A stepper borrows the controller and the statistics for each step.

mod adams;
mod bdf;
mod control;
mod erk;
mod settings;
pub mod tableau;

use adams::AdamsStepper;
use bdf::BdfStepper;
pub(crate) use control::err_norm_lanes;
use control::Controller;
use erk::ErkStepper;
pub(crate) use erk::{rk_stages_array, rk_stages_lanes, ArrayRhs, LaneNeed, LanesRhs};
pub use settings::{Method, MinStepPolicy, Settings};

use crate::error::Result;
use nalgebra::{Const, DimMin, SVector};

/// A first-order ODE system dx/dt = f(t, x) of dimension `N`.
pub trait System<const N: usize> {
    /// The right-hand side at (t, x).
    fn rhs(&mut self, t: f64, x: &SVector<f64, N>) -> SVector<f64, N>;
}

/// A system that computes the stages of its fixed explicit steps (euler, rk4) itself
/// ([`Solver::step_own_fixed`]: the model inlined, compiled for the CPU, several runs in
/// SIMD lanes), with exactly the operations of the solver's own step (through
/// [`rk_stages_array`]).
pub(crate) trait FixedStages<const N: usize>: System<N> {
    /// The solution at `t_new` = t + h of one step of tableau `F` from (t, x), its last
    /// stage at exactly `t_new`.
    fn fixed_stages<const S: usize, F: tableau::ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        x: &SVector<f64, N>,
    ) -> SVector<f64, N>;
}

/// A system that also computes the stages of adaptive embedded steps (rk23, rk45,
/// rk45-fehlberg) itself ([`Solver::step_own_stages`]).
pub(crate) trait EmbeddedStages<const N: usize>: FixedStages<N> {
    /// (x_new, error estimate, last stage) of one step of tableau `F` from (t, x) to
    /// `t_new` = t + h, from the first stage `k0` = f(t, x).
    fn embedded_stages<const S: usize, F: tableau::ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        x: &SVector<f64, N>,
        k0: &SVector<f64, N>,
    ) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>);
}

impl<const N: usize, F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>> System<N> for F {
    fn rhs(&mut self, t: f64, x: &SVector<f64, N>) -> SVector<f64, N> {
        self(t, x)
    }
}

/// Work statistics of a solver.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected step attempts (error test or Newton failure).
    pub rejected: u64,
    /// Right-hand-side evaluations (including those for Jacobians and starting steps).
    pub rhs_evals: u64,
    /// Jacobian evaluations (gear).
    pub jac_evals: u64,
    /// LU factorisations (gear).
    pub lu_decomps: u64,
    /// Newton iterations that failed to converge (gear).
    pub newton_failures: u64,
    /// Steps taken at `min_step` although the error test wanted smaller.
    pub clamped_min_step: u64,
    /// Restarts after discontinuities.
    pub restarts: u64,
    /// Smallest accepted step \[s\] (∞ before the first).
    pub h_min: f64,
    /// Largest accepted step \[s\].
    pub h_max: f64,
}

impl Stats {
    fn new() -> Self {
        Stats {
            h_min: f64::INFINITY,
            ..Default::default()
        }
    }
    fn accept(&mut self, h: f64) {
        self.steps += 1;
        self.h_min = self.h_min.min(h);
        self.h_max = self.h_max.max(h);
    }
}

/// Why a step could not be taken.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The controller wanted a step below `min_step` (policy `fail`).
    #[error("step size too small at t = {t_s} s (wanted {h_wanted_s:.3e} s < min_step)")]
    StepSizeTooSmall {
        /// Time of the failure.
        t_s: f64,
        /// The step the controller asked for.
        h_wanted_s: f64,
    },
    /// The solution or its derivative became NaN/∞.
    #[error("non-finite solution at t = {t_s} s")]
    NonFinite {
        /// Time of the failure.
        t_s: f64,
    },
    /// Newton's iteration failed even at the smallest step (gear).
    #[error("Newton iteration failed at t = {t_s} s")]
    NewtonFailure {
        /// Time of the failure.
        t_s: f64,
    },
}

impl StepError {
    /// Machine-readable status name (`step_size_too_small`, `non_finite`, `newton_failure`).
    pub fn status(&self) -> &'static str {
        match self {
            StepError::StepSizeTooSmall { .. } => "step_size_too_small",
            StepError::NonFinite { .. } => "non_finite",
            StepError::NewtonFailure { .. } => "newton_failure",
        }
    }
}

/// The stepper of a solver's method family, owning only that family's state.
#[derive(Debug, Clone)]
enum Family<const N: usize>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    /// Euler, rk4, rk23, rk45, rk45-fehlberg.
    Erk(ErkStepper<N>),
    /// Adams–Bashforth–Moulton.
    Adams(AdamsStepper<N>),
    /// Gear; boxed, as its Jacobian and factors (two N×N matrices) would make every
    /// solver as large.
    Bdf(Box<BdfStepper<N>>),
}

/// A solver: settings, statistics, the shared step-size controller and the stepper of
/// the method's family. Allocation-free after `new`.
#[derive(Debug, Clone)]
pub struct Solver<const N: usize>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    settings: Settings,
    stats: Stats,
    ctl: Controller,
    family: Family<N>,
}

impl<const N: usize> Solver<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    /// A solver for validated `settings`.
    pub fn new(settings: Settings) -> Result<Self> {
        settings.validate()?;
        let family = match settings.method {
            Method::Adams => Family::Adams(AdamsStepper::new()),
            Method::Gear => Family::Bdf(Box::new(BdfStepper::new())),
            Method::Euler | Method::Rk4 | Method::Rk23 | Method::Rk45 | Method::Rk45Fehlberg => {
                Family::Erk(ErkStepper::new(&settings))
            }
        };
        Ok(Solver {
            settings,
            stats: Stats::new(),
            ctl: Controller::new(&settings),
            family,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The step the solver will try next \[s\]: `step` for fixed-step methods, the
    /// controller's proposal otherwise (the initial step, or `None`, before the first).
    pub fn proposed_step(&self) -> Option<f64> {
        match self.settings.step {
            Some(h) => Some(h),
            None => self.ctl.proposal().or(self.settings.initial_step),
        }
    }

    /// Work statistics so far.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// The right-hand side changed discontinuously at the current time: drop FSAL
    /// stages and multistep history (restart at order 1).
    pub fn discontinuity(&mut self) {
        self.stats.restarts += 1;
        match &mut self.family {
            Family::Erk(s) => s.discontinuity(),
            Family::Adams(s) => s.discontinuity(),
            Family::Bdf(s) => s.discontinuity(),
        }
    }

    /// Take one accepted step from (t, x) towards `t_stop`, never beyond it; on return
    /// `t` is the new time (exactly `t_stop` when the step reached it).
    pub fn step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        if t_stop <= *t {
            return Ok(());
        }
        let (ctl, stats) = (&mut self.ctl, &mut self.stats);
        match &mut self.family {
            Family::Erk(s) => s.step(ctl, stats, sys, t, x, t_stop),
            Family::Adams(s) => s.step(ctl, stats, sys, t, x, t_stop),
            Family::Bdf(s) => s.step(ctl, stats, sys, t, x, t_stop),
        }
    }

    /// One accepted step, as [`Solver::step`], but euler and rk4 with the stages
    /// computed by the system itself ([`FixedStages::fixed_stages`]); the same bits as
    /// the solver's own step.
    pub(crate) fn step_own_fixed<Sy: FixedStages<N>>(
        &mut self,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        if t_stop <= *t {
            return Ok(());
        }
        match &mut self.family {
            Family::Erk(s) => s.step_own_fixed(&mut self.ctl, &mut self.stats, sys, t, x, t_stop),
            _ => self.step_outlined(sys, t, x, t_stop),
        }
    }

    /// One accepted step, as [`Solver::step`], but the explicit Runge–Kutta methods
    /// (euler, rk4; rk23, rk45, rk45-fehlberg when adaptive) with the stages computed by
    /// the system itself ([`EmbeddedStages`]: the model inlined, compiled for the CPU);
    /// the same bits as the solver's own step.
    pub(crate) fn step_own_stages<Sy: EmbeddedStages<N>>(
        &mut self,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        if t_stop <= *t {
            return Ok(());
        }
        match &mut self.family {
            Family::Erk(s) => s.step_own_stages(&mut self.ctl, &mut self.stats, sys, t, x, t_stop),
            _ => self.step_outlined(sys, t, x, t_stop),
        }
    }

    /// [`Solver::step`] kept out of line for the multistep families in the own-stage
    /// entry points: inlined there, their steps' locals would enlarge the fixed steps'
    /// stack frame (measured: the lane run 9 % slower).
    #[inline(never)]
    fn step_outlined<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        self.step(sys, t, x, t_stop)
    }

    /// A step made in lanes, one evaluation at a time (the caller makes the
    /// evaluations of several runs together and keeps their states and FSAL stages,
    /// [`ErkStepper`]'s lane API): what the step from t towards `t_stop` (> t) needs
    /// next. Answer with [`Solver::lane_set_f0`], [`Solver::lane_probe`] and
    /// [`Solver::lane_start`], or [`Solver::lane_judge`]; the arithmetic, statistics and
    /// errors are those of [`Solver::step_own_stages`].
    #[inline]
    pub(crate) fn lane_need(&mut self, t: f64, t_stop: f64) -> LaneNeed {
        match &mut self.family {
            Family::Erk(s) => s.lane_need(&self.ctl, t, t_stop),
            _ => unreachable!("lanes step the adaptive explicit methods only"),
        }
    }

    /// f at the current point ([`LaneNeed::F0`]) is in place.
    #[inline]
    pub(crate) fn lane_set_f0(&mut self) {
        if let Family::Erk(s) = &mut self.family {
            s.lane_set_f0(&mut self.stats);
        }
    }

    /// Where the starting step's probe ([`LaneNeed::Start`]) evaluates f: (t1, x1),
    /// from (t, x) and f0 = f(t, x).
    pub(crate) fn lane_probe(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
        f0: &SVector<f64, N>,
        t_stop: f64,
    ) -> (f64, SVector<f64, N>) {
        match &mut self.family {
            Family::Erk(s) => s.lane_probe(&self.ctl, t, x, f0, t_stop),
            _ => unreachable!("lanes step the adaptive explicit methods only"),
        }
    }

    /// f1 at the starting step's probe from the current x and f0.
    pub(crate) fn lane_start(
        &mut self,
        x: &SVector<f64, N>,
        f0: &SVector<f64, N>,
        f1: &SVector<f64, N>,
    ) {
        if let Family::Erk(s) = &mut self.family {
            s.lane_start(&mut self.ctl, &mut self.stats, x, f0, f1);
        }
    }

    /// The tolerances (rtol, atol) of the error norm of a step made in lanes
    /// ([`control::err_norm_lanes`]).
    pub(crate) fn lane_tolerances(&self) -> (f64, f64) {
        self.ctl.tolerances()
    }

    /// The pending trial's stages are made, with error norm `err` of a solution that is
    /// `finite` or not ([`control::err_norm_lanes`]). `Ok(true)` when accepted (t
    /// advanced; the caller moves the solution and the last stage, the next f0, into
    /// place), `Ok(false)` when rejected (the next [`Solver::lane_need`] is the retry).
    #[inline]
    pub(crate) fn lane_judge(
        &mut self,
        t: &mut f64,
        err: f64,
        finite: bool,
    ) -> Result<bool, StepError> {
        match &mut self.family {
            Family::Erk(s) => s.lane_judge(&mut self.ctl, &mut self.stats, t, err, finite),
            _ => unreachable!("lanes step the adaptive explicit methods only"),
        }
    }

    /// Integrate from (t, x) to exactly `t_stop`.
    pub fn advance<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        while *t < t_stop {
            self.step(sys, t, x, t_stop)?;
        }
        Ok(())
    }
}

/// f(t, x) of `sys`, counted in `stats`.
#[inline]
fn eval<const N: usize, S: System<N>>(
    stats: &mut Stats,
    sys: &mut S,
    t: f64,
    x: &SVector<f64, N>,
) -> SVector<f64, N> {
    stats.rhs_evals += 1;
    sys.rhs(t, x)
}

/// Help text for the integrator options, shared by the CLI commands.
pub const METHODS_HELP: &str = "\
Integrators:
  euler          forward Euler, fixed step (--step)
  rk4            classical Runge-Kutta, fixed step (--step)
  rk23           Bogacki-Shampine 3(2), adaptive, FSAL
  rk45           Dormand-Prince 5(4), adaptive, FSAL (MATLAB ode45; OLOOP2's solver)
  rk45-fehlberg  Runge-Kutta-Fehlberg 4(5), adaptive (historical Simulink RK45)
  adams          variable-step variable-order Adams-Bashforth-Moulton PECE, orders 1-12
  gear           variable-step BDF orders 1-5, Newton with a reused FD Jacobian
Adaptive methods honour --rtol, --atol, --min-step, --max-step, --initial-step and
--min-step-policy accept|fail (accept: take the step at min_step and count it, as
Simulink did; fail: stop the run with status step_size_too_small). rk23/rk45 also run
at a fixed --step without error control. Every method stops exactly at breakpoints
(noise sample boundaries, input discontinuities, output times) and restarts after a
discontinuity (multistep methods at order 1).";

/// Are all components finite? One branch-free pass (vectorisable), unlike `iter().all`.
#[inline(always)]
pub fn all_finite<const N: usize>(x: &SVector<f64, N>) -> bool {
    // v − v is 0 for finite v and NaN for ±∞ and NaN; a branch-free fold of the
    // comparisons. (Four lane-wise sums of v − v instead, for wider vectors, cost more:
    // `ref_run 4` +0.6 % instructions, BENCHMARKS.md, fifth session of 2026-12-16.)
    #[allow(clippy::eq_op)]
    x.as_slice().iter().fold(true, |ok, &v| ok & (v - v == 0.0))
}

#[cfg(test)]
mod tests {
    use super::all_finite;
    use nalgebra::SVector;

    /// One non-finite component anywhere (every position, ±∞ and NaN, for the state
    /// dimensions in use: 17, 20, the lane batch's 68, and small ones) makes the state
    /// non-finite; extreme finite values and subnormals do not. Shown to fail when the
    /// last component is skipped and when NaN is taken for finite.
    fn check<const N: usize>() {
        let mut x = SVector::<f64, N>::from_fn(|i, _| (i as f64 - 7.5) * 1e300);
        x[0] = f64::MIN_POSITIVE / 4.0;
        assert!(all_finite(&x));
        for i in 0..N {
            for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
                let mut y = x;
                y[i] = bad;
                assert!(!all_finite(&y), "N = {N}, position {i}, {bad}");
            }
        }
    }

    #[test]
    fn all_finite_sees_every_component() {
        check::<1>();
        check::<3>();
        check::<4>();
        check::<17>();
        check::<20>();
        check::<68>();
    }
}
