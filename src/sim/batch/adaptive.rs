//! Adaptive runs of one cell in lanes (rk23, rk45, rk45-fehlberg): each lane keeps the
//! single run's integration loop ([`LaneLoop`]: its time, solver, stops, noise, status),
//! the lanes advancing in lockstep iterations that make the evaluations their steps need
//! together (docs/numerics.md §5). Every lane's output equals its single run bit for bit.

use super::*;
/// The batch's right-hand side with each lane at its own time and on its own segment
/// (adaptive steps), the held noise `w` of its lanes.
struct LaneTimesRhs<'b, 'a, T> {
    batch: &'b Batch<'a>,
    w: Option<[T; 3]>,
}

impl<T: Lanes> LanesRhs<T, NZ> for LaneTimesRhs<'_, '_, T> {
    #[inline(always)]
    fn rhs_lanes(&self, t: [f64; LANES], z: &[T; NZ]) -> [T; NZ] {
        self.batch.rhs_lane_times(t, self.w, z)
    }
}

impl Batch<'_> {
    /// [`Batch::inputs`] (its full input vector) with lane l at time t\[l\] and its
    /// discontinuous signals at its own segment's midpoint: per lane the operations of
    /// [`Aircraft::inputs_at`], in its order.
    #[inline(always)]
    fn inputs_lane_times<T: Lanes>(
        &self,
        t: [f64; LANES],
        w: Option<[T; 3]>,
        xf: [T; 5],
    ) -> ([T; 12], [T; 5]) {
        let a0 = &self.lanes[0];
        // Input k of lane l at us[k][l]. (Loops, not `array::from_fn` of each lane's
        // inputs: that closure was not inlined, and its result was copied out.)
        let mut us = [[0.0; LANES]; 12];
        for (l, a) in self.lanes.iter().enumerate().take(LANES) {
            for (k, uk) in us.iter_mut().enumerate() {
                uk[l] = a.u0[k];
            }
            for i in a.inputs {
                let ts = if i.shape == crate::sim::Shape::Block {
                    a.t_mid
                } else {
                    t[l]
                };
                us[i.control.index()][l] += i.value(ts);
            }
        }
        let mut u: [T; 12] = std::array::from_fn(|k| T::from(us[k]));
        let mut dxf = [T::splat(0.0); 5];
        if let (Some(tb), Some(w)) = (&a0.turb, w) {
            let (dx, g, gd) = if self.vk_own_time {
                // von Kármán: each lane's modal filters at its own time, as alone (the
                // states are not in z: no derivatives there).
                let (g, gd) = self.vk_lane_times(t, w);
                ([T::splat(0.0); 5], g, gd)
            } else {
                continuous_filters(&tb.c0, w, xf)
            };
            dxf = dx;
            for a in 0..3 {
                u[6 + a] = u[6 + a] + g[a];
                u[9 + a] = u[9 + a] + gd[a];
            }
        }
        for gu in a0.gusts {
            let v: [(f64, f64); LANES] = std::array::from_fn(|l| gu.value(t[l]));
            let i = gu.axis.index();
            u[6 + i] = u[6 + i] + T::from(std::array::from_fn(|l| v[l].0));
            u[9 + i] = u[9 + i] + T::from(std::array::from_fn(|l| v[l].1));
        }
        (u, dxf)
    }

    /// The von Kármán gusts and rates of every lane at its own time t\[l\] under its
    /// noise (lane l of `w`): lane l is [`crate::sim::turb::VonKarman::eval`] of run l,
    /// the very call of the run made alone.
    #[inline(always)]
    fn vk_lane_times<T: Lanes>(&self, t: [f64; LANES], w: [T; 3]) -> ([T; 3], [T; 3]) {
        let w: [[f64; LANES]; 3] = w.map(Into::into);
        let mut g = [[0.0; LANES]; 3];
        let mut gd = [[0.0; LANES]; 3];
        for (l, a) in self.lanes.iter().enumerate().take(LANES) {
            let vk = a
                .turb
                .as_ref()
                .and_then(|tb| tb.vk_constant())
                .expect("every lane of a von Kármán cell");
            for ax in 0..3 {
                (g[ax][l], gd[ax][l]) = vk.eval(ax, t[l], t[l], vk.v0, w[ax][l]);
            }
        }
        (g.map(T::from), gd.map(T::from))
    }

    /// [`Batch::rhs_lanes`] with lane l at time t\[l\] ([`Batch::inputs_lane_times`]).
    #[inline(always)]
    fn rhs_lane_times<T: Lanes>(&self, t: [f64; LANES], w: Option<[T; 3]>, z: &[T; NZ]) -> [T; NZ] {
        let xf: [T; 5] = std::array::from_fn(|k| z[12 + k]);
        let (u, dxf) = self.inputs_lane_times(t, w, xf);
        let x: [T; 12] = std::array::from_fn(|i| z[i]);
        let xd = self.lanes[0].model.derivatives_t(&x, &u);
        std::array::from_fn(|i| if i < 12 { xd[i] } else { dxf[i - 12] })
    }

    /// f of every lane at (t\[l\], lane l of z) into `out` (one evaluation in lanes).
    fn eval_lane_times(&self, t: [f64; LANES], z: &ZB, out: &mut ZB) {
        #[inline(always)]
        fn go<T: Lanes>(b: &Batch, t: [f64; LANES], z: &ZB, out: &mut ZB) {
            let x: [T; NZ] = to_lanes(z);
            into_lanes(&b.rhs_lane_times(t, b.noise_lanes::<T>(), &x), out);
        }
        avx_or_portable_on(
            out,
            #[inline(always)]
            |out| go::<F64x4Avx>(self, t, z, out),
            #[inline(always)]
            |out| go::<F64x4>(self, t, z, out),
        )
    }

    /// One trial step of tableau `F` in every lane, lane l from (t\[l\], lane l of z)
    /// with first stage lane l of k0 by h\[l\] to t_new\[l\]: (x_new, error, last stage)
    /// into `out`, state-major as z, and each lane's error norm with tolerances
    /// `tol[l]`. (Written in place, not returned: the results of the AVX frame would be
    /// copied out.)
    fn trial_lanes<const S: usize, F: ConstTableau<S>>(
        &self,
        (t, t_new, h): ([f64; LANES], [f64; LANES], [f64; LANES]),
        tol: [(f64, f64); LANES],
        z: &ZB,
        k0: &ZB,
        out: &mut TrialOut,
    ) {
        #[inline(always)]
        fn go<T: Lanes, const S: usize, F: ConstTableau<S>>(
            b: &Batch,
            (t, t_new, h): ([f64; LANES], [f64; LANES], [f64; LANES]),
            tol: [(f64, f64); LANES],
            z: &ZB,
            k0: &ZB,
            out: &mut TrialOut,
        ) {
            let x: [T; NZ] = to_lanes(z);
            let k0: [T; NZ] = to_lanes(k0);
            let rhs = LaneTimesRhs {
                batch: b,
                w: b.noise_lanes::<T>(),
            };
            let (x_new, err, k_last) = rk_stages_lanes::<T, NZ, S, F>(t, t_new, h, &x, k0, &rhs);
            into_lanes(&x_new, &mut out.x_new);
            into_lanes(&err, &mut out.err);
            into_lanes(&k_last, &mut out.k_last);
            // Here, to be compiled with the step's target features (AVX: 4 lanes a
            // vector instruction).
            (out.finite, out.norm) =
                err_norm_lanes(tol, out.err.as_slice(), z.as_slice(), out.x_new.as_slice());
        }
        let th = (t, t_new, h);
        avx_or_portable_on(
            out,
            #[inline(always)]
            |out| go::<F64x4Avx, S, F>(self, th, tol, z, k0, out),
            #[inline(always)]
            |out| go::<F64x4, S, F>(self, th, tol, z, k0, out),
        )
    }
}

