//! Explicit Runge–Kutta steps over any [`Tableau`]: fixed step, or adaptive with the
//! embedded error estimate and FSAL reuse.

use super::tableau::{ConstTableau, Tableau};
use super::{Solver, StepError, System};
use crate::model::real::Real;
use nalgebra::{Const, DimMin, SVector};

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
/// the solver's own step (`erk_stages`: stage i at x + Σ (h·a_ij)·k_j, the last stage at
/// exactly `t_new`, then x + Σ (h·b_i)·k_i and the error Σ (h·e_i)·k_i, terms in order,
/// zero coefficients skipped), so the same bits. Returns (x_new, error, last stage); for
/// systems that compute their steps themselves, compiled for the CPU around the model
/// ([`Solver::step_own_stages`]).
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

/// Stage storage (up to 7 stages) and the FSAL derivative at the current point.
#[derive(Debug, Clone)]
pub(super) struct ErkState<const N: usize> {
    k: [SVector<f64, N>; 7],
    /// f(t, x) at the current point, valid when `f_valid`.
    f0: SVector<f64, N>,
    f_valid: bool,
}

impl<const N: usize> ErkState<N> {
    pub(super) fn new() -> Self {
        ErkState {
            k: [SVector::zeros(); 7],
            f0: SVector::zeros(),
            f_valid: false,
        }
    }
    pub(super) fn invalidate(&mut self) {
        self.f_valid = false;
    }
}

