//! Four runs of one cell in SIMD lanes.
//!
//! Fixed-step explicit methods (euler, rk4) with held noise (or no turbulence) take the
//! same steps at the same times in every run of a cell: only the noise differs. Four
//! such runs are integrated as one system of 4 × 17 states laid out state-major
//! (`z[4·i + lane]`), so that the derivative of all four is one evaluation of the model
//! on [`F64x4`] lanes. Every lane performs the IEEE operations of the scalar run in the
//! same order — the model's equations are generic over the number type, the integrator
//! works element by element, the step sequence does not depend on the state — so each
//! lane's record and solver statistics equal those of [`super::simulate_from`] bit for
//! bit (tested). When a lane leaves the envelope or diverges, the batch is abandoned and
//! its runs are made one by one, so statuses and messages are the scalar ones too.
//!
//! Adaptive explicit methods (rk23, rk45, rk45-fehlberg) take steps of their own in
//! each run; four such runs of a cell are made in lanes too, each lane keeping the
//! whole state of its run's integration loop (`LaneLoop`: time, solver, stops, noise,
//! record, status), the lanes advancing in lockstep iterations of lane-wise evaluations
//! (`integrate_adaptive_lanes`). There a lane that fails simply ends; the others go
//! on, and every output equals its single run bit for bit (tested).
//!
//! The batch computes its steps itself (`FixedStages::fixed_stages`: all stages, the
//! model inlined, in one function compiled with AVX when the CPU has it) and leaves the
//! step policy and statistics to the solver (`Solver::step_own_fixed`). The stages are
//! those of a single run's own steps (`rk_stages_array`, on lanes), which repeat the
//! solver's generic `ErkStepper::stages` operation for operation (tested bit for bit).

use super::aircraft::Aircraft;
use super::driver::{
    check_envelope, envelope_violation, integrate, push_record, Plant, Recorder, RunOutput,
    Violation,
};
use super::spec::{Envelope, FilterVariant, NoiseMode, RunSpec, Status};
use super::turb::continuous_filters;
use super::{ix, NZ, Z};
use crate::error::Result;
use crate::integrate::tableau::ConstTableau;
use crate::integrate::{
    all_finite, rk_stages_array, rk_stages_lanes, ArrayRhs, FixedStages, LaneNeed, LanesRhs,
    Method, Solver, StepError, System,
};
use crate::model::real::{avx_or_portable, F64x4, F64x4Avx, Lanes, LANES};
use crate::model::Vec12;
use crate::trim::TrimPoint;
use nalgebra::SVector;

/// States of a batch.
pub const NB: usize = NZ * LANES;
type ZB = SVector<f64, NB>;

/// Can runs of `spec` be made in lanes? Fixed-step euler or rk4 with no turbulence or
/// held noise through constant-coefficient Dryden filters (the von Kármán filters are
/// evaluated per run in closed form, [`super::turb`]); adaptive rk23, rk45 or
/// rk45-fehlberg with no turbulence or held or per-step noise through those filters.
pub fn batchable(spec: &RunSpec) -> bool {
    let fixed = matches!(spec.integrator.method, Method::Euler | Method::Rk4)
        && spec.integrator.step.is_some();
    if adaptive(spec) {
        return turb_per_lane_ok(spec) && !spec.is_variant();
    }
    let turb_ok = match &spec.turbulence {
        None => true,
        Some(t) => {
            t.noise == NoiseMode::Held
                && t.filter == FilterVariant::Constant
                && t.spectrum.is_dryden()
                && !t.rotational
        }
    };
    fixed && turb_ok && !spec.is_variant()
}

/// Adaptive explicit Runge–Kutta (rk23, rk45, rk45-fehlberg without a fixed step):
/// made in lanes each with its own steps ([`integrate_adaptive_lanes`]).
fn adaptive(spec: &RunSpec) -> bool {
    matches!(
        spec.integrator.method,
        Method::Rk23 | Method::Rk45 | Method::Rk45Fehlberg
    ) && spec.integrator.step.is_none()
}