/// Lane vectors into a batch state (state-major, as [`from_lanes`]) in place.
#[inline(always)]
fn into_lanes<T: Lanes>(v: &[T; NZ], out: &mut ZB) {
    for (i, &vi) in v.iter().enumerate() {
        let a: [f64; LANES] = vi.into();
        out.as_mut_slice()[LANES * i..LANES * (i + 1)].copy_from_slice(&a);
    }
}

/// A trial step's results in every lane, state-major ([`Batch::trial_lanes`]), and
/// per lane whether the solution is finite and the error norm
/// ([`err_norm_lanes`]).
struct TrialOut {
    x_new: ZB,
    err: ZB,
    k_last: ZB,
    finite: [bool; LANES],
    norm: [f64; LANES],
}

/// Lane l of `from` into lane l of `to`.
#[inline(always)]
fn copy_lane(from: &ZB, to: &mut ZB, l: usize) {
    for i in 0..NZ {
        to[LANES * i + l] = from[LANES * i + l];
    }
}

/// `v` with the lanes not in `want` holding the first wanted lane's values (so that no
/// lane computes on an ended run's state; their results are dropped), or `None` when
/// every lane is wanted (or none is).
fn donor_filled(want: [bool; LANES], v: &ZB) -> Option<ZB> {
    let d = want.iter().position(|&w| w)?;
    if want == [true; LANES] {
        return None;
    }
    let mut o = *v;
    for l in (0..LANES).filter(|&l| !want[l]) {
        for i in 0..NZ {
            o[LANES * i + l] = v[LANES * i + d];
        }
    }
    Some(o)
}

