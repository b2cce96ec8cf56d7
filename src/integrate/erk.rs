//! Explicit Runge–Kutta steps over any [`Tableau`]: fixed step, or adaptive with the
//! embedded error estimate and FSAL reuse.

use super::control::{growth, ratio, AfterStop, Controller, InitialProbe, Trial};
use super::tableau::{self, ConstTableau, Tableau};
use super::{
    all_finite, eval, EmbeddedStages, FixedStages, Method, Settings, Stats, StepError, System,
};
use crate::numerics::{Lanes, Real, LANES};
use nalgebra::SVector;

/// A right-hand side on state arrays, for [`rk_stages_array`]. Implementations mark
/// `rhs_array` `#[inline(always)]`, so that it is compiled into (and with the target
/// features of) the step that calls it; a closure would not be inlined reliably.
pub(crate) trait ArrayRhs<T, const M: usize> {
    /// dx/dt at (t, x).
    fn rhs_array(&self, t: f64, x: &[T; M]) -> [T; M];
}

/// The stages of one step of tableau `F` from (t, x) to t_new = t + h on a state array
/// of any [`Real`] type (`f64`, or several runs in SIMD lanes), from the first stage `k0`
/// = f(t, x), with the right-hand side `rhs` inlined: per element the IEEE operations of
/// the solver's own step (`ErkStepper::stages`: stage i at x + Σ (h·a_ij)·k_j, the last stage at
/// exactly `t_new`, then x + Σ (h·b_i)·k_i and the error Σ (h·e_i)·k_i, terms in order,
/// zero coefficients skipped), so the same bits. Returns (x_new, error, last stage); for
/// systems that compute their steps themselves, compiled for the CPU around the model
/// ([`super::Solver::step_own_stages`]).
#[inline(always)]
pub(crate) fn rk_stages_array<T: Real, const M: usize, const S: usize, F: ConstTableau<S>>(
    t: f64,
    t_new: f64,
    h: f64,
    x: &[T; M],
    k0: [T; M],
    rhs: &impl ArrayRhs<T, M>,
) -> ([T; M], [T; M], [T; M]) {
    let tab = &F::TAB;
    // (Every stage is overwritten before it is read; k0 as the initial value lets the
    // compiler drop the initialisation, which zeros would not.)
    let mut k = [k0; S];
    for i in 1..S {
        let mut xi = *x;
        for (j, kj) in k.iter().enumerate().take(i) {
            let a = tab.a[i][j];
            if a != 0.0 {
                let ha = h * a;
                for n in 0..M {
                    xi[n] = kj[n] * ha + xi[n];
                }
            }
        }
        let ti = if tab.c[i] == 1.0 {
            t_new
        } else {
            t + tab.c[i] * h
        };
        k[i] = rhs.rhs_array(ti, &xi);
    }
    let mut x_new = *x;
    let mut err = [T::splat(0.0); M];
    for (i, ki) in k.iter().enumerate() {
        if tab.b[i] != 0.0 {
            let hb = h * tab.b[i];
            for n in 0..M {
                x_new[n] = ki[n] * hb + x_new[n];
            }
        }
        if tab.e[i] != 0.0 {
            let he = h * tab.e[i];
            for n in 0..M {
                err[n] = ki[n] * he + err[n];
            }
        }
    }
    (x_new, err, k[S - 1])
}

/// A right-hand side of runs in SIMD lanes, each lane at its own time, for
/// [`rk_stages_lanes`] (marked `#[inline(always)]` as [`ArrayRhs`]).
pub(crate) trait LanesRhs<T, const M: usize> {
    /// dx/dt of lane l at (t\[l\], lane l of x).
    fn rhs_lanes(&self, t: [f64; LANES], x: &[T; M]) -> [T; M];
}

