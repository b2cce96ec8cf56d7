//! Four runs of one cell in SIMD lanes.
//!
//! Fixed-step explicit methods (euler, rk4) with held noise (or no turbulence) take the
//! same steps at the same times in every run of a cell: only the noise differs (through
//! the constant Dryden filters, or the constant von Kármán modal filters, whose
//! exponentials — one clock, one set of filters — the lanes share). Four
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
    check_envelope, envelope_violation, integrate, push_record, Plant, Recorder, Violation,
};
use super::spec::{Envelope, FilterVariant, NoiseMode, RunOutput, RunSpec, Status};
use super::turb::continuous_filters;
use super::{ix, NZ, Z};
use crate::error::Result;
use crate::integrate::tableau::ConstTableau;
use crate::integrate::{
    all_finite, err_norm_lanes, rk_stages_array, rk_stages_lanes, ArrayRhs, FixedStages, LaneNeed,
    LanesRhs, Method, Solver, StepError, System,
};
use crate::numerics::{avx_or_portable, avx_or_portable_on, F64x4, F64x4Avx, Lanes, LANES};
use crate::trim::TrimPoint;
use crate::turbulence::von_karman::MAX_STATES;
use nalgebra::SVector;

mod adaptive;
mod closed;
use adaptive::integrate_adaptive_lanes;

/// States of a batch.
pub const NB: usize = NZ * LANES;
type ZB = SVector<f64, NB>;