/// [`check_envelope`] of lane l of z, reading the lane in place when it is finite (its
/// envelope test then is all of the check, as in [`Plant::check`] of the batch).
fn check_lane(z: &ZB, l: usize, e: &Envelope) -> Option<Violation> {
    let at = |i: usize| z[LANES * i + l];
    #[allow(clippy::eq_op)]
    let finite = (0..NZ).all(|i| at(i) - at(i) == 0.0);
    if !finite {
        return check_envelope(&lane_of(z, l), e);
    }
    envelope_violation(at(ix::V), at(ix::ALPHA), at(ix::BETA), e)
}

/// What the lanes of one cell share in the integration loop: the stops and the
/// envelope of [`integrate`], the same for every run of the cell.
struct LoopPlan<'s> {
    spec: &'s RunSpec,
    events: Vec<f64>,
    t_end: f64,
    out_dt: f64,
    noise_dt: Option<f64>,
    per_step: bool,
}

/// Are a and b the same time (the loop's tolerance of [`integrate`])?
fn same(a: f64, b: f64) -> bool {
    a.is_finite() && (a - b).abs() <= 1e-9 * a.abs().max(1.0)
}

/// One run's place in the integration loop of [`integrate`] — its locals but the state,
/// which the lanes keep side by side ([`LaneStates`]) — for runs made in lanes whose
/// steps differ (adaptive methods): every decision of that loop, taken per lane, in
/// its order. The methods that read the state take the lanes' states `zs` and the
/// lane's index.
struct LaneLoop {
    solver: Solver<NZ>,
    t: f64,
    t_before: f64,
    k_out: usize,
    k_noise: u64,
    k_ev: usize,
    t_out: f64,
    t_noise: f64,
    t_stop: f64,
    status: Status,
    message: String,
    /// Ended (completed or failed): the lane takes no further part.
    done: bool,
    /// The lane is at an output time whose record is still to be made: the lanes'
    /// records of one time are made together ([`record_due`]).
    record_due: bool,
}