/// [`rk_stages_array`] for runs in lanes that each take a step of their own: lane l
/// steps from t\[l\] to t_new\[l\] = t\[l\] + h\[l\]. Per lane the IEEE operations of
/// [`rk_stages_array`] (h·a_ij formed per lane, then the same products and sums), so
/// lane l equals the single run's step of (t\[l\], h\[l\]) bit for bit.
#[inline(always)]
pub(crate) fn rk_stages_lanes<T: Lanes, const M: usize, const S: usize, F: ConstTableau<S>>(
    t: [f64; LANES],
    t_new: [f64; LANES],
    h: [f64; LANES],
    x: &[T; M],
    k0: [T; M],
    rhs: &impl LanesRhs<T, M>,
) -> ([T; M], [T; M], [T; M]) {
    let tab = &F::TAB;
    let h_times = |c: f64| T::from(std::array::from_fn(|l| h[l] * c));
    let mut k = [k0; S];
    for i in 1..S {
        let mut xi = *x;
        for (j, kj) in k.iter().enumerate().take(i) {
            let a = tab.a[i][j];
            if a != 0.0 {
                let ha = h_times(a);
                for n in 0..M {
                    xi[n] = kj[n] * ha + xi[n];
                }
            }
        }
        let ti = std::array::from_fn(|l| {
            if tab.c[i] == 1.0 {
                t_new[l]
            } else {
                t[l] + tab.c[i] * h[l]
            }
        });
        k[i] = rhs.rhs_lanes(ti, &xi);
    }
    let mut x_new = *x;
    let mut err = [T::splat(0.0); M];
    for (i, ki) in k.iter().enumerate() {
        if tab.b[i] != 0.0 {
            let hb = h_times(tab.b[i]);
            for n in 0..M {
                x_new[n] = ki[n] * hb + x_new[n];
            }
        }
        if tab.e[i] != 0.0 {
            let he = h_times(tab.e[i]);
            for n in 0..M {
                err[n] = ki[n] * he + err[n];
            }
        }
    }
    (x_new, err, k[S - 1])
}

/// The explicit Runge–Kutta stepper: the method's tableau (chosen by `method`), its
/// stage storage (up to 7 stages) and the FSAL derivative at the current point. Fixed
/// steps (euler, rk4; rk23/rk45/rk45-fehlberg given a step) take `h_fixed`; adaptive
/// ones are sized by the shared [`Controller`]. A system may compute the stages itself
/// ([`ErkStepper::step_own_fixed`], [`ErkStepper::step_own_stages`]).
#[derive(Debug, Clone)]
pub(super) struct ErkStepper<const N: usize> {
    method: Method,
    /// No error control: every step is `h_fixed` (or shorter, to land on a stop).
    fixed: bool,
    /// The fixed step [s].
    h_fixed: f64,
    k: [SVector<f64, N>; 7],
    /// f(t, x) at the current point, valid when `f_valid`.
    f0: SVector<f64, N>,
    f_valid: bool,
    /// Where a step made in lanes stands ([`ErkStepper::lane_need`]).
    lane: LaneStep<N>,
}

impl<const N: usize> ErkStepper<N> {
    /// The stepper of validated `settings` (an explicit Runge–Kutta method).
    pub(super) fn new(settings: &Settings) -> Self {
        debug_assert!(!matches!(settings.method, Method::Adams | Method::Gear));
        ErkStepper {
            method: settings.method,
            fixed: settings.method.is_fixed_step() || settings.step.is_some(),
            h_fixed: settings.step.unwrap_or(settings.max_step),
            k: [SVector::zeros(); 7],
            f0: SVector::zeros(),
            f_valid: false,
            lane: LaneStep::default(),
        }
    }

    /// The right-hand side jumped at the current point: the FSAL stage is stale.
    pub(super) fn discontinuity(&mut self) {
        self.f_valid = false;
    }

    /// One accepted step from (t, x) towards `t_stop` (> t), the stages through
    /// [`System::rhs`].
    pub(super) fn step<Sy: System<N>>(
        &mut self,
        ctl: &mut Controller,
        stats: &mut Stats,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        match (self.method, self.fixed) {
            (Method::Euler, _) => self.fixed(&tableau::EULER, stats, sys, t, x, t_stop),
            (Method::Rk4, _) => self.fixed(&tableau::RK4, stats, sys, t, x, t_stop),
            (Method::Rk23, true) => self.fixed(&tableau::BS23, stats, sys, t, x, t_stop),
            (Method::Rk45, true) => self.fixed(&tableau::DOPRI5, stats, sys, t, x, t_stop),
            (Method::Rk45Fehlberg, true) => self.fixed(&tableau::RKF45, stats, sys, t, x, t_stop),
            (Method::Rk23, false) => self.adaptive(&tableau::BS23, ctl, stats, sys, t, x, t_stop),
            (Method::Rk45, false) => self.adaptive(&tableau::DOPRI5, ctl, stats, sys, t, x, t_stop),
            (Method::Rk45Fehlberg, false) => {
                self.adaptive(&tableau::RKF45, ctl, stats, sys, t, x, t_stop)
            }
            (Method::Adams | Method::Gear, _) => unreachable!("not an explicit RK method"),
        }
    }