/// Turbulence the adaptive lanes evaluate as the single run does: none, or the
/// constant-coefficient Dryden filters driven by held or per-step noise (each lane
/// draws its own samples at its own stops and steps).
fn turb_per_lane_ok(spec: &RunSpec) -> bool {
    match &spec.turbulence {
        None => true,
        // Rotational gusts add states the lanes do not carry ([`super::NZR`]).
        Some(t) => t.filter == FilterVariant::Constant && t.spectrum.is_dryden() && !t.rotational,
    }
}

struct Batch<'a> {
    lanes: Vec<Aircraft<'a>>,
}

#[inline(always)]
fn lane_of(z: &ZB, l: usize) -> Z {
    Z::from_fn(|i, _| z[LANES * i + l])
}

/// The batch state as lanes: state i of the four runs in lane vector i.
#[inline(always)]
fn to_lanes<T: Lanes>(z: &ZB) -> [T; NZ] {
    let z = z.as_slice();
    std::array::from_fn(|i| T::from([z[4 * i], z[4 * i + 1], z[4 * i + 2], z[4 * i + 3]]))
}

/// Lane vectors back into a batch state.
#[inline(always)]
fn from_lanes<T: Lanes>(v: &[T; NZ]) -> ZB {
    let mut z = ZB::zeros();
    for (i, &vi) in v.iter().enumerate() {
        let a: [f64; LANES] = vi.into();
        z.as_mut_slice()[LANES * i..LANES * (i + 1)].copy_from_slice(&a);
    }
    z
}

/// Lane-wise quantities at (t, z), in the order of [`Aircraft::inputs_at`].
struct LaneInputs<T> {
    /// Full input vector.
    u: [T; 12],
    /// Turbulence-only gust velocities and rates.
    g: [T; 3],
    gd: [T; 3],
    /// Filter-state derivatives (when there is turbulence).
    dx_filters: Option<[T; 5]>,
}

impl Batch<'_> {
    /// The held white noise of each lane (filter inputs), when there is turbulence.
    #[inline(always)]
    fn noise_lanes<T: Lanes>(&self) -> Option<[T; 3]> {
        self.lanes[0].turb.as_ref()?;
        Some(std::array::from_fn(|a| {
            T::from(std::array::from_fn(|l| {
                self.lanes[l].turb.as_ref().map_or(0.0, |tb| tb.w[a])
            }))
        }))
    }

    /// Inputs in force at t (discontinuous signals evaluated at `t_sig`; the same for
    /// every lane), then turbulence per lane from the noise `w` and filter states `xf`.
    #[inline(always)]
    fn inputs<T: Lanes>(&self, t: f64, t_sig: f64, w: Option<[T; 3]>, xf: [T; 5]) -> LaneInputs<T> {
        let a0 = &self.lanes[0];
        let mut us = a0.u0;
        for i in a0.inputs {
            let ts = if i.shape == super::Shape::Block {
                t_sig
            } else {
                t
            };
            us[i.control.index()] += i.value(ts);
        }
        let mut u: [T; 12] = std::array::from_fn(|k| T::splat(us[k]));
        let zero = T::splat(0.0);
        let (mut g, mut gd, mut dx_filters) = ([zero; 3], [zero; 3], None);
        if let (Some(tb), Some(w)) = (&a0.turb, w) {
            let dx;
            (dx, g, gd) = continuous_filters(&tb.c0, w, xf);
            dx_filters = Some(dx);
            for a in 0..3 {
                u[6 + a] = u[6 + a] + g[a];
                u[9 + a] = u[9 + a] + gd[a];
            }
        }
        for gu in a0.gusts {
            let (w, wd) = gu.value(t);
            u[6 + gu.axis.index()] = u[6 + gu.axis.index()] + w;
            u[9 + gu.axis.index()] = u[9 + gu.axis.index()] + wd;
        }
        LaneInputs {
            u,
            g,
            gd,
            dx_filters,
        }
    }

    /// Right-hand side of the four runs at (t, z), with noise `w`, for any lane type
    /// (inlined into the AVX-compiled step).
    #[inline(always)]
    fn rhs_lanes<T: Lanes>(&self, t: f64, w: Option<[T; 3]>, z: &[T; NZ]) -> [T; NZ] {
        let inp = self.inputs(
            t,
            self.lanes[0].t_mid,
            w,
            std::array::from_fn(|k| z[12 + k]),
        );
        let x: [T; 12] = std::array::from_fn(|i| z[i]);
        let xd = self.lanes[0].model.derivatives_t(&x, &inp.u);
        let dxf = inp.dx_filters.unwrap_or([T::splat(0.0); 5]);
        std::array::from_fn(|i| if i < 12 { xd[i] } else { dxf[i - 12] })
    }

    /// One step of tableau `F` from (t, z) to t_new = t + h (exactly t_new at the
    /// last stage), lane-wise: per lane the IEEE operations of the solver's own step
    /// ([`rk_stages_array`]).
    #[inline(always)]
    fn rk_step_lanes<T: Lanes, const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &ZB,
    ) -> ZB {
        let x: [T; NZ] = to_lanes(z);
        // Held noise is constant over a step.
        let w = self.noise_lanes::<T>();
        let rhs = LaneRhs { batch: self, w };
        let k0 = rhs.rhs_array(t, &x);
        from_lanes(&rk_stages_array::<T, NZ, S, F>(t, t_new, h, &x, k0, &rhs).0)
    }
}