impl LaneLoop {
    /// The loop's start: the first noise sample, the record at t = 0 and the first
    /// segment.
    fn start(plan: &LoopPlan, a: &mut Aircraft, z: &Z, rec: &mut Recorder) -> Result<Self> {
        let solver = Solver::<NZ>::new(plan.spec.integrator)?;
        if a.noise().is_some() {
            if plan.per_step {
                // The air path is read only by varying von Kármán filters, never in lanes.
                a.per_step(0.0, 0.0, solver.proposed_step());
            } else {
                a.held(0, 0.0, 0.0);
            }
        }
        Plant::<NZ>::record(a, 0.0, z, std::slice::from_mut(rec));
        let mut me = LaneLoop {
            solver,
            t: 0.0,
            t_before: 0.0,
            k_out: 1,
            k_noise: 1,
            k_ev: 0,
            t_out: 0.0,
            t_noise: 0.0,
            t_stop: 0.0,
            status: Status::Completed,
            message: String::new(),
            done: false,
            record_due: false,
        };
        // (No record can be due yet: the state is not read.)
        me.next_segment(plan, a, rec, &ZB::zeros(), 0);
        Ok(me)
    }

    /// From the head of the outer loop: the next segment with a step to take, or the
    /// end of the run.
    fn next_segment(
        &mut self,
        plan: &LoopPlan,
        a: &mut Aircraft,
        rec: &mut Recorder,
        zs: &ZB,
        l: usize,
    ) {
        loop {
            let t = self.t;
            // The condition of `integrate`'s outer loop, as written there.
            let go_on = t < plan.t_end && !same(t, plan.t_end);
            if !go_on {
                self.done = true;
                return;
            }
            self.t_out = self.k_out as f64 * plan.out_dt;
            self.t_noise = plan
                .noise_dt
                .map_or(f64::INFINITY, |dt| self.k_noise as f64 * dt);
            let t_ev = plan.events.get(self.k_ev).copied().unwrap_or(f64::INFINITY);
            self.t_stop = self.t_out.min(self.t_noise).min(t_ev).min(plan.t_end);
            a.set_t_mid(0.5 * (t + self.t_stop));
            if t < self.t_stop {
                self.t_before = t;
                return;
            }
            self.end_segment(plan, a, rec, zs, l);
        }
    }

    /// At the stop: the noise sample, input edges, restart, record.
    fn end_segment(
        &mut self,
        plan: &LoopPlan,
        a: &mut Aircraft,
        rec: &mut Recorder,
        zs: &ZB,
        l: usize,
    ) {
        let mut restart = false;
        if same(self.t_noise, self.t_stop) {
            // The air path is read only by varying von Kármán filters, never in lanes.
            a.held(self.k_noise, self.t, 0.0);
            self.k_noise += 1;
            restart = true;
        }
        while self.k_ev < plan.events.len() && same(plan.events[self.k_ev], self.t_stop) {
            self.k_ev += 1;
            restart = true;
        }
        if restart {
            self.solver.discontinuity();
        }
        if same(self.t_out, self.t_stop) {
            // Another record due at this time (stops at the same time): that first.
            self.record_now(a, rec, zs, l);
            self.record_due = true;
            self.k_out += 1;
        }
    }

    /// The record due, if any, made alone.
    fn record_now(&mut self, a: &Aircraft, rec: &mut Recorder, zs: &ZB, l: usize) {
        if self.record_due {
            Plant::<NZ>::record(a, self.t, &lane_of(zs, l), std::slice::from_mut(rec));
            self.record_due = false;
        }
    }

    /// The run ends with `status`.
    fn fail(&mut self, status: Status, message: String) {
        self.status = status;
        self.message = message;
        self.done = true;
    }

    /// After an accepted step: the step budget, the envelope, per-step noise, then
    /// the next step of the segment or the stop.
    fn after_step(
        &mut self,
        plan: &LoopPlan,
        a: &mut Aircraft,
        rec: &mut Recorder,
        zs: &ZB,
        l: usize,
    ) {
        let t = self.t;
        let taken = self.solver.stats().steps + self.solver.stats().rejected;
        if taken >= crate::sim::limits::STEP_BUDGET {
            return self.fail(
                Status::StepBudgetExceeded,
                format!(
                    "{taken} steps taken by t = {t:.4} s, the budget of a run (integrator settings too fine for the duration?)"
                ),
            );
        }
        if let Some(v) = check_lane(zs, l, &plan.spec.envelope) {
            return self.fail(v.status, format!("{} at t = {t:.4} s", v.why));
        }
        if plan.per_step {
            a.per_step_taken(t - self.t_before);
            let h = self.solver.proposed_step();
            a.per_step(t, 0.0, h);
            self.solver.discontinuity();
        }
        self.t_before = t;
        if t < self.t_stop {
            return;
        }
        self.end_segment(plan, a, rec, zs, l);
        self.next_segment(plan, a, rec, zs, l);
    }