    /// [`ErkStepper::step`] kept out of line for the own-stage paths' fallback: inlined
    /// into [`ErkStepper::step_own_fixed`], the generic steps' locals would enlarge the
    /// fixed steps' stack frame (measured with all families inlined: the lane run 9 %
    /// slower).
    #[inline(never)]
    fn step_outlined<Sy: System<N>>(
        &mut self,
        ctl: &mut Controller,
        stats: &mut Stats,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        self.step(ctl, stats, sys, t, x, t_stop)
    }

    /// One accepted step, as [`ErkStepper::step`], but euler and rk4 with the stages
    /// computed by the system itself ([`FixedStages::fixed_stages`]); the same bits.
    pub(super) fn step_own_fixed<Sy: FixedStages<N>>(
        &mut self,
        ctl: &mut Controller,
        stats: &mut Stats,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        use tableau::{EulerTab, Rk4Tab};
        match self.method {
            Method::Euler => self.own_fixed::<1, EulerTab, _>(stats, sys, t, x, t_stop),
            Method::Rk4 => self.own_fixed::<4, Rk4Tab, _>(stats, sys, t, x, t_stop),
            _ => self.step_outlined(ctl, stats, sys, t, x, t_stop),
        }
    }

    /// One accepted step, as [`ErkStepper::step`], but every explicit method (rk23,
    /// rk45, rk45-fehlberg when adaptive; the fixed ones as in
    /// [`ErkStepper::step_own_fixed`]) with the stages computed by the system itself
    /// ([`EmbeddedStages`]); the same bits.
    pub(super) fn step_own_stages<Sy: EmbeddedStages<N>>(
        &mut self,
        ctl: &mut Controller,
        stats: &mut Stats,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        use tableau::{Bs23Tab, Dopri5Tab, Rkf45Tab};
        match (self.method, self.fixed) {
            (Method::Rk23, false) => {
                self.own_adaptive::<4, Bs23Tab, _>(ctl, stats, sys, t, x, t_stop)
            }
            (Method::Rk45, false) => {
                self.own_adaptive::<7, Dopri5Tab, _>(ctl, stats, sys, t, x, t_stop)
            }
            (Method::Rk45Fehlberg, false) => {
                self.own_adaptive::<6, Rkf45Tab, _>(ctl, stats, sys, t, x, t_stop)
            }
            _ => self.step_own_fixed(ctl, stats, sys, t, x, t_stop),
        }
    }

    /// Stages of one step of size h from (t, x) to `t_new` (the last stage exactly
    /// there, for left-continuous breakpoint handling) from k_0 = f0; returns (x_new,
    /// error vector).
    #[allow(clippy::too_many_arguments)]
    fn stages<const S: usize, Sy: System<N>>(
        &mut self,
        tab: &Tableau<S>,
        stats: &mut Stats,
        sys: &mut Sy,
        t: f64,
        t_new: f64,
        x: &SVector<f64, N>,
        h: f64,
    ) -> (SVector<f64, N>, SVector<f64, N>) {
        self.k[0] = self.f0;
        for i in 1..S {
            let mut xi = *x;
            for j in 0..i {
                let a = tab.a[i][j];
                if a != 0.0 {
                    xi.axpy(h * a, &self.k[j], 1.0);
                }
            }
            let ti = if tab.c[i] == 1.0 {
                t_new
            } else {
                t + tab.c[i] * h
            };
            self.k[i] = eval(stats, sys, ti, &xi);
        }
        let mut x_new = *x;
        let mut err = SVector::<f64, N>::zeros();
        for i in 0..S {
            if tab.b[i] != 0.0 {
                x_new.axpy(h * tab.b[i], &self.k[i], 1.0);
            }
            if tab.e[i] != 0.0 {
                err.axpy(h * tab.e[i], &self.k[i], 1.0);
            }
        }
        (x_new, err)
    }

    fn ensure_f0<Sy: System<N>>(
        &mut self,
        stats: &mut Stats,
        sys: &mut Sy,
        t: f64,
        x: &SVector<f64, N>,
    ) {
        if !self.f_valid {
            self.f0 = eval(stats, sys, t, x);
            self.f_valid = true;
        }
    }

