//! Runs that are not the plain nonlinear OLOOP run: fixed states ([`crate::fixed`]) and
//! the linear model OLOOP1-L ([`ModelKind::Linear`]).
//!
//! Both drive the same integration loop (`driver.rs`), with the same integrators,
//! control inputs, 1 − cos gusts, turbulence filters and noise modes; only the aircraft's
//! state derivative differs:
//! - fixed states: ẋ = f(x, u) with the fixed entries set to zero, so a fixed state keeps
//!   its initial value exactly;
//! - linear: the small-perturbation model of [`mod@crate::linearize`] at the run's own trim
//!   (x0, u0) over all 12 states and all 12 inputs (controls, engine, the six wind
//!   inputs), integrated in totals: the state is x = x0 + Δx and ẋ = A (x − x0) +
//!   B (u − u0), which is Δẋ = A Δx + B Δu. The columns are therefore totals (trim + Δ),
//!   column for column comparable with a nonlinear run; nx, ny, nz and γ are
//!   y0 + C Δx + D Δu with y0 the nonlinear outputs at the trim. xe and ye of a linear
//!   run are trim + Δ, where Δ excludes the steady motion along the trimmed path (the
//!   linear model's ẋe = 0 at trim): they are not positions and not meaningful.
//!
//! Each step is the solver's own generic step ([`crate::integrate::Solver::step`]), not
//! the inlined stages of the plain nonlinear run, so plain runs are untouched (bit for
//! bit) by this file.

use super::aircraft::Aircraft;
use super::aircraft::Inputs;
use super::driver::{
    check_envelope, integrate, push_row, record_control, Plant, Recorder, Violation,
};
use super::spec::{Envelope, ModelKind, NoiseMode, RunOutput, RunSpec};
use super::turb::AIR_PATH;
use super::NZR;
use crate::error::Result;
use crate::fixed::FixedStates;
use crate::integrate::System;
use crate::linearize::{linearize, Mat12};
use crate::model::Vec12;
use crate::trim::TrimPoint;
use nalgebra::SMatrix;
use nalgebra::SVector;

/// The linear model of a run, in the form the right-hand side uses.
struct Linear {
    x0: Vec12,
    u0: Vec12,
    a: Mat12,
    b: Mat12,
    /// The rotational gusts' columns of B.
    b_rot: SMatrix<f64, 12, 3>,
    /// Rows of C and D (and of D's rotational columns) for the recorded outputs
    /// [nx ny nz γ].
    c: SMatrix<f64, 4, 12>,
    d: SMatrix<f64, 4, 12>,
    d_rot: SMatrix<f64, 4, 3>,
    /// The nonlinear [nx ny nz γ] at (x0, u0).
    y0: [f64; 4],
}

/// Rows of [`crate::linearize::OUTPUT_NAMES`] giving the recorded [nx ny nz γ].
const RECORDED_ROWS: [usize; 4] = [1, 2, 3, 0];

/// The aircraft of a fixed-state or linear run.
pub(super) struct Variant<'a> {
    air: Aircraft<'a>,
    fixed: FixedStates,
    linear: Option<Linear>,
}

impl<'a> Variant<'a> {
    fn new(air: Aircraft<'a>, spec: &RunSpec, tp: &TrimPoint) -> Self {
        let linear = (spec.model == ModelKind::Linear).then(|| {
            let (x0, u0) = (tp.x.to_vector(), tp.u.to_vector());
            let lin = linearize(&air.model, &x0, &u0);
            Linear {
                x0,
                u0,
                a: lin.a,
                b: lin.b,
                b_rot: lin.b_rot,
                c: SMatrix::from_fn(|i, j| lin.c[(RECORDED_ROWS[i], j)]),
                d: SMatrix::from_fn(|i, j| lin.d[(RECORDED_ROWS[i], j)]),
                d_rot: SMatrix::from_fn(|i, j| lin.d_rot[(RECORDED_ROWS[i], j)]),
                y0: air.model.recorded_outputs(&x0, &u0),
            }
        });
        Variant {
            air,
            fixed: spec.fix_states,
            linear,
        }
    }