    /// The failed step's status and message.
    fn step_failed(&mut self, e: StepError) {
        let status = match e {
            StepError::StepSizeTooSmall { .. } => Status::StepSizeTooSmall,
            StepError::NonFinite { .. } => Status::Diverged,
            StepError::NewtonFailure { .. } => Status::NewtonFailure,
        };
        self.fail(status, e.to_string());
    }
}

/// The records due at the end of an iteration: the four lanes' in one lane-wise call
/// when all four are due at the same time and keep no predictions ([`Plant::record`] of
/// the batch: per lane the single run's record), else each alone. Nothing changes a
/// lane's (t, z) or noise between its stop and this.
fn record_due(sys: &Batch, runs: &mut [LaneLoop], recs: &mut [Recorder], zs: &ZB) {
    let t0 = runs[0].t;
    let together = runs
        .iter()
        .all(|r| r.record_due && r.t.to_bits() == t0.to_bits())
        && !sys.lanes[0].predicts();
    if together {
        for r in runs.iter_mut() {
            r.record_due = false;
        }
        Plant::record(sys, t0, zs, recs);
    } else {
        for (l, ((r, a), rec)) in runs.iter_mut().zip(&sys.lanes).zip(recs).enumerate() {
            r.record_now(a, rec, zs, l);
        }
    }
}

/// For each lane in `want`, v\[l\]; the lanes not wanted take the first wanted lane's
/// (their results are dropped), so no lane computes on an ended run's time or step.
fn fill<V: Copy>(want: [bool; LANES], v: [V; LANES]) -> [V; LANES] {
    let donor = want.iter().position(|&w| w).map_or(v[0], |l| v[l]);
    std::array::from_fn(|l| if want[l] { v[l] } else { donor })
}

/// The lanes' states and FSAL stages (f at the current point; valid where the lane's
/// solver says so), state-major as the batch's ([`ZB`]), kept between the iterations
/// so that the lane-wise calls read and write them in place; and the last trial's
/// results.
struct LaneStates {
    z: ZB,
    f0: ZB,
    trial: TrialOut,
}

impl LaneStates {
    /// f0 of the lanes in `want` (stale FSAL stages), at their (t, z).
    fn eval_f0(
        &mut self,
        sys: &Batch,
        runs: &mut [LaneLoop],
        live: [bool; LANES],
        want: [bool; LANES],
    ) {
        let t = fill(live, std::array::from_fn(|l| runs[l].t));
        let filled = donor_filled(live, &self.z);
        let z = filled.as_ref().unwrap_or(&self.z);
        if want == [true; LANES] {
            sys.eval_lane_times(t, z, &mut self.f0);
        } else {
            let mut f = ZB::zeros();
            sys.eval_lane_times(t, z, &mut f);
            for l in (0..LANES).filter(|&l| want[l]) {
                copy_lane(&f, &mut self.f0, l);
            }
        }
        for l in (0..LANES).filter(|&l| want[l]) {
            runs[l].solver.lane_set_f0();
        }
    }