impl FixedStages<NB> for Batch<'_> {
    /// AVX-compiled when the CPU has AVX (and the build does not assume it), else on
    /// [`F64x4`]; the same bits either way.
    #[inline(always)]
    fn fixed_stages<const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &ZB,
    ) -> ZB {
        avx_or_portable(
            #[inline(always)]
            || self.rk_step_lanes::<F64x4Avx, S, F>(t, t_new, h, z),
            #[inline(always)]
            || self.rk_step_lanes::<F64x4, S, F>(t, t_new, h, z),
        )
    }
}

/// The batch's right-hand side over one step (the held noise `w` of its lanes).
struct LaneRhs<'b, 'a, T> {
    batch: &'b Batch<'a>,
    w: Option<[T; 3]>,
}

impl<T: Lanes> ArrayRhs<T, NZ> for LaneRhs<'_, '_, T> {
    #[inline(always)]
    fn rhs_array(&self, t: f64, z: &[T; NZ]) -> [T; NZ] {
        self.batch.rhs_lanes(t, self.w, z)
    }
}

impl System<NB> for Batch<'_> {
    /// The solver's generic path (not used by the batch's own steps, which compute
    /// the same stages lane-wise in [`FixedStages::fixed_stages`]).
    fn rhs(&mut self, t: f64, z: &ZB) -> ZB {
        let w = self.noise_lanes::<F64x4>();
        from_lanes(&self.rhs_lanes(t, w, &to_lanes(z)))
    }
}