impl<const N: usize> Solver<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    /// Stages of one step of size h from (t, x); returns (x_new, error vector). The
    /// last stage lands exactly on `t_new` (for left-continuous breakpoint handling).
    fn erk_stages<const S: usize, Sy: System<N>>(
        &mut self,
        tab: &Tableau<S>,
        sys: &mut Sy,
        t: f64,
        t_new: f64,
        x: &SVector<f64, N>,
        h: f64,
    ) -> (SVector<f64, N>, SVector<f64, N>) {
        self.erk.k[0] = self.erk.f0;
        for i in 1..S {
            let mut xi = *x;
            for j in 0..i {
                let a = tab.a[i][j];
                if a != 0.0 {
                    xi.axpy(h * a, &self.erk.k[j], 1.0);
                }
            }
            let ti = if tab.c[i] == 1.0 {
                t_new
            } else {
                t + tab.c[i] * h
            };
            let ki = self.eval(sys, ti, &xi);
            self.erk.k[i] = ki;
        }
        let mut x_new = *x;
        let mut err = SVector::<f64, N>::zeros();
        for i in 0..S {
            if tab.b[i] != 0.0 {
                x_new.axpy(h * tab.b[i], &self.erk.k[i], 1.0);
            }
            if tab.e[i] != 0.0 {
                err.axpy(h * tab.e[i], &self.erk.k[i], 1.0);
            }
        }
        (x_new, err)
    }

    /// The current point's derivative f0 (valid after `ensure_f0`).
    pub(super) fn erk_f0(&self) -> &SVector<f64, N> {
        &self.erk.f0
    }

    /// Record stages computed outside (`erk_adaptive_by`): the last stage (FSAL) and
    /// the S − 1 evaluations after f0.
    pub(super) fn erk_set_last_stage<const S: usize>(&mut self, k_last: SVector<f64, N>) {
        self.erk.k[S - 1] = k_last;
        self.stats.rhs_evals += S as u64 - 1;
    }

    fn ensure_f0<Sy: System<N>>(&mut self, sys: &mut Sy, t: f64, x: &SVector<f64, N>) {
        if !self.erk.f_valid {
            self.erk.f0 = self.eval(sys, t, x);
            self.erk.f_valid = true;
        }
    }

    /// Size h and end time of the next fixed step (`settings.step`) from t towards
    /// `t_stop`: shortened only to land on `t_stop`, and only when within round-off of
    /// a full step of it (the end is then exactly `t_stop`).
    pub(super) fn fixed_step_to(&self, t: f64, t_stop: f64) -> (f64, f64) {
        let h_nom = self.settings.step.unwrap_or(self.settings.max_step);
        let rem = t_stop - t;
        if h_nom >= rem * (1.0 - 1e-9) {
            (rem, t_stop)
        } else {
            (h_nom, t + h_nom)
        }
    }

    /// Accept the fixed step to (t_new, x_new) of size h, unless x_new is not finite.
    pub(super) fn accept_fixed(
        &mut self,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        x_new: SVector<f64, N>,
        t_new: f64,
        h: f64,
    ) -> Result<(), StepError> {
        if !super::all_finite(&x_new) {
            return Err(StepError::NonFinite { t_s: *t });
        }
        *x = x_new;
        *t = t_new;
        self.stats.accept(h);
        Ok(())
    }

    /// One fixed step (`settings.step`), shortened only to land on `t_stop`.
    pub(super) fn erk_fixed<const S: usize, Sy: System<N>>(
        &mut self,
        tab: &Tableau<S>,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        let (h, t_new) = self.fixed_step_to(*t, t_stop);
        self.erk.f_valid = false; // fixed-step methods here are not FSAL
        self.ensure_f0(sys, *t, x);
        let (x_new, _) = self.erk_stages(tab, sys, *t, t_new, x, h);
        self.erk.f_valid = false;
        self.accept_fixed(t, x, x_new, t_new, h)
    }

    /// One accepted adaptive step.
    pub(super) fn erk_adaptive<const S: usize, Sy: System<N>>(
        &mut self,
        tab: &Tableau<S>,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        self.erk_adaptive_by(tab, sys, t, x, t_stop, |s, sys, t, t_new, x, h| {
            s.erk_stages(tab, sys, t, t_new, x, h)
        })
    }

    /// One accepted adaptive step of `tab`, each attempt's stages from `stages(solver,
    /// sys, t, t_new, x, h)`, which returns (x_new, error) with the last stage in
    /// `erk.k[S − 1]` and the S − 1 evaluations counted, as `erk_stages` does.
    #[inline(always)]
    pub(super) fn erk_adaptive_by<const S: usize, Sy: System<N>>(
        &mut self,
        tab: &Tableau<S>,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
        mut stages: impl FnMut(
            &mut Self,
            &mut Sy,
            f64,
            f64,
            &SVector<f64, N>,
            f64,
        ) -> (SVector<f64, N>, SVector<f64, N>),
    ) -> Result<(), StepError> {
        self.ensure_f0(sys, *t, x);
        if self.h <= 0.0 {
            let f0 = self.erk.f0;
            self.h = self.initial_step(sys, *t, x, &f0, tab.order, t_stop);
        }
        let q = tab.err_order as f64;
        let mut grow_limit = 5.0;
        loop {
            let h_prop = self.h.min(self.settings.max_step);
            let (h, reaches) = Self::fit(h_prop, *t, t_stop);
            let t_new = if reaches { t_stop } else { *t + h };
            let (x_new, e) = stages(self, sys, *t, t_new, x, h);
            let finite = super::all_finite(&x_new);
            let err = if finite {
                self.err_norm(&e, x, &x_new)
            } else {
                f64::INFINITY
            };
            if err <= 1.0 || self.floor_accept(h, h_prop, finite) {
                if err > 1.0 {
                    self.stats.clamped_min_step += 1;
                }
                let fac = if err == 0.0 {
                    grow_limit
                } else {
                    (0.9 * err.powf(-1.0 / (q + 1.0))).clamp(0.2, grow_limit)
                };
                let mut h_next = h * fac;
                if reaches {
                    // A step shortened to land on a stop says little about the next one.
                    h_next = h_next.max(h_prop);
                }
                // A proposal below min_step is tried at min_step; the policy decides only
                // when that step then fails its error test (as MATLAB's hmin).
                self.h = h_next
                    .min(self.settings.max_step)
                    .max(self.settings.min_step);
                if tab.fsal {
                    self.erk.f0 = self.erk.k[S - 1];
                    self.erk.f_valid = true;
                } else {
                    self.erk.f_valid = false;
                }
                *x = x_new;
                *t = t_new;
                self.stats.accept(h);
                return Ok(());
            }
            grow_limit = 1.0;
            self.after_reject(*t, h, err, q, finite, 1.0, h_prop)?;
        }
    }
}