    /// The starting step of the lanes in `want` (no proposal yet): f at each one's
    /// probe.
    fn start(&mut self, sys: &Batch, runs: &mut [LaneLoop], want: [bool; LANES]) {
        let mut t1 = [0.0; LANES];
        let mut x1 = ZB::zeros();
        for l in (0..LANES).filter(|&l| want[l]) {
            let r = &mut runs[l];
            let (x, f0) = (lane_of(&self.z, l), lane_of(&self.f0, l));
            let (tl, xl) = r.solver.lane_probe(r.t, &x, &f0, r.t_stop);
            t1[l] = tl;
            for i in 0..NZ {
                x1[LANES * i + l] = xl[i];
            }
        }
        let t1 = fill(want, t1);
        let x1 = donor_filled(want, &x1).unwrap_or(x1);
        let mut f1 = ZB::zeros();
        sys.eval_lane_times(t1, &x1, &mut f1);
        for l in (0..LANES).filter(|&l| want[l]) {
            let (x, f0) = (lane_of(&self.z, l), lane_of(&self.f0, l));
            runs[l].solver.lane_start(&x, &f0, &lane_of(&f1, l));
        }
    }

    /// The pending trials of the live lanes (h\[l\], t_new\[l\]): the stages, the error
    /// norms, each lane's verdict; the accepted lanes' solutions and last stages moved
    /// into place. Which lanes accepted, and which failed with what.
    #[allow(clippy::type_complexity)]
    fn trial(
        &mut self,
        sys: &Batch,
        runs: &mut [LaneLoop],
        live: [bool; LANES],
        h_tnew: [(f64, f64); LANES],
        method: Method,
    ) -> ([bool; LANES], [Option<StepError>; LANES]) {
        use crate::integrate::tableau::{Bs23Tab, Dopri5Tab, Rkf45Tab};
        let h = fill(live, h_tnew.map(|p| p.0));
        let t_new = fill(live, h_tnew.map(|p| p.1));
        let t = fill(live, std::array::from_fn(|l| runs[l].t));
        let (zf, kf) = (donor_filled(live, &self.z), donor_filled(live, &self.f0));
        let (z, k0) = (
            zf.as_ref().unwrap_or(&self.z),
            kf.as_ref().unwrap_or(&self.f0),
        );
        let tol = std::array::from_fn(|l| runs[l].solver.lane_tolerances());
        let out = &mut self.trial;
        match method {
            Method::Rk23 => sys.trial_lanes::<4, Bs23Tab>((t, t_new, h), tol, z, k0, out),
            Method::Rk45 => sys.trial_lanes::<7, Dopri5Tab>((t, t_new, h), tol, z, k0, out),
            Method::Rk45Fehlberg => sys.trial_lanes::<6, Rkf45Tab>((t, t_new, h), tol, z, k0, out),
            m => unreachable!("{m} is not stepped in lanes"),
        }
        let (finite, err) = (out.finite, out.norm);
        let mut accepted = [false; LANES];
        let mut failed = [None; LANES];
        for l in (0..LANES).filter(|&l| live[l]) {
            let r = &mut runs[l];
            match r.solver.lane_judge(&mut r.t, err[l], finite[l]) {
                Ok(a) => accepted[l] = a,
                Err(e) => failed[l] = Some(e),
            }
        }
        // The new point and the FSAL stage (when the method is not FSAL its solver
        // marks f0 stale, and the copy is overwritten before it is read).
        if accepted == [true; LANES] {
            self.z = out.x_new;
            self.f0 = out.k_last;
        } else {
            for l in (0..LANES).filter(|&l| accepted[l]) {
                copy_lane(&out.x_new, &mut self.z, l);
                copy_lane(&out.k_last, &mut self.f0, l);
            }
        }
        (accepted, failed)
    }
}