    /// Size h and end time of the next fixed step from t towards `t_stop`: shortened
    /// only to land on `t_stop`, and only when within round-off of a full step of it
    /// (the end is then exactly `t_stop`).
    #[inline]
    fn fixed_step_to(&self, t: f64, t_stop: f64) -> (f64, f64) {
        let h_nom = self.h_fixed;
        let rem = t_stop - t;
        if h_nom >= rem * (1.0 - 1e-9) {
            (rem, t_stop)
        } else {
            (h_nom, t + h_nom)
        }
    }

    /// One fixed step, shortened only to land on `t_stop`.
    fn fixed<const S: usize, Sy: System<N>>(
        &mut self,
        tab: &Tableau<S>,
        stats: &mut Stats,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        let (h, t_new) = self.fixed_step_to(*t, t_stop);
        self.f_valid = false; // fixed steps here are not FSAL
        self.ensure_f0(stats, sys, *t, x);
        let (x_new, _) = self.stages(tab, stats, sys, *t, t_new, x, h);
        self.f_valid = false;
        accept_fixed(stats, t, x, x_new, t_new, h)
    }

    /// One fixed step of tableau `F` (euler or rk4) with the stages computed by `sys`:
    /// step size, landing on `t_stop`, the finiteness check and the statistics (S
    /// right-hand sides per step) are the stepper's.
    #[inline]
    fn own_fixed<const S: usize, F: ConstTableau<S>, Sy: FixedStages<N>>(
        &mut self,
        stats: &mut Stats,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        let (h, t_new) = self.fixed_step_to(*t, t_stop);
        let x_new = sys.fixed_stages::<S, F>(*t, t_new, h, x);
        stats.rhs_evals += S as u64;
        accept_fixed(stats, t, x, x_new, t_new, h)
    }

    /// One accepted adaptive step, the stages through [`System::rhs`].
    #[allow(clippy::too_many_arguments)]
    fn adaptive<const S: usize, Sy: System<N>>(
        &mut self,
        tab: &Tableau<S>,
        ctl: &mut Controller,
        stats: &mut Stats,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        let stages = |s: &mut Self, stats: &mut Stats, sys: &mut Sy, t, x: &_, tr: &Trial| {
            s.stages(tab, stats, sys, t, tr.t_new, x, tr.h)
        };
        self.adaptive_by(tab, ctl, stats, sys, t, x, t_stop, stages)
    }

    /// One accepted adaptive step of tableau `F` with the stages computed by `sys`
    /// ([`EmbeddedStages::embedded_stages`]); step control, FSAL and statistics the
    /// stepper's.
    fn own_adaptive<const S: usize, F: ConstTableau<S>, Sy: EmbeddedStages<N>>(
        &mut self,
        ctl: &mut Controller,
        stats: &mut Stats,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        let stages = |s: &mut Self, stats: &mut Stats, sys: &mut Sy, t, x: &_, tr: &Trial| {
            let (x_new, err, k_last) = sys.embedded_stages::<S, F>(t, tr.t_new, tr.h, x, &s.f0);
            // The last stage (FSAL) and the S − 1 evaluations after f0, as `stages`
            // leaves them.
            s.k[S - 1] = k_last;
            stats.rhs_evals += S as u64 - 1;
            (x_new, err)
        };
        self.adaptive_by(&F::TAB, ctl, stats, sys, t, x, t_stop, stages)
    }