impl Plant<NB> for Batch<'_> {
    fn lanes(&self) -> usize {
        LANES
    }
    fn noise(&self) -> Option<(NoiseMode, f64)> {
        self.lanes[0].noise()
    }
    fn held(&mut self, k: u64, t: f64) {
        for a in &mut self.lanes {
            a.held(k, t);
        }
    }
    fn per_step(&mut self, h: Option<f64>) {
        for a in &mut self.lanes {
            a.per_step(h);
        }
    }
    fn set_t_mid(&mut self, t_mid: f64) {
        for a in &mut self.lanes {
            a.t_mid = t_mid;
        }
    }
    fn record(&self, t: f64, z: &ZB, records: &mut [Recorder]) {
        // Right-continuous, as the single run's record: the inputs in force from t on.
        let zl: [F64x4; NZ] = to_lanes(z);
        let inp = self.inputs(
            t,
            t,
            self.noise_lanes(),
            std::array::from_fn(|k| zl[12 + k]),
        );
        let x: [F64x4; 12] = std::array::from_fn(|i| zl[i]);
        let outputs = self.lanes[0].model.recorded_outputs_lanes(&x, &inp.u);
        for (l, (a, rec)) in self.lanes.iter().zip(records.iter_mut()).enumerate() {
            let w = a.turb.as_ref().map_or([0.0; 3], |tb| tb.w);
            let lane = |v: &[F64x4]| -> [f64; 12] { std::array::from_fn(|i| v[i].0[l]) };
            let lane3 = |v: &[F64x4; 3]| -> [f64; 3] { std::array::from_fn(|i| v[i].0[l]) };
            push_record(
                rec,
                t,
                &lane(&x),
                &lane(&inp.u),
                lane3(&inp.g),
                lane3(&inp.gd),
                w,
                outputs[l],
            );
        }
    }
    fn step(
        &mut self,
        solver: &mut Solver<NB>,
        t: &mut f64,
        z: &mut ZB,
        t_stop: f64,
    ) -> std::result::Result<(), StepError> {
        solver.step_own_fixed(self, t, z, t_stop)
    }
    fn check(&self, z: &ZB, e: &Envelope) -> Option<Violation> {
        if !all_finite(z) {
            return (0..LANES).find_map(|l| check_envelope(&lane_of(z, l), e));
        }
        // All finite: each lane's check is its envelope test, read in place.
        (0..LANES).find_map(|l| {
            let at = |i: usize| z[LANES * i + l];
            envelope_violation(at(ix::V), at(ix::ALPHA), at(ix::BETA), e)
        })
    }
}

/// Make the runs `specs` (any number; all [`batchable`] runs of one cell, differing only
/// in their replicate) from `trim_point`, four at a time in lanes, the rest one by one.
/// Each output equals [`super::simulate_from`] of its spec.
pub fn simulate_many(specs: &[RunSpec], trim_point: &TrimPoint) -> Result<Vec<RunOutput>> {
    Ok(simulate_many_counted(specs, trim_point)?.0)
}

/// [`simulate_many`], also returning how many of the runs were made in lanes.
pub fn simulate_many_counted(
    specs: &[RunSpec],
    trim_point: &TrimPoint,
) -> Result<(Vec<RunOutput>, usize)> {
    let mut out = Vec::with_capacity(specs.len());
    let mut in_lanes = 0;
    let mut chunks = specs.chunks_exact(LANES);
    for chunk in &mut chunks {
        let (o, lanes) = simulate_lanes(chunk, trim_point)?;
        out.extend(o);
        in_lanes += if lanes { LANES } else { 0 };
    }
    for s in chunks.remainder() {
        out.push(super::simulate_from(s, trim_point)?);
    }
    Ok((out, in_lanes))
}

fn one_by_one(specs: &[RunSpec], trim_point: &TrimPoint) -> Result<(Vec<RunOutput>, bool)> {
    let o = specs
        .iter()
        .map(|s| super::simulate_from(s, trim_point))
        .collect::<Result<_>>()?;
    Ok((o, false))
}