/// Adaptive runs of one cell in lanes: [`integrate`]'s loop per lane ([`LaneLoop`]),
/// the lanes advancing in lockstep iterations, each iteration making the
/// evaluations the lanes' steps need next (f0, the starting step's probe, a trial's
/// stages) for all lanes together; a lane that does not need one drops the result, an
/// ended lane takes no part (it computes on another lane's input).
pub(super) fn integrate_adaptive_lanes(
    specs: &[RunSpec],
    sys: &mut Batch,
    z0: [Z; LANES],
    trim_point: &TrimPoint,
) -> Result<Vec<RunOutput>> {
    let spec = &specs[0];
    let t_end = spec.duration_s;
    let events = spec.event_times();
    let noise = sys.lanes[0].noise();
    let plan = LoopPlan {
        spec,
        events,
        t_end,
        out_dt: 1.0 / spec.output_rate_hz,
        noise_dt: noise
            .filter(|(m, _)| *m == NoiseMode::Held)
            .map(|(_, dt)| dt),
        per_step: noise.is_some_and(|(m, _)| m != NoiseMode::Held),
    };
    let n_out = (t_end * spec.output_rate_hz + 1e-9).floor() as usize + 1;
    let predicts = sys.lanes[0].predicts();
    let mut recs: Vec<Recorder> = (0..LANES)
        .map(|_| Recorder::with_capacity(n_out, predicts))
        .collect();
    let mut runs = Vec::with_capacity(LANES);
    let mut st = LaneStates {
        z: ZB::zeros(),
        f0: ZB::zeros(),
        trial: TrialOut {
            x_new: ZB::zeros(),
            err: ZB::zeros(),
            k_last: ZB::zeros(),
            finite: [false; LANES],
            norm: [0.0; LANES],
        },
    };
    for (l, ((a, z), rec)) in sys
        .lanes
        .iter_mut()
        .zip(&z0)
        .zip(recs.iter_mut())
        .enumerate()
    {
        runs.push(LaneLoop::start(&plan, a, z, rec)?);
        for i in 0..NZ {
            st.z[LANES * i + l] = z[i];
        }
    }
    let method = spec.integrator.method;
    loop {
        let live: [bool; LANES] = std::array::from_fn(|l| !runs[l].done);
        if !live.contains(&true) {
            break;
        }
        let mut need = [None; LANES];
        let ask = |runs: &mut Vec<LaneLoop>, need: &mut [Option<LaneNeed>; LANES]| {
            for (l, r) in runs.iter_mut().enumerate() {
                if live[l] {
                    need[l] = Some(r.solver.lane_need(r.t, r.t_stop));
                }
            }
        };
        ask(&mut runs, &mut need);
        // f0 where it is stale (after a restart), then the starting step's probe.
        let wants_f0 = need.map(|n| n == Some(LaneNeed::F0));
        if wants_f0.contains(&true) {
            st.eval_f0(sys, &mut runs, live, wants_f0);
            ask(&mut runs, &mut need);
        }
        let wants_start = need.map(|n| n == Some(LaneNeed::Start));
        if wants_start.contains(&true) {
            st.start(sys, &mut runs, wants_start);
            ask(&mut runs, &mut need);
        }
        // Every live lane now has a trial pending.
        let trial = need.map(|n| match n {
            Some(LaneNeed::Trial { h, t_new }) => Some((h, t_new)),
            _ => None,
        });
        debug_assert!((0..LANES).all(|l| live[l] == trial[l].is_some()));
        let h_tnew = trial.map(|p| p.unwrap_or((0.0, 0.0)));
        let (accepted, failed) = st.trial(sys, &mut runs, live, h_tnew, method);
        for (l, ((r, a), rec)) in runs
            .iter_mut()
            .zip(sys.lanes.iter_mut())
            .zip(recs.iter_mut())
            .enumerate()
        {
            if accepted[l] {
                r.after_step(&plan, a, rec, &st.z, l);
            } else if let Some(e) = failed[l] {
                r.step_failed(e);
            }
        }
        record_due(sys, &mut runs, &mut recs, &st.z);
    }
    Ok(outputs(runs, recs, trim_point))
}

/// The lanes' outputs when every lane has ended.
fn outputs(runs: Vec<LaneLoop>, recs: Vec<Recorder>, trim_point: &TrimPoint) -> Vec<RunOutput> {
    runs.into_iter()
        .zip(recs)
        .map(|(r, rec)| {
            let (channels, predicted_ms) = rec.finish();
            RunOutput {
                status: r.status,
                message: r.message,
                t_end_s: r.t,
                stats: *r.solver.stats(),
                trim: Some(trim_point.clone()),
                channels,
                predicted_ms,
                control: None,
            }
        })
        .collect()
}
