//! Four closed-loop runs of one cell in SIMD lanes (fixed-step euler or rk4, held noise
//! or none): the open-loop batch's inputs and filters ([`Batch`]) with the controller's
//! states after the filters' ([`NZC`] per lane, state-major as the open-loop batch) and
//! its law evaluated on the lanes ([`crate::control::Law::eval`], generic over the
//! number type): each lane performs the IEEE operations of its single run in the same
//! order, so its record equals [`crate::sim::simulate_from`]'s bit for bit (tested).

use super::{Batch, LaneInputs};
use crate::control::{Law, NC_MAX};
use crate::integrate::tableau::ConstTableau;
use crate::integrate::{
    all_finite, rk_stages_array, ArrayRhs, FixedStages, Solver, StepError, System,
};
use crate::model::state::ix;
use crate::numerics::{avx_or_portable, F64x4, F64x4Avx, Lanes, Real, LANES};
use crate::sim::driver::{
    check_envelope, envelope_violation, push_record, record_control, Plant, Recorder, Violation,
};
use crate::sim::spec::{Envelope, NoiseMode};
use crate::sim::{NZ, NZC};
use nalgebra::SVector;

/// States of a closed-loop batch.
pub const NBC: usize = NZC * LANES;
type ZC = SVector<f64, NBC>;
type Z1 = SVector<f64, NZC>;

/// The closed-loop batch: the open-loop batch (whose lanes carry the law) and the law.
pub(super) struct ClosedBatch<'a> {
    pub(super) batch: Batch<'a>,
    pub(super) law: Law,
}

#[inline(always)]
fn to_lanes<T: Lanes>(z: &ZC) -> [T; NZC] {
    let z = z.as_slice();
    std::array::from_fn(|i| T::from([z[4 * i], z[4 * i + 1], z[4 * i + 2], z[4 * i + 3]]))
}

#[inline(always)]
fn from_lanes<T: Lanes>(v: &[T; NZC]) -> ZC {
    let mut z = ZC::zeros();
    for (i, &vi) in v.iter().enumerate() {
        let a: [f64; LANES] = vi.into();
        z.as_mut_slice()[LANES * i..LANES * (i + 1)].copy_from_slice(&a);
    }
    z
}

/// Lane `l` of a batch state, as its single run's state.
pub(super) fn lane_of(z: &ZC, l: usize) -> Z1 {
    Z1::from_fn(|i, _| z[LANES * i + l])
}

impl ClosedBatch<'_> {
    /// The four runs' inputs at (t, z) with the law applied (its ẋc into `dxc`).
    #[inline(always)]
    fn inputs<T: Lanes>(
        &self,
        t: f64,
        t_sig: f64,
        w: Option<[T; 3]>,
        z: &[T; NZC],
        dxc: &mut [T; NC_MAX],
    ) -> LaneInputs<T> {
        let mut inp = self
            .batch
            .inputs(t, t_sig, w, std::array::from_fn(|k| z[12 + k]));
        self.law.eval(t, t_sig, &z[..12], &z[NZ..], &mut inp.u, dxc);
        inp
    }

    #[inline(always)]
    fn rhs_lanes<T: Lanes>(&self, t: f64, w: Option<[T; 3]>, z: &[T; NZC]) -> [T; NZC] {
        let zero = T::splat(0.0);
        let mut dxc = [zero; NC_MAX];
        let inp = self.inputs(t, self.batch.lanes[0].t_mid, w, z, &mut dxc);
        let x: [T; 12] = std::array::from_fn(|i| z[i]);
        let xd = self.batch.lanes[0].model.derivatives_t(&x, &inp.u);
        let dxf = inp.dx_filters.unwrap_or([zero; 5]);
        std::array::from_fn(|i| match i {
            0..12 => xd[i],
            12..NZ => dxf[i - 12],
            _ => dxc[i - NZ],
        })
    }

    #[inline(always)]
    fn rk_step_lanes<T: Lanes, const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &ZC,
    ) -> ZC {
        let x: [T; NZC] = to_lanes(z);
        let w = self.batch.noise_lanes::<T>();
        let rhs = ClosedRhs { cb: self, w };
        let k0 = rhs.rhs_array(t, &x);
        from_lanes(&rk_stages_array::<T, NZC, S, F>(t, t_new, h, &x, k0, &rhs).0)
    }
}

