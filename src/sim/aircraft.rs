//! The aircraft and its Dryden filters as one ODE system of [`NZ`] states (and of
//! [`NZR`] with the rotational gusts, z[17..20]): the
//! trimmed start, the inputs at a time (controls, turbulence, discrete gusts), the
//! right-hand side, and the explicit Runge–Kutta stages computed here with the model
//! inlined (AVX-compiled where the CPU has it, through
//! [`crate::numerics::avx_or_portable`]).

use super::signals::{ControlInput, DiscreteGust, Shape};
use super::spec::RunSpec;
use super::turb::Turb;
use super::{ix, NZ, NZR};
use crate::control::Law;
use crate::integrate::tableau::ConstTableau;
use crate::integrate::{rk_stages_array, ArrayRhs, EmbeddedStages, FixedStages, System};
use crate::model::{Beaver, Vec12};
use crate::numerics::avx_or_portable;
use crate::trim::TrimPoint;
use nalgebra::SVector;

/// The aircraft + filters as one ODE system.
pub(super) struct Aircraft<'a> {
    pub(super) model: Beaver,
    pub(super) u0: Vec12,
    pub(super) inputs: &'a [ControlInput],
    pub(super) gusts: &'a [DiscreteGust],
    pub(super) turb: Option<Turb>,
    /// Midpoint of the current segment: discontinuous inputs are evaluated there.
    pub(super) t_mid: f64,
    /// The controller of a closed-loop run (its states at z[[`NZ`]..]); boxed, so that an
    /// open-loop run's aircraft keeps its size.
    pub(super) ctrl: Option<Box<Law>>,
}

impl<'a> Aircraft<'a> {
    /// The aircraft of run `spec` at its start: trimmed, filters initialised as the spec
    /// says (from the run's own initial-state streams); [`NZ`] states.
    pub(super) fn at_start(spec: &'a RunSpec, trim_point: &TrimPoint) -> (Self, SVector<f64, NZ>) {
        Self::start::<NZ>(spec, trim_point)
    }

    /// [`Aircraft::at_start`] over `N` states: [`NZ`], or [`NZR`] for a run with
    /// rotational gusts.
    pub(super) fn start<const N: usize>(
        spec: &'a RunSpec,
        trim_point: &TrimPoint,
    ) -> (Self, SVector<f64, N>) {
        let model = Beaver {
            betadot_mode: spec.betadot_mode,
        };
        let (x0, u0) = (trim_point.x.to_vector(), trim_point.u.to_vector());
        let mut z = SVector::<f64, N>::zeros();
        z.fixed_rows_mut::<12>(0).copy_from(&x0);
        let mut turb = spec.turbulence.as_ref().map(|t| {
            Turb::new(
                t,
                x0[ix::V],
                spec.seed,
                spec.replicate,
                spec.integrator.step,
            )
        });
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
            ctrl: None,
        };
        (sys, z)
    }

    /// The inputs before the controller at t (trim + open-loop signals, right-continuous
    /// as recorded).
    pub(super) fn open_inputs(&self, t: f64) -> Vec12 {
        let mut u = self.u0;
        for i in self.inputs {
            u[i.control.index()] += i.value(t);
        }
        u
    }

    /// Full input vector, turbulence-only (g, ġ) and the rotational gusts at time t for
    /// state z; filter derivatives into dz. `t_sig` is where discontinuous signals are
    /// evaluated.
    #[inline(always)]
    pub(super) fn inputs_at<const N: usize>(
        &self,
        t: f64,
        t_sig: f64,
        z: &SVector<f64, N>,
        dz: &mut SVector<f64, N>,
    ) -> Inputs {
        let mut u = self.u0;
        for i in self.inputs {
            let ts = if i.shape == Shape::Block { t_sig } else { t };
            u[i.control.index()] += i.value(ts);
        }
        // Only a closed-loop run's dimension carries a law (the branch is compiled out
        // of the open-loop runs, whose instructions stay as they were).
        if let (true, Some(c)) = (N == super::NZC, &self.ctrl) {
            // The law on the aircraft's states and its own (z[NZ..]), its ẋc into dz.
            let (zs, dzs) = (z.as_slice(), dz.as_mut_slice());
            c.eval(
                t,
                t_sig,
                &zs[..12],
                &zs[NZ..],
                u.as_mut_slice(),
                &mut dzs[NZ..],
            );
        }
        let (g, gd) = match &self.turb {
            Some(tb) => tb.eval(t, z, dz),
            None => ([0.0; 3], [0.0; 3]),
        };
        let rot = match &self.turb {
            Some(tb) if N == NZR => tb.rot_eval(t, z, dz, &gd),
            _ => [0.0; 3],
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
        Inputs { u, g, gd, rot }
    }
}