    /// One accepted adaptive step of `tab`, each trial's stages from `stages(stepper,
    /// stats, sys, t, x, trial)`, which returns (x_new, error) with the last stage in
    /// `k[S − 1]` and the S − 1 evaluations counted, as [`ErkStepper::stages`] does.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn adaptive_by<const S: usize, Sy: System<N>>(
        &mut self,
        tab: &Tableau<S>,
        ctl: &mut Controller,
        stats: &mut Stats,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
        mut stages: impl FnMut(
            &mut Self,
            &mut Stats,
            &mut Sy,
            f64,
            &SVector<f64, N>,
            &Trial,
        ) -> (SVector<f64, N>, SVector<f64, N>),
    ) -> Result<(), StepError> {
        self.ensure_f0(stats, sys, *t, x);
        if !ctl.has_proposal() {
            let f0 = self.f0;
            let h0 = ctl.initial_step(stats, sys, *t, x, &f0, tab.order, t_stop);
            ctl.start(h0);
        }
        let mut grow_limit = 5.0;
        loop {
            let trial = ctl.trial(*t, t_stop);
            let (x_new, e) = stages(self, stats, sys, *t, x, &trial);
            let (q, fsal) = (tab.err_order, tab.fsal);
            if self.judge(
                (q, fsal, S - 1),
                ctl,
                stats,
                t,
                x,
                &trial,
                x_new,
                &e,
                &mut grow_limit,
            )? {
                return Ok(());
            }
        }
    }

    /// Accept or reject the trial step `trial` from (t, x) of a tableau with error order
    /// q and the FSAL property `fsal`, with solution `x_new` and error estimate `e` (its
    /// last stage in `k[last]`): on acceptance the new point, the FSAL stage, the next
    /// proposal (growth at most `grow_limit`) and `Ok(true)`; on rejection the next
    /// trial's step, `grow_limit` 1 and `Ok(false)`; the controller's error when the run
    /// cannot go on.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn judge(
        &mut self,
        (q, fsal, last): (u32, bool, usize),
        ctl: &mut Controller,
        stats: &mut Stats,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        trial: &Trial,
        x_new: SVector<f64, N>,
        e: &SVector<f64, N>,
        grow_limit: &mut f64,
    ) -> Result<bool, StepError> {
        let finite = all_finite(&x_new);
        let err = if finite {
            ctl.err_norm(e, x, &x_new)
        } else {
            f64::INFINITY
        };
        if self.decide((q, fsal), ctl, stats, t, trial, err, finite, grow_limit)? {
            if fsal {
                self.f0 = self.k[last];
            }
            *x = x_new;
            return Ok(true);
        }
        Ok(false)
    }

    /// The scalar half of [`ErkStepper::judge`], given the trial's error norm `err` and
    /// whether its solution is `finite`: on acceptance t, the next proposal, the FSAL
    /// flag and the statistics (the caller moves the state and the FSAL stage).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn decide(
        &mut self,
        (q, fsal): (u32, bool),
        ctl: &mut Controller,
        stats: &mut Stats,
        t: &mut f64,
        trial: &Trial,
        err: f64,
        finite: bool,
        grow_limit: &mut f64,
    ) -> Result<bool, StepError> {
        let q = q as f64;
        if ctl.accepts(stats, err, trial, finite) {
            let h_next = trial.h * ratio(growth(err, q), *grow_limit);
            ctl.accepted(trial, h_next, AfterStop::KeepProposal);
            self.f_valid = fsal;
            *t = trial.t_new;
            stats.accept(trial.h);
            return Ok(true);
        }
        *grow_limit = 1.0;
        ctl.rejected(stats, *t, trial, err, q, finite, 1.0)?;
        Ok(false)
    }
}

/// What the next evaluation of an adaptive step made in lanes is
/// ([`ErkStepper::lane_need`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum LaneNeed {
    /// f at the current point (the FSAL stage is stale).
    F0,
    /// f at the starting-step estimate's probe ([`ErkStepper::lane_probe`] says
    /// where).
    Start,
    /// The stages of a trial step of h to t_new, from the first stage f0.
    Trial {
        /// The step.
        h: f64,
        /// Its end (exactly the stop when it reaches it).
        t_new: f64,
    },
}

/// Where a lane stands inside one adaptive step (the locals of
/// [`ErkStepper::adaptive_by`] kept between the evaluations made in lanes).
#[derive(Debug, Clone, Copy)]
pub(super) struct LaneStep<const N: usize> {
    /// A step has begun (f0 and the start may be done, trials may have failed).
    in_step: bool,
    /// The growth limit of the step's next acceptance: 5, or 1 after a rejection.
    grow_limit: f64,
    /// The starting-step probe awaiting f(t1, x1).
    probe: Option<InitialProbe<N>>,
    /// The trial awaiting its stages.
    trial: Option<Trial>,
}

impl<const N: usize> Default for LaneStep<N> {
    fn default() -> Self {
        LaneStep {
            in_step: false,
            grow_limit: 5.0,
            probe: None,
            trial: None,
        }
    }
}

/// Steps made in lanes: the caller keeps the state x and the FSAL stage f0 of every
/// lane (state-major, side by side, so that the lane-wise calls read them in place;
/// the stepper's own `f0` is unused), makes the evaluations and the error norm
/// ([`super::control::err_norm_lanes`]) of all lanes together, and moves the accepted
/// lanes' solutions and last stages into place; the stepper takes every decision of
/// [`ErkStepper::adaptive_by`], in its order.
impl<const N: usize> ErkStepper<N> {
    /// The tableau's (order, error order, FSAL, stages) of an adaptive method.
    fn lane_tab(&self) -> (u32, u32, bool, usize) {
        fn of<const S: usize>(t: &Tableau<S>) -> (u32, u32, bool, usize) {
            (t.order, t.err_order, t.fsal, S)
        }
        match self.method {
            Method::Rk23 => of(&tableau::BS23),
            Method::Rk45 => of(&tableau::DOPRI5),
            Method::Rk45Fehlberg => of(&tableau::RKF45),
            _ => unreachable!("lanes step the adaptive explicit methods only"),
        }
    }