/// Can runs of `spec` be made in lanes? Fixed-step euler or rk4 with no turbulence or
/// held noise through constant-coefficient Dryden or von Kármán filters (the von
/// Kármán modal filters in closed form, `sim/turb/`, their exponentials shared by
/// the lanes); adaptive rk23, rk45 or rk45-fehlberg with no turbulence or held or
/// per-step noise through the constant Dryden or von Kármán filters.
pub fn batchable(spec: &RunSpec) -> bool {
    // Closed-loop runs: fixed-step lanes only (`closed`); adaptive ones one by one.
    if spec.controller.is_some() && adaptive(spec) {
        return false;
    }
    let fixed = matches!(spec.integrator.method, Method::Euler | Method::Rk4)
        && spec.integrator.step.is_some();
    if adaptive(spec) {
        return turb_per_lane_ok(spec) && !spec.is_variant();
    }
    let turb_ok = match &spec.turbulence {
        None => true,
        Some(t) => {
            t.noise == NoiseMode::Held && t.filter == FilterVariant::Constant && !t.rotational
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
/// constant-coefficient Dryden or von Kármán filters driven by held or per-step noise
/// (each lane draws its own samples at its own stops and steps).
fn turb_per_lane_ok(spec: &RunSpec) -> bool {
    match &spec.turbulence {
        None => true,
        // Rotational gusts add states the lanes do not carry ([`super::NZR`]); the
        // constant von Kármán filters are evaluated per lane at its own time.
        Some(t) => t.filter == FilterVariant::Constant && !t.rotational,
    }
}

struct Batch<'a> {
    lanes: Vec<Aircraft<'a>>,
    /// von Kármán cells: the lanes' modal states at the start of the segment in force,
    /// lane-major per axis and mode (gathered once a noise sample, read every stage).
    vk_states: Option<[[[f64; LANES]; MAX_STATES]; 3]>,
    /// Adaptive von Kármán cells: each lane evaluates its own filters at its own time
    /// (decided once for the batch, not at every evaluation).
    vk_own_time: bool,
}

impl<'a> Batch<'a> {
    /// The fixed-step batch of `lanes`.
    fn new(lanes: Vec<Aircraft<'a>>) -> Self {
        let mut b = Batch {
            lanes,
            vk_states: None,
            vk_own_time: false,
        };
        b.gather_vk_states();
        b
    }

    /// The adaptive batch of `lanes` (each lane at its own time).
    fn adaptive(lanes: Vec<Aircraft<'a>>) -> Self {
        let vk_own_time = lanes[0]
            .turb
            .as_ref()
            .is_some_and(|tb| tb.vk_constant().is_some());
        Batch {
            lanes,
            vk_states: None,
            vk_own_time,
        }
    }

    /// The lanes' von Kármán states side by side (after every noise sample).
    fn gather_vk_states(&mut self) {
        let vks: Option<Vec<&super::turb::VonKarman>> = self
            .lanes
            .iter()
            .map(|a| a.turb.as_ref().and_then(|tb| tb.vk_held_constant()))
            .collect();
        self.vk_states = vks.map(|vks| {
            std::array::from_fn(|a| {
                std::array::from_fn(|i| std::array::from_fn(|l| vks[l].states()[a][i]))
            })
        });
    }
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
            (dx, g, gd) = match &self.vk_states {
                Some(xi) => {
                    let vk = tb.vk_held_constant().expect("gathered: von Kármán lanes");
                    // The modal filters' states are not in z: no derivatives there.
                    for a in 0..3 {
                        (g[a], gd[a]) = vk.eval_lanes(a, t, w[a], &xi[a]);
                    }
                    ([zero; 5], g, gd)
                }
                None => continuous_filters(&tb.c0, w, xf),
            };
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
    // The lanes never run filters that read the air path (only the airspeed-varying
    // von Kármán filters do, and they are not batched), so it is passed as zero.
    fn held(&mut self, k: u64, t: f64, _z: &ZB) {
        for a in &mut self.lanes {
            a.held(k, t, 0.0);
        }
        if self.vk_states.is_some() {
            self.gather_vk_states();
        }
    }
    fn per_step(&mut self, t: f64, _z: &ZB, h: Option<f64>) {
        for a in &mut self.lanes {
            a.per_step(t, 0.0, h);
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
        let mut sys = Batch::adaptive(lanes);
        return Ok((
            integrate_adaptive_lanes(specs, &mut sys, z0, trim_point)?,
            true,
        ));
    }
    if let Some(c) = &first.controller {
        return closed_lanes(specs, trim_point, c);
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
    let mut sys = Batch::new(lanes);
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
            control: None,
        })
        .collect();
    Ok((outputs, true))
}

/// Four closed-loop runs of one cell in lanes ([`closed`]); one by one when a lane fails.
fn closed_lanes(
    specs: &[RunSpec],
    trim_point: &TrimPoint,
    c: &crate::control::ControllerSpec,
) -> Result<(Vec<RunOutput>, bool)> {
    use closed::{ClosedBatch, NBC};
    let law = super::closed_loop_law(&specs[0], c, trim_point)?;
    let mut z = SVector::<f64, NBC>::zeros();
    let mut lanes = Vec::with_capacity(LANES);
    for (l, s) in specs.iter().enumerate() {
        let (mut a, zl) = Aircraft::start::<{ super::NZC }>(s, trim_point);
        a.ctrl = Some(Box::new(law.clone()));
        for i in 0..super::NZC {
            z[LANES * i + l] = zl[i];
        }
        lanes.push(a);
    }
    let mut sys = ClosedBatch {
        batch: Batch::new(lanes),
        law,
    };
    let run = integrate(&specs[0], &mut sys, &mut z)?;
    if run.status != super::Status::Completed {
        return one_by_one(specs, trim_point);
    }
    let outputs = run
        .records
        .into_iter()
        .zip(run.control)
        .map(|(channels, control)| RunOutput {
            status: run.status,
            message: run.message.clone(),
            t_end_s: run.t_end_s,
            stats: run.stats,
            trim: Some(trim_point.clone()),
            channels,
            predicted_ms: vec![],
            control,
        })
        .collect();
    Ok((outputs, true))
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
            let mut sys = Batch::new(lanes);
            let (mut za, mut zb) = (z, z);
            let (mut ta, mut tb) = (0.0, 0.0);
            let mut sa = Solver::<NB>::new(specs[0].integrator).unwrap();
            let mut sb = Solver::<NB>::new(specs[0].integrator).unwrap();
            for k in 0..300u64 {
                sys.held(k, ta, &za);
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