/// What acts on the aircraft at one time ([`Aircraft::inputs_at`]).
pub(super) struct Inputs {
    /// The model's input vector (controls, engine, wind: turbulence + discrete gusts).
    pub(super) u: Vec12,
    /// Turbulence gust velocities (body axes) [m/s].
    pub(super) g: [f64; 3],
    /// Their rates [m/s²].
    pub(super) gd: [f64; 3],
    /// Rotational gusts [p_g q_g r_g] [rad/s] (zero without them).
    pub(super) rot: [f64; 3],
}

impl Aircraft<'_> {
    /// Right-hand side at (t, z): the model through [`Beaver::derivatives`] (its own
    /// CPU dispatch), or with `INLINED` its equations inlined into the caller.
    /// Runs with rotational gusts (N = [`NZR`]) evaluate the model with them.
    #[inline(always)]
    fn rhs_by<const N: usize, const INLINED: bool>(
        &self,
        t: f64,
        z: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let mut dz = SVector::<f64, N>::zeros();
        let Inputs { u, rot, .. } = self.inputs_at(t, self.t_mid, z, &mut dz);
        let x: [f64; 12] = std::array::from_fn(|i| z[i]);
        let xd = match (N == NZR, INLINED) {
            (false, true) => self.model.derivatives_t(&x, &u.data.0[0]),
            (false, false) => self.model.derivatives(&Vec12::from(x), &u).data.0[0],
            (true, true) => self.model.derivatives_rot_t(&x, &u.data.0[0], &rot),
            (true, false) => self.model.derivatives_rot(&Vec12::from(x), &u, &rot).data.0[0],
        };
        dz.as_mut_slice()[..12].copy_from_slice(&xd);
        dz
    }

    /// (x_new, error, last stage) of one step of tableau `F` from (t, z), all stages
    /// with the model inlined ([`rk_stages_array`]: the solver's own operations, so
    /// the same bits); the first stage `k0` when given, else evaluated.
    #[inline(always)]
    pub(super) fn rk_step_inlined<const N: usize, const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &SVector<f64, N>,
        k0: Option<&SVector<f64, N>>,
    ) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>) {
        let x = &z.data.0[0];
        let k0 = match k0 {
            Some(k) => k.data.0[0],
            None => self.rhs_array(t, x),
        };
        let (x_new, err, k_last) = rk_stages_array::<f64, N, S, F>(t, t_new, h, x, k0, self);
        (
            SVector::from(x_new),
            SVector::from(err),
            SVector::from(k_last),
        )
    }
}

// Both AVX-compiled when the CPU has AVX (the model's equations inlined: 18 % fewer
// instructions than SSE2, the same IEEE operations), else portable; the same bits.
impl<const N: usize> FixedStages<N> for Aircraft<'_> {
    #[inline(always)]
    fn fixed_stages<const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        avx_or_portable(
            #[inline(always)]
            || self.rk_step_inlined::<N, S, F>(t, t_new, h, z, None).0,
            #[inline(always)]
            || self.rk_step_inlined::<N, S, F>(t, t_new, h, z, None).0,
        )
    }
}

impl<const N: usize> EmbeddedStages<N> for Aircraft<'_> {
    #[inline(always)]
    fn embedded_stages<const S: usize, F: ConstTableau<S>>(
        &self,
        t: f64,
        t_new: f64,
        h: f64,
        z: &SVector<f64, N>,
        k0: &SVector<f64, N>,
    ) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>) {
        avx_or_portable(
            #[inline(always)]
            || self.rk_step_inlined::<N, S, F>(t, t_new, h, z, Some(k0)),
            #[inline(always)]
            || self.rk_step_inlined::<N, S, F>(t, t_new, h, z, Some(k0)),
        )
    }
}

impl<const N: usize> ArrayRhs<f64, N> for Aircraft<'_> {
    #[inline(always)]
    fn rhs_array(&self, t: f64, z: &[f64; N]) -> [f64; N] {
        self.rhs_by::<N, true>(t, &SVector::from(*z)).data.0[0]
    }
}

impl<const N: usize> System<N> for Aircraft<'_> {
    #[inline(always)]
    fn rhs(&mut self, t: f64, z: &SVector<f64, N>) -> SVector<f64, N> {
        self.rhs_by::<N, false>(t, z)
    }
}