    /// ẋ of the aircraft at state x with inputs u and rotational gusts `rot` (in runs
    /// that have them), fixed entries zero.
    fn xdot(&self, x: &Vec12, u: &Vec12, rot: Option<&[f64; 3]>) -> Vec12 {
        let mut xd = match (&self.linear, rot) {
            (None, None) => self.air.model.derivatives(x, u),
            (None, Some(g)) => self.air.model.derivatives_rot(x, u, g),
            (Some(l), None) => l.a * (x - l.x0) + l.b * (u - l.u0),
            (Some(l), Some(g)) => l.a * (x - l.x0) + l.b * (u - l.u0) + l.b_rot * SVector::from(*g),
        };
        self.fixed.zero_derivatives(xd.as_mut_slice());
        xd
    }

    /// The recorded outputs [nx ny nz γ] at (x, u) (and `rot`, as in [`Variant::xdot`]).
    fn outputs(&self, x: &Vec12, u: &Vec12, rot: Option<&[f64; 3]>) -> [f64; 4] {
        match (&self.linear, rot) {
            (None, None) => self.air.model.recorded_outputs(x, u),
            (None, Some(g)) => self.air.model.recorded_outputs_rot(x, u, g),
            (Some(l), _) => {
                let mut y = l.c * (x - l.x0) + l.d * (u - l.u0);
                if let Some(g) = rot {
                    y += l.d_rot * SVector::from(*g);
                }
                std::array::from_fn(|i| l.y0[i] + y[i])
            }
        }
    }
}

impl<const N: usize> System<N> for Variant<'_> {
    fn rhs(&mut self, t: f64, z: &SVector<f64, N>) -> SVector<f64, N> {
        let mut dz = SVector::<f64, N>::zeros();
        let Inputs { u, rot, .. } = self.air.inputs_at(t, self.air.t_mid, z, &mut dz);
        let x: Vec12 = z.fixed_rows::<12>(0).into_owned();
        let rot = (N == NZR).then_some(&rot);
        dz.fixed_rows_mut::<12>(0)
            .copy_from(&self.xdot(&x, &u, rot));
        dz
    }
}

impl<const N: usize> Plant<N> for Variant<'_> {
    fn lanes(&self) -> usize {
        1
    }
    fn noise(&self) -> Option<(NoiseMode, f64)> {
        self.air.noise()
    }
    fn held(&mut self, k: u64, t: f64, z: &SVector<f64, N>) {
        self.air.held(k, t, z[AIR_PATH]);
    }
    fn per_step(&mut self, t: f64, z: &SVector<f64, N>, h: Option<f64>) {
        self.air.per_step(t, z[AIR_PATH], h);
    }
    fn set_t_mid(&mut self, t_mid: f64) {
        self.air.t_mid = t_mid;
    }
    fn record(&self, t: f64, z: &SVector<f64, N>, records: &mut [Recorder]) {
        let mut dz = SVector::<f64, N>::zeros();
        // Right-continuous: the inputs in force from t on (as the plain run records).
        let Inputs { u, g, gd, rot } = self.air.inputs_at(t, t, z, &mut dz);
        let x: Vec12 = z.fixed_rows::<12>(0).into_owned();
        let w = self.air.turb.as_ref().map_or([0.0; 3], |tb| tb.w);
        let y = self.outputs(&x, &u, (N == NZR).then_some(&rot));
        push_row(&mut records[0], t, &x.into(), &u.into(), [g, gd, w, rot], y);
        record_control(&self.air, t, z, &mut records[0]);
    }
    fn control_names(&self) -> Option<Vec<String>> {
        self.air.ctrl.as_ref().map(|l| l.channel_names())
    }
    fn check(&self, z: &SVector<f64, N>, e: &Envelope) -> Option<Violation> {
        check_envelope(z, e)
    }
}

/// A fixed-state or linear run from `tp` (see the module docs) over N states.
pub(super) fn simulate_variant<const N: usize>(
    spec: &RunSpec,
    tp: &TrimPoint,
    law: Option<crate::control::Law>,
) -> Result<RunOutput>
where
    nalgebra::Const<N>: nalgebra::DimMin<nalgebra::Const<N>, Output = nalgebra::Const<N>>,
{
    let (mut air, mut z) = Aircraft::start::<N>(spec, tp);
    air.ctrl = law.map(Box::new);
    let mut sys = Variant::new(air, spec, tp);
    // Fixed-state and linear runs carry no per-step prediction (the plant does not
    // report its steps to the turbulence's predictor): their predicted_ms stay NaN.
    Ok(integrate(spec, &mut sys, &mut z)?.single_run(tp))
}
