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

use super::{
    check_envelope, continuous_filters, envelope_violation, integrate, ix, push_record, Aircraft,
    Envelope, FilterVariant, NoiseMode, Plant, RunOutput, RunSpec, NZ, Z,
};
use crate::error::Result;
use crate::integrate::{all_finite, Method, System};
use crate::model::real::{F64x4, LANES};
use crate::trim::TrimPoint;
use nalgebra::SVector;

/// States of a batch.
pub const NB: usize = NZ * LANES;
type ZB = SVector<f64, NB>;

/// Can runs of `spec` be made in lanes? Fixed-step euler or rk4; no turbulence, or held
/// noise through constant-coefficient filters.
pub fn batchable(spec: &RunSpec) -> bool {
    let fixed = matches!(spec.integrator.method, Method::Euler | Method::Rk4)
        && spec.integrator.step.is_some();
    let turb_ok = match &spec.turbulence {
        None => true,
        Some(t) => t.noise == NoiseMode::Held && t.filter == FilterVariant::Constant,
    };
    fixed && turb_ok
}

struct Batch<'a> {
    lanes: Vec<Aircraft<'a>>,
}

#[inline(always)]
fn lane_of(z: &ZB, l: usize) -> Z {
    Z::from_fn(|i, _| z[LANES * i + l])
}

/// Lanes of a batch state: state i of the four runs.
#[inline(always)]
fn lanes_at(z: &ZB, i: usize) -> F64x4 {
    F64x4([z[4 * i], z[4 * i + 1], z[4 * i + 2], z[4 * i + 3]])
}

/// Lane-wise quantities at (t, z), in the order of [`Aircraft::inputs_at`].
struct LaneInputs {
    /// Full input vector.
    u: [F64x4; 12],
    /// Turbulence-only gust velocities and rates.
    g: [F64x4; 3],
    gd: [F64x4; 3],
    /// Filter-state derivatives (when there is turbulence).
    dx_filters: Option<[F64x4; 5]>,
}

impl Batch<'_> {
    /// Inputs in force at t (discontinuous signals evaluated at `t_sig`; the same for
    /// every lane), then turbulence per lane.
    #[inline(always)]
    fn inputs(&self, t: f64, t_sig: f64, z: &ZB) -> LaneInputs {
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
        let mut u: [F64x4; 12] = std::array::from_fn(|k| F64x4([us[k]; LANES]));
        let zero = F64x4([0.0; LANES]);
        let (mut g, mut gd, mut dx_filters) = ([zero; 3], [zero; 3], None);
        if let Some(tb) = &a0.turb {
            let w = std::array::from_fn(|a| {
                F64x4(std::array::from_fn(|l| {
                    self.lanes[l].turb.as_ref().expect("same spec").w[a]
                }))
            });
            let dx;
            (dx, g, gd) =
                continuous_filters(&tb.c0, w, std::array::from_fn(|k| lanes_at(z, 12 + k)));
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
}

impl System<NB> for Batch<'_> {
    #[inline(always)]
    fn rhs(&mut self, t: f64, z: &ZB) -> ZB {
        let mut dz = ZB::zeros();
        let mut put = |i: usize, v: F64x4| {
            for l in 0..LANES {
                dz[LANES * i + l] = v.0[l];
            }
        };
        let inp = self.inputs(t, self.lanes[0].t_mid, z);
        if let Some(dx) = inp.dx_filters {
            for (k, d) in dx.into_iter().enumerate() {
                put(12 + k, d);
            }
        }
        let x: [F64x4; 12] = std::array::from_fn(|i| lanes_at(z, i));
        let xd = self.lanes[0].model.derivatives_lanes(&x, &inp.u);
        for (i, v) in xd.into_iter().enumerate() {
            put(i, v);
        }
        dz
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
    fn record(&self, t: f64, z: &ZB, records: &mut [Vec<Vec<f64>>]) {
        // Right-continuous, as the single run's record: the inputs in force from t on.
        let inp = self.inputs(t, t, z);
        let x: [F64x4; 12] = std::array::from_fn(|i| lanes_at(z, i));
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
    fn check(&self, z: &ZB, e: &Envelope) -> Option<String> {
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
        })
        .collect();
    Ok((outputs, true))
}