    /// The next evaluation the step from t towards `t_stop` needs, in the order of
    /// [`ErkStepper::adaptive_by`]: f0 when stale, the starting step's probe when there
    /// is no proposal, then trials until one is accepted.
    #[inline]
    pub(super) fn lane_need(&mut self, ctl: &Controller, t: f64, t_stop: f64) -> LaneNeed {
        if !self.lane.in_step {
            self.lane = LaneStep {
                in_step: true,
                ..LaneStep::default()
            };
        }
        if !self.f_valid {
            return LaneNeed::F0;
        }
        if !ctl.has_proposal() {
            return LaneNeed::Start;
        }
        let trial = ctl.trial(t, t_stop);
        self.lane.trial = Some(trial);
        LaneNeed::Trial {
            h: trial.h,
            t_new: trial.t_new,
        }
    }

    /// The probe (t1, x1) of [`LaneNeed::Start`] from (t, x) with f0 = f(t, x).
    pub(super) fn lane_probe(
        &mut self,
        ctl: &Controller,
        t: f64,
        x: &SVector<f64, N>,
        f0: &SVector<f64, N>,
        t_stop: f64,
    ) -> (f64, SVector<f64, N>) {
        let probe = ctl.initial_probe(t, x, f0, t_stop);
        self.lane.probe = Some(probe);
        (probe.t1, probe.x1)
    }

    /// f at the current point, asked for by [`LaneNeed::F0`], is in place (counted).
    #[inline]
    pub(super) fn lane_set_f0(&mut self, stats: &mut Stats) {
        stats.rhs_evals += 1;
        self.f_valid = true;
    }

    /// f1 = f at the probe of [`LaneNeed::Start`] (counted) from (x, f0): the
    /// controller starts with the estimated step.
    pub(super) fn lane_start(
        &mut self,
        ctl: &mut Controller,
        stats: &mut Stats,
        x: &SVector<f64, N>,
        f0: &SVector<f64, N>,
        f1: &SVector<f64, N>,
    ) {
        stats.rhs_evals += 1;
        let probe = self.lane.probe.take().expect("a probe is pending");
        let (order, ..) = self.lane_tab();
        let h0 = ctl.initial_finish(x, f0, &probe, f1, order);
        ctl.start(h0);
    }

    /// The stages of [`LaneNeed::Trial`] are made (the S − 1 evaluations after f0
    /// counted here), with the error norm `err` of a solution that is `finite` or not:
    /// accepted (`Ok(true)`, t advanced: the caller moves the solution and the last
    /// stage, the next f0 when FSAL, into place) or rejected (`Ok(false)`), as
    /// [`ErkStepper::adaptive_by`] judges.
    #[inline]
    pub(super) fn lane_judge(
        &mut self,
        ctl: &mut Controller,
        stats: &mut Stats,
        t: &mut f64,
        err: f64,
        finite: bool,
    ) -> Result<bool, StepError> {
        let trial = self.lane.trial.take().expect("a trial is pending");
        let (_, err_order, fsal, s) = self.lane_tab();
        stats.rhs_evals += s as u64 - 1;
        let mut grow = self.lane.grow_limit;
        let tab = (err_order, fsal);
        let r = self.decide(tab, ctl, stats, t, &trial, err, finite, &mut grow);
        self.lane.grow_limit = grow;
        if matches!(r, Ok(true) | Err(_)) {
            self.lane.in_step = false;
        }
        r
    }
}

/// Accept the fixed step to (t_new, x_new) of size h, unless x_new is not finite.
#[inline]
fn accept_fixed<const N: usize>(
    stats: &mut Stats,
    t: &mut f64,
    x: &mut SVector<f64, N>,
    x_new: SVector<f64, N>,
    t_new: f64,
    h: f64,
) -> Result<(), StepError> {
    if !all_finite(&x_new) {
        return Err(StepError::NonFinite { t_s: *t });
    }
    *x = x_new;
    *t = t_new;
    stats.accept(h);
    Ok(())
}