fn simulate_lanes(specs: &[RunSpec], trim_point: &TrimPoint) -> Result<(Vec<RunOutput>, bool)> {
    debug_assert_eq!(specs.len(), LANES);
    let first = &specs[0];
    // One cell: the specs may differ only in the seed and replicate (the noise streams).
    let same_cell = batchable(first)
        && specs.iter().all(|s| {
            RunSpec {
                seed: first.seed,
                replicate: first.replicate,
                ..s.clone()
            } == *first
        });
    if !same_cell {
        return one_by_one(specs, trim_point);
    }
    for s in specs {
        s.validate()?;
    }
    if adaptive(first) {
        let mut lanes = Vec::with_capacity(LANES);
        let mut z0 = [Z::zeros(); LANES];
        for (l, s) in specs.iter().enumerate() {
            let (a, zl) = Aircraft::at_start(s, trim_point);
            z0[l] = zl;
            lanes.push(a);
        }
        let mut sys = Batch { lanes };
        return Ok((
            integrate_adaptive_lanes(specs, &mut sys, z0, trim_point)?,
            true,
        ));
    }
    let mut z = ZB::zeros();
    let mut lanes = Vec::with_capacity(LANES);
    for (l, s) in specs.iter().enumerate() {
        let (a, zl) = Aircraft::at_start(s, trim_point);
        for i in 0..NZ {
            z[LANES * i + l] = zl[i];
        }
        lanes.push(a);
    }
    let mut sys = Batch { lanes };
    let run = integrate(first, &mut sys, &mut z)?;
    if run.status != super::Status::Completed {
        // A lane failed: make the four one by one (scalar statuses and messages).
        return one_by_one(specs, trim_point);
    }
    let outputs = run
        .records
        .into_iter()
        .map(|channels| RunOutput {
            status: run.status,
            message: run.message.clone(),
            t_end_s: run.t_end_s,
            stats: run.stats,
            trim: Some(trim_point.clone()),
            channels,
            // Lanes run held noise only: nothing to predict.
            predicted_ms: vec![],
        })
        .collect();
    Ok((outputs, true))
}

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
                let ts = if i.shape == super::Shape::Block {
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
                a.per_step(solver.proposed_step());
            } else {
                a.held(0, 0.0);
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
            a.held(self.k_noise, self.t);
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
        if taken >= super::limits::STEP_BUDGET {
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
            a.per_step(h);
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
fn integrate_adaptive_lanes(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::Settings;

    /// The batch's own steps (AVX-compiled on this CPU when it has AVX) equal the
    /// solver's generic step through [`System::rhs`] on portable [`F64x4`] lanes bit for
    /// bit, for rk4 and euler, over 300 steps with the noise changing at every step.
    #[test]
    fn batch_steps_equal_generic_solver_steps_bit_for_bit() {
        for (method, h) in [(Method::Rk4, 0.01), (Method::Euler, 0.01)] {
            let specs: Vec<RunSpec> = (0..LANES as u64)
                .map(|r| RunSpec {
                    integrator: Settings::fixed(method, h),
                    replicate: r,
                    ..RunSpec::default()
                })
                .collect();
            let tp = crate::trim::trim(&crate::model::Beaver::fdc(), &specs[0].trim).unwrap();
            let mut z = ZB::zeros();
            let mut lanes = Vec::new();
            for (l, s) in specs.iter().enumerate() {
                let (a, zl) = Aircraft::at_start(s, &tp);
                for i in 0..NZ {
                    z[LANES * i + l] = zl[i];
                }
                lanes.push(a);
            }
            let mut sys = Batch { lanes };
            let (mut za, mut zb) = (z, z);
            let (mut ta, mut tb) = (0.0, 0.0);
            let mut sa = Solver::<NB>::new(specs[0].integrator).unwrap();
            let mut sb = Solver::<NB>::new(specs[0].integrator).unwrap();
            for k in 0..300u64 {
                sys.held(k, ta);
                let t_stop = (k + 1) as f64 * h;
                sys.set_t_mid(0.5 * (ta + t_stop));
                sa.step(&mut sys, &mut ta, &mut za, t_stop).unwrap();
                Plant::step(&mut sys, &mut sb, &mut tb, &mut zb, t_stop).unwrap();
                assert_eq!(ta.to_bits(), tb.to_bits());
                for i in 0..NB {
                    assert_eq!(
                        za[i].to_bits(),
                        zb[i].to_bits(),
                        "{method} step {k} state {i}"
                    );
                }
            }
            assert_eq!(sa.stats(), sb.stats());
            // The noise reached the states: the lanes differ.
            assert_ne!(za[0], za[1]);
        }
    }
}