struct ClosedRhs<'c, 'a, T> {
    cb: &'c ClosedBatch<'a>,
    w: Option<[T; 3]>,
}

impl<T: Lanes> ArrayRhs<T, NZC> for ClosedRhs<'_, '_, T> {
    #[inline(always)]
    fn rhs_array(&self, t: f64, z: &[T; NZC]) -> [T; NZC] {
        self.cb.rhs_lanes(t, self.w, z)
    }
}

impl FixedStages<NBC> for ClosedBatch<'_> {
    #[inline(always)]
    fn fixed_stages<const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &ZC,
    ) -> ZC {
        avx_or_portable(
            #[inline(always)]
            || self.rk_step_lanes::<F64x4Avx, S, F>(t, t_new, h, z),
            #[inline(always)]
            || self.rk_step_lanes::<F64x4, S, F>(t, t_new, h, z),
        )
    }
}

impl System<NBC> for ClosedBatch<'_> {
    fn rhs(&mut self, t: f64, z: &ZC) -> ZC {
        let w = self.batch.noise_lanes::<F64x4>();
        from_lanes(&self.rhs_lanes(t, w, &to_lanes(z)))
    }
}

impl Plant<NBC> for ClosedBatch<'_> {
    fn lanes(&self) -> usize {
        LANES
    }
    fn noise(&self) -> Option<(NoiseMode, f64)> {
        self.batch.lanes[0].noise()
    }
    fn held(&mut self, k: u64, t: f64, _z: &ZC) {
        for a in &mut self.batch.lanes {
            a.held(k, t, 0.0);
        }
        if self.batch.vk_states.is_some() {
            self.batch.gather_vk_states();
        }
    }
    fn per_step(&mut self, t: f64, _z: &ZC, h: Option<f64>) {
        for a in &mut self.batch.lanes {
            a.per_step(t, 0.0, h);
        }
    }
    fn set_t_mid(&mut self, t_mid: f64) {
        for a in &mut self.batch.lanes {
            a.t_mid = t_mid;
        }
    }
    fn control_names(&self) -> Option<Vec<String>> {
        Some(self.law.channel_names())
    }
    fn record(&self, t: f64, z: &ZC, records: &mut [Recorder]) {
        let zl: [F64x4; NZC] = to_lanes(z);
        let mut dxc = [F64x4::splat(0.0); NC_MAX];
        let inp = self.inputs(t, t, self.batch.noise_lanes(), &zl, &mut dxc);
        let x: [F64x4; 12] = std::array::from_fn(|i| zl[i]);
        let outputs = self.batch.lanes[0].model.recorded_outputs_lanes(&x, &inp.u);
        for (l, (a, rec)) in self.batch.lanes.iter().zip(records.iter_mut()).enumerate() {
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
            record_control(a, t, &lane_of(z, l), rec);
        }
    }
    fn step(
        &mut self,
        solver: &mut Solver<NBC>,
        t: &mut f64,
        z: &mut ZC,
        t_stop: f64,
    ) -> std::result::Result<(), StepError> {
        solver.step_own_fixed(self, t, z, t_stop)
    }
    fn check(&self, z: &ZC, e: &Envelope) -> Option<Violation> {
        if !all_finite(z) {
            return (0..LANES).find_map(|l| check_envelope(&lane_of(z, l), e));
        }
        (0..LANES).find_map(|l| {
            let at = |i: usize| z[LANES * i + l];
            envelope_violation(at(ix::V), at(ix::ALPHA), at(ix::BETA), e)
        })
    }
}
