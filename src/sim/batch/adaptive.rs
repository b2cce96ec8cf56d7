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
        let us: [Vec12; LANES] = std::array::from_fn(|l| {
            let a = &self.lanes[l];
            let mut us = a.u0;
            for i in a.inputs {
                let ts = if i.shape == crate::sim::Shape::Block {
                    a.t_mid
                } else {
                    t[l]
                };
                us[i.control.index()] += i.value(ts);
            }
            us
        });
        let mut u: [T; 12] = std::array::from_fn(|k| T::from(std::array::from_fn(|l| us[l][k])));
        let mut dxf = [T::splat(0.0); 5];
        if let (Some(tb), Some(w)) = (&a0.turb, w) {
            let (dx, g, gd) = continuous_filters(&tb.c0, w, xf);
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

    /// [`Batch::rhs_lanes`] with lane l at time t\[l\] ([`Batch::inputs_lane_times`]).
    #[inline(always)]
    fn rhs_lane_times<T: Lanes>(&self, t: [f64; LANES], w: Option<[T; 3]>, z: &[T; NZ]) -> [T; NZ] {
        let xf: [T; 5] = std::array::from_fn(|k| z[12 + k]);
        let (u, dxf) = self.inputs_lane_times(t, w, xf);
        let x: [T; 12] = std::array::from_fn(|i| z[i]);
        let xd = self.lanes[0].model.derivatives_t(&x, &u);
        std::array::from_fn(|i| if i < 12 { xd[i] } else { dxf[i - 12] })
    }

    /// f of every lane at (t\[l\], z\[l\]) (one evaluation in lanes).
    fn eval_lane_times(&self, t: [f64; LANES], z: &[Z; LANES]) -> [Z; LANES] {
        #[inline(always)]
        fn go<T: Lanes>(b: &Batch, t: [f64; LANES], z: &[Z; LANES]) -> [Z; LANES] {
            let x: [T; NZ] = states_to_lanes(z);
            lanes_to_states(&b.rhs_lane_times(t, b.noise_lanes::<T>(), &x))
        }
        avx_or_portable(
            #[inline(always)]
            || go::<F64x4Avx>(self, t, z),
            #[inline(always)]
            || go::<F64x4>(self, t, z),
        )
    }

    /// One trial step of tableau `F` in every lane, lane l from (t\[l\], z\[l\]) with first
    /// stage k0\[l\] by h\[l\] to t_new\[l\]: (x_new, error, last stage) per lane.
    #[allow(clippy::type_complexity)]
    fn trial_lanes<const S: usize, F: ConstTableau<S>>(
        &self,
        t: [f64; LANES],
        t_new: [f64; LANES],
        h: [f64; LANES],
        z: &[Z; LANES],
        k0: &[Z; LANES],
    ) -> ([Z; LANES], [Z; LANES], [Z; LANES]) {
        #[inline(always)]
        fn go<T: Lanes, const S: usize, F: ConstTableau<S>>(
            b: &Batch,
            t: [f64; LANES],
            t_new: [f64; LANES],
            h: [f64; LANES],
            z: &[Z; LANES],
            k0: &[Z; LANES],
        ) -> ([Z; LANES], [Z; LANES], [Z; LANES]) {
            let x: [T; NZ] = states_to_lanes(z);
            let k0: [T; NZ] = states_to_lanes(k0);
            let rhs = LaneTimesRhs {
                batch: b,
                w: b.noise_lanes::<T>(),
            };
            let (x_new, err, k_last) = rk_stages_lanes::<T, NZ, S, F>(t, t_new, h, &x, k0, &rhs);
            (
                lanes_to_states(&x_new),
                lanes_to_states(&err),
                lanes_to_states(&k_last),
            )
        }
        avx_or_portable(
            #[inline(always)]
            || go::<F64x4Avx, S, F>(self, t, t_new, h, z, k0),
            #[inline(always)]
            || go::<F64x4, S, F>(self, t, t_new, h, z, k0),
        )
    }
}

/// Lane l's state z\[l\] into lane l of each state's lane vector.
#[inline(always)]
fn states_to_lanes<T: Lanes>(z: &[Z; LANES]) -> [T; NZ] {
    std::array::from_fn(|i| T::from(std::array::from_fn(|l| z[l][i])))
}

