//! Variable-step BDF ("Gear") orders 1–5 with a modified Newton iteration.
//!
//! At order k the new value x₁ satisfies Σ_m α_m X_m = h f(t₁, x₁), where α_m = h·L_m'(t₁)
//! are the derivatives of the Lagrange basis through t₁ and the k past points (exact
//! variable-step BDF). The predictor extrapolates the polynomial through k+1 past points;
//! the local error is (x₁ − x_pred)/(k+1) (the constant-step error constant, as in
//! Shampine & Reichelt's ode15s). Newton uses a forward-difference Jacobian that is
//! kept across steps and refreshed only when an iteration fails to converge; the
//! iteration matrix α₀I − hJ is re-factorised (nalgebra LU) when α₀/h changes, and a
//! step-size change below 20 % is not made, to keep factorisations rare.

use super::{Solver, StepError, System};
use nalgebra::{Const, DimMin, SMatrix, SVector, LU};

const KMAX: usize = 5;
const HIST: usize = KMAX + 2;

#[derive(Debug, Clone)]
pub(super) struct BdfState<const N: usize>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    ts: [f64; HIST],
    xs: [SVector<f64, N>; HIST],
    n: usize,
    f_first: SVector<f64, N>,
    k: usize,
    steps_at_order: usize,
    jac: SMatrix<f64, N, N>,
    jac_valid: bool,
    jac_fresh: bool,
    lu: Option<LU<f64, Const<N>, Const<N>>>,
    lu_key: f64,
    prev_d: SVector<f64, N>,
    prev_d_valid: bool,
    fails: usize,
}

impl<const N: usize> BdfState<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    pub(super) fn new() -> Self {
        BdfState {
            ts: [0.0; HIST],
            xs: [SVector::zeros(); HIST],
            n: 0,
            f_first: SVector::zeros(),
            k: 1,
            steps_at_order: 0,
            jac: SMatrix::zeros(),
            jac_valid: false,
            jac_fresh: false,
            lu: None,
            lu_key: f64::NAN,
            prev_d: SVector::zeros(),
            prev_d_valid: false,
            fails: 0,
        }
    }
    pub(super) fn reset(&mut self) {
        self.n = 0;
        self.k = 1;
        self.steps_at_order = 0;
        self.prev_d_valid = false;
        self.fails = 0;
        // The Jacobian stays a usable approximation across an input jump; it is
        // refreshed if Newton then fails.
    }
    fn push(&mut self, t: f64, x: SVector<f64, N>) {
        for j in (1..HIST).rev() {
            self.ts[j] = self.ts[j - 1];
            self.xs[j] = self.xs[j - 1];
        }
        self.ts[0] = t;
        self.xs[0] = x;
        self.n = (self.n + 1).min(HIST);
    }
    /// Extrapolate the polynomial through the first `m` past points to s = 1.
    fn extrapolate(&self, tau: &[f64], m: usize) -> SVector<f64, N> {
        let mut p = SVector::<f64, N>::zeros();
        for j in 0..m {
            let mut l = 1.0;
            for i in 0..m {
                if i != j {
                    l *= (1.0 - tau[i]) / (tau[j] - tau[i]);
                }
            }
            p.axpy(l, &self.xs[j], 1.0);
        }
        p
    }
}

/// α_m = L_m'(1) for nodes [1, τ_0 … τ_{k−1}] (derivative in units of s = (t − t_n)/h).
fn bdf_alphas(tau: &[f64], k: usize, alpha: &mut [f64; HIST]) {
    let mut nodes = [0.0; HIST];
    nodes[0] = 1.0;
    nodes[1..=k].copy_from_slice(&tau[..k]);
    let m = k + 1;
    alpha[0] = (1..m).map(|i| 1.0 / (1.0 - nodes[i])).sum();
    for j in 1..m {
        let mut num = 1.0;
        let mut den = 1.0;
        for i in 0..m {
            if i != j {
                den *= nodes[j] - nodes[i];
                if i != 0 {
                    num *= 1.0 - nodes[i];
                }
            }
        }
        alpha[j] = num / den;
    }
}

impl<const N: usize> Solver<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    fn fd_jacobian<Sy: System<N>>(&mut self, sys: &mut Sy, t: f64, x: &SVector<f64, N>) {
        let f0 = self.eval(sys, t, x);
        for j in 0..N {
            let d = f64::EPSILON.sqrt() * x[j].abs().max(1e-5);
            let mut xp = *x;
            xp[j] += d;
            let d = xp[j] - x[j];
            let col = (self.eval(sys, t, &xp) - f0) / d;
            self.bdf.jac.set_column(j, &col);
        }
        self.stats.jac_evals += 1;
        self.bdf.jac_valid = true;
        self.bdf.jac_fresh = true;
        self.bdf.lu_key = f64::NAN;
    }

    fn scaled_norm(&self, v: &SVector<f64, N>, x: &SVector<f64, N>) -> f64 {
        self.err_norm(v, x, x)
    }

    pub(super) fn bdf_step<Sy: System<N>>(
        &mut self,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        if self.bdf.n == 0 {
            let f0 = self.eval(sys, *t, x);
            self.bdf.push(*t, *x);
            self.bdf.f_first = f0;
            let h0 = self.initial_step(sys, *t, x, &f0, 1, t_stop);
            self.h = if self.h > 0.0 { self.h.min(h0) } else { h0 };
        }
        if !self.bdf.jac_valid {
            self.fd_jacobian(sys, *t, x);
        }
        let mut grow_limit = 2.0;
        loop {
            let h_prop = self.h.min(self.settings.max_step);
            let (h, reaches) = Self::fit(h_prop, *t, t_stop);
            let t_new = if reaches { t_stop } else { *t + h };
            let n = self.bdf.n;
            let k = self.bdf.k.min(n);
            let mut tau = [0.0; HIST];
            for j in 0..n {
                tau[j] = (self.bdf.ts[j] - *t) / h;
            }
            let x_pred = if n == 1 {
                *x + self.bdf.f_first * h
            } else {
                self.bdf.extrapolate(&tau, (k + 1).min(n))
            };
            let mut alpha = [0.0; HIST];
            bdf_alphas(&tau, k, &mut alpha);
            let mut psi = SVector::<f64, N>::zeros();
            for j in 0..k {
                psi.axpy(alpha[j + 1], &self.bdf.xs[j], 1.0);
            }
            // Iteration matrix α₀I − hJ.
            let key = alpha[0] / h;
            if self.bdf.lu.is_none() || key != self.bdf.lu_key {
                let m = SMatrix::<f64, N, N>::identity() * alpha[0] - self.bdf.jac * h;
                self.bdf.lu = Some(m.lu());
                self.bdf.lu_key = key;
                self.stats.lu_decomps += 1;
            }
            // Modified Newton.
            let mut xc = x_pred;
            let mut converged = false;
            let mut prev = f64::INFINITY;
            let mut finite = true;
            for it in 0..4 {
                let f = self.eval(sys, t_new, &xc);
                let g = xc * alpha[0] + psi - f * h;
                let Some(d) = self.bdf.lu.as_ref().and_then(|lu| lu.solve(&(-g))) else {
                    finite = false;
                    break;
                };
                xc += d;
                let nd = self.scaled_norm(&d, &xc);
                if !nd.is_finite() {
                    finite = false;
                    break;
                }
                let rate = nd / prev;
                if nd <= 1e-3
                    || (it > 0 && rate < 0.9 && rate / (1.0 - rate) * nd <= 0.03)
                    || (it == 0 && nd <= 0.01)
                {
                    converged = true;
                    break;
                }
                if it > 0 && rate >= 0.9 {
                    break;
                }
                prev = nd;
            }
            if !converged {
                self.stats.newton_failures += 1;
                if finite && !self.bdf.jac_fresh {
                    let xs0 = *x;
                    self.fd_jacobian(sys, *t, &xs0);
                    continue;
                }
                self.stats.rejected += 1;
                grow_limit = 1.0;
                let wanted = h * 0.25;
                if h <= self.settings.min_step || wanted < 1e-14 * t.abs().max(1.0) {
                    return Err(StepError::NewtonFailure { t_s: *t });
                }
                self.h = self.min_step_check(*t, wanted)?;
                continue;
            }
            let d = xc - x_pred;
            let err = self.err_norm(&d, x, &xc) / (k as f64 + 1.0);
            if err <= 1.0 || self.floor_accept(h, h_prop, true) {
                if err > 1.0 {
                    self.stats.clamped_min_step += 1;
                }
                let inv = |e: f64, order: usize| {
                    if e == 0.0 {
                        1e3
                    } else {
                        e.powf(-1.0 / (order as f64 + 1.0))
                    }
                };
                let mut fac = inv(err, k);
                let mut new_k = k;
                if k >= 2 && n > k {
                    let pm = self.bdf.extrapolate(&tau, k);
                    let em = self.err_norm(&(xc - pm), x, &xc) / k as f64;
                    let fm = inv(em, k - 1);
                    if fm > fac {
                        fac = fm;
                        new_k = k - 1;
                    }
                }
                if new_k == k
                    && k < KMAX
                    && n > k + 1
                    && self.bdf.prev_d_valid
                    && self.bdf.steps_at_order > k
                {
                    let ep = self.err_norm(&(d - self.bdf.prev_d), x, &xc) / (k as f64 + 2.0);
                    let fp = inv(ep, k + 1);
                    if fp > fac {
                        fac = fp;
                        new_k = k + 1;
                    }
                }
                if new_k == k && n == k && k < KMAX && err < 0.5 {
                    new_k = k + 1; // start-up: raise as history accumulates
                }
                let ratio = (0.9 * fac).clamp(0.2, grow_limit);
                let mut h_next = if (1.0..1.2).contains(&ratio) {
                    h
                } else {
                    h * ratio
                };
                if reaches {
                    h_next = h_next.max(h_prop.min(h_next * 2.0));
                }
                self.h = h_next
                    .min(self.settings.max_step)
                    .max(self.settings.min_step);
                if new_k != k {
                    self.bdf.steps_at_order = 0;
                    self.bdf.prev_d_valid = false;
                } else {
                    self.bdf.steps_at_order += 1;
                    self.bdf.prev_d = d;
                    self.bdf.prev_d_valid = true;
                }
                self.bdf.k = new_k;
                self.bdf.fails = 0;
                self.bdf.jac_fresh = false;
                self.bdf.push(t_new, xc);
                *x = xc;
                *t = t_new;
                self.stats.accept(h);
                return Ok(());
            }
            self.bdf.fails += 1;
            if self.bdf.fails >= 2 && self.bdf.k > 1 {
                self.bdf.k -= 1;
                self.bdf.steps_at_order = 0;
                self.bdf.prev_d_valid = false;
            }
            grow_limit = 1.0;
            self.after_reject(*t, h, err, k as f64, true, 0.9, h_prop)?;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_step_bdf_coefficients() {
        // BDF2 with constant step: (3/2) x₁ − 2 x₀ + (1/2) x₋₁ = h f.
        let mut a = [0.0; HIST];
        bdf_alphas(&[0.0, -1.0], 2, &mut a);
        for (got, want) in a.iter().zip([1.5, -2.0, 0.5]) {
            assert!((got - want).abs() < 1e-14);
        }
        // BDF1 = implicit Euler.
        bdf_alphas(&[0.0], 1, &mut a);
        assert_eq!((a[0], a[1]), (1.0, -1.0));
    }
}