/// Lane vectors back into one state per lane.
#[inline(always)]
fn lanes_to_states<T: Lanes>(v: &[T; NZ]) -> [Z; LANES] {
    let a: [[f64; LANES]; NZ] = v.map(|x| x.into());
    std::array::from_fn(|l| Z::from_fn(|i, _| a[i][l]))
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

/// One run's place in the integration loop of [`integrate`] — its locals — for runs
/// made in lanes whose steps differ (adaptive methods): every decision of that loop,
/// taken per lane, in its order.
struct LaneLoop {
    solver: Solver<NZ>,
    z: Z,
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
    fn start(plan: &LoopPlan, a: &mut Aircraft, z: Z, rec: &mut Recorder) -> Result<Self> {
        let solver = Solver::<NZ>::new(plan.spec.integrator)?;
        if a.noise().is_some() {
            if plan.per_step {
                a.per_step(0.0, z[AIR_PATH], solver.proposed_step());
            } else {
                a.held(0, 0.0, z[AIR_PATH]);
            }
        }
        Plant::<NZ>::record(a, 0.0, &z, std::slice::from_mut(rec));
        let mut me = LaneLoop {
            solver,
            z,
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
        me.next_segment(plan, a, rec);
        Ok(me)
    }

    /// From the head of the outer loop: the next segment with a step to take, or the
    /// end of the run.
    fn next_segment(&mut self, plan: &LoopPlan, a: &mut Aircraft, rec: &mut Recorder) {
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
            self.end_segment(plan, a, rec);
        }
    }

    /// At the stop: the noise sample, input edges, restart, record.
    fn end_segment(&mut self, plan: &LoopPlan, a: &mut Aircraft, rec: &mut Recorder) {
        let mut restart = false;
        if same(self.t_noise, self.t_stop) {
            a.held(self.k_noise, self.t, self.z[AIR_PATH]);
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
            self.record_now(a, rec);
            self.record_due = true;
            self.k_out += 1;
        }
    }

    /// The record due, if any, made alone.
    fn record_now(&mut self, a: &Aircraft, rec: &mut Recorder) {
        if self.record_due {
            Plant::<NZ>::record(a, self.t, &self.z, std::slice::from_mut(rec));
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
    fn after_step(&mut self, plan: &LoopPlan, a: &mut Aircraft, rec: &mut Recorder) {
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
        if let Some(v) = Plant::<NZ>::check(a, &self.z, &plan.spec.envelope) {
            return self.fail(v.status, format!("{} at t = {t:.4} s", v.why));
        }
        if plan.per_step {
            a.per_step_taken(t - self.t_before);
            let h = self.solver.proposed_step();
            a.per_step(t, self.z[AIR_PATH], h);
            self.solver.discontinuity();
        }
        self.t_before = t;
        if t < self.t_stop {
            return;
        }
        self.end_segment(plan, a, rec);
        self.next_segment(plan, a, rec);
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

/// For each lane in `want`, its (t, z); the lanes not wanted take those of the first
/// wanted lane (their results are dropped), so no lane computes on an ended run's state.
/// The records due at the end of an iteration: the four lanes' in one lane-wise call
/// when all four are due at the same time and keep no predictions ([`Plant::record`] of
/// the batch: per lane the single run's record), else each alone. Nothing changes a
/// lane's (t, z) or noise between its stop and this.
fn record_due(sys: &Batch, runs: &mut [LaneLoop], recs: &mut [Recorder]) {
    let t0 = runs[0].t;
    let together = runs
        .iter()
        .all(|r| r.record_due && r.t.to_bits() == t0.to_bits())
        && !sys.lanes[0].predicts();
    if together {
        let mut z = ZB::zeros();
        for (l, r) in runs.iter_mut().enumerate() {
            for i in 0..NZ {
                z[LANES * i + l] = r.z[i];
            }
            r.record_due = false;
        }
        Plant::record(sys, t0, &z, recs);
    } else {
        for ((r, a), rec) in runs.iter_mut().zip(&sys.lanes).zip(recs) {
            r.record_now(a, rec);
        }
    }
}

fn fill<V: Copy>(want: [bool; LANES], v: [V; LANES]) -> [V; LANES] {
    let donor = want.iter().position(|&w| w).map_or(v[0], |l| v[l]);
    std::array::from_fn(|l| if want[l] { v[l] } else { donor })
}

/// Adaptive runs of one cell in lanes: [`integrate`]'s loop per lane ([`LaneLoop`]),
/// the lanes advancing in lockstep iterations, each iteration making the
/// evaluations the lanes' steps need next (f0, the starting step's probe, a trial's
/// stages) for all lanes together; a lane that does not need one gets another lane's
/// input and drops the result, an ended lane takes no part.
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
    for ((a, z), rec) in sys.lanes.iter_mut().zip(z0).zip(recs.iter_mut()) {
        runs.push(LaneLoop::start(&plan, a, z, rec)?);
    }
    let tab = spec.integrator.method;
    loop {
        let live: [bool; LANES] = std::array::from_fn(|l| !runs[l].done);
        if !live.contains(&true) {
            break;
        }
        let mut need: [Option<LaneNeed<NZ>>; LANES] = [None; LANES];
        let ask = |runs: &mut Vec<LaneLoop>, need: &mut [Option<LaneNeed<NZ>>; LANES]| {
            for (l, r) in runs.iter_mut().enumerate() {
                if live[l] {
                    need[l] = Some(r.solver.lane_need(r.t, &r.z, r.t_stop));
                }
            }
        };
        ask(&mut runs, &mut need);
        // f0 where it is stale (after a restart), then the starting step's probe.
        let wants_f0 = need.map(|n| matches!(n, Some(LaneNeed::F0)));
        if wants_f0.contains(&true) {
            let t = fill(wants_f0, std::array::from_fn(|l| runs[l].t));
            let z = fill(wants_f0, std::array::from_fn(|l| runs[l].z));
            let f = sys.eval_lane_times(t, &z);
            for l in 0..LANES {
                if wants_f0[l] {
                    runs[l].solver.lane_set_f0(f[l]);
                }
            }
            ask(&mut runs, &mut need);
        }
        let probe = need.map(|n| match n {
            Some(LaneNeed::Start { t1, x1 }) => Some((t1, x1)),
            _ => None,
        });
        let wants_start = probe.map(|p| p.is_some());
        if wants_start.contains(&true) {
            let t = fill(wants_start, probe.map(|p| p.map_or(0.0, |p| p.0)));
            let z = fill(wants_start, probe.map(|p| p.map_or(Z::zeros(), |p| p.1)));
            let f = sys.eval_lane_times(t, &z);
            for l in 0..LANES {
                if wants_start[l] {
                    let r = &mut runs[l];
                    r.solver.lane_start(&r.z, &f[l]);
                }
            }
            ask(&mut runs, &mut need);
        }
        // Every live lane now has a trial pending.
        let trial = need.map(|n| match n {
            Some(LaneNeed::Trial { h, t_new }) => Some((h, t_new)),
            _ => None,
        });
        debug_assert!((0..LANES).all(|l| live[l] == trial[l].is_some()));
        let h = fill(live, trial.map(|p| p.map_or(0.0, |p| p.0)));
        let t_new = fill(live, trial.map(|p| p.map_or(0.0, |p| p.1)));
        let t = fill(live, std::array::from_fn(|l| runs[l].t));
        let z = fill(live, std::array::from_fn(|l| runs[l].z));
        let k0 = fill(live, std::array::from_fn(|l| *runs[l].solver.lane_f0()));
        use crate::integrate::tableau::{Bs23Tab, Dopri5Tab, Rkf45Tab};
        let (x_new, err, k_last) = match tab {
            Method::Rk23 => sys.trial_lanes::<4, Bs23Tab>(t, t_new, h, &z, &k0),
            Method::Rk45 => sys.trial_lanes::<7, Dopri5Tab>(t, t_new, h, &z, &k0),
            Method::Rk45Fehlberg => sys.trial_lanes::<6, Rkf45Tab>(t, t_new, h, &z, &k0),
            m => unreachable!("{m} is not stepped in lanes"),
        };
        for (l, ((r, a), rec)) in runs
            .iter_mut()
            .zip(sys.lanes.iter_mut())
            .zip(recs.iter_mut())
            .enumerate()
        {
            if !live[l] {
                continue;
            }
            match r
                .solver
                .lane_judge(&mut r.t, &mut r.z, x_new[l], &err[l], k_last[l])
            {
                Ok(true) => r.after_step(&plan, a, rec),
                Ok(false) => {}
                Err(e) => r.step_failed(e),
            }
        }
        record_due(sys, &mut runs, &mut recs);
    }
    Ok(runs
        .into_iter()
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
            }
        })
        .collect())
}
