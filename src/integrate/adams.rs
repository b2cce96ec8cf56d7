//! Variable-step, variable-order Adams–Bashforth–Moulton PECE, orders 1–12 (in the
//! spirit of MATLAB's ode113 / Shampine & Gordon).
//!
//! At order k the predictor is the k-step Adams–Bashforth formula on the actual past
//! nodes (order k) and the corrector the Adams–Moulton formula through the predicted
//! derivative and the same k past derivatives (order k+1). The corrected value is
//! propagated (local extrapolation) and ‖corrector − predictor‖ estimates the error of
//! the order-k formula. Orders k−1 and k+1 are estimated alike and the order allowing
//! the longest step is chosen. Variable-step coefficients are the integrals over
//! [t_n, t_n + h] of the Lagrange basis on the past nodes, evaluated by 7-point
//! Gauss–Legendre quadrature of the product form (exact: degree ≤ 12 < 14).

use super::{Solver, StepError, System};
use nalgebra::{Const, DimMin, SVector};

/// Highest order.
pub(super) const KMAX: usize = 12;
const HIST: usize = KMAX + 1;

/// Gauss–Legendre nodes and weights on [0, 1] (7 points; Abramowitz & Stegun 25.4.30).
const GL_X: [f64; 7] = [
    0.5 * (1.0 - 0.949_107_912_342_758_5),
    0.5 * (1.0 - 0.741_531_185_599_394_4),
    0.5 * (1.0 - 0.405_845_151_377_397_2),
    0.5,
    0.5 * (1.0 + 0.405_845_151_377_397_2),
    0.5 * (1.0 + 0.741_531_185_599_394_4),
    0.5 * (1.0 + 0.949_107_912_342_758_5),
];
const GL_W: [f64; 7] = [
    0.5 * 0.129_484_966_168_869_7,
    0.5 * 0.279_705_391_489_276_7,
    0.5 * 0.381_830_050_505_118_9,
    0.5 * 0.417_959_183_673_469_4,
    0.5 * 0.381_830_050_505_118_9,
    0.5 * 0.279_705_391_489_276_7,
    0.5 * 0.129_484_966_168_869_7,
];

/// w_j = ∫₀¹ Π_{i≠j} (s − s_i)/(s_j − s_i) ds for nodes s (len ≤ 14).
pub(super) fn lagrange_integrals(nodes: &[f64], w: &mut [f64]) {
    let m = nodes.len();
    for j in 0..m {
        let mut denom = 1.0;
        for i in 0..m {
            if i != j {
                denom *= nodes[j] - nodes[i];
            }
        }
        let mut acc = 0.0;
        for q in 0..7 {
            let mut p = 1.0;
            for i in 0..m {
                if i != j {
                    p *= GL_X[q] - nodes[i];
                }
            }
            acc += GL_W[q] * p;
        }
        w[j] = acc / denom;
    }
}

#[derive(Debug, Clone)]
pub(super) struct AdamsState<const N: usize> {
    /// Past times, most recent first.
    ts: [f64; HIST],
    /// f at the past times.
    fs: [SVector<f64, N>; HIST],
    n: usize,
    k: usize,
    /// Accepted steps since the order last changed.
    steps_at_order: usize,
    fails: usize,
}

impl<const N: usize> AdamsState<N> {
    pub(super) fn new() -> Self {
        AdamsState {
            ts: [0.0; HIST],
            fs: [SVector::zeros(); HIST],
            n: 0,
            k: 1,
            steps_at_order: 0,
            fails: 0,
        }
    }
    pub(super) fn reset(&mut self) {
        self.n = 0;
        self.k = 1;
        self.steps_at_order = 0;
        self.fails = 0;
    }
    fn push(&mut self, t: f64, f: SVector<f64, N>) {
        for j in (1..HIST).rev() {
            self.ts[j] = self.ts[j - 1];
            self.fs[j] = self.fs[j - 1];
        }
        self.ts[0] = t;
        self.fs[0] = f;
        self.n = (self.n + 1).min(HIST);
    }
}

impl<const N: usize> Solver<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    /// x + h Σ w_j f_j over the first `m` history points (predictor of order m).
    fn adams_predict(&self, x: &SVector<f64, N>, tau: &[f64], h: f64, m: usize) -> SVector<f64, N> {
        let mut w = [0.0; HIST + 1];
        lagrange_integrals(&tau[..m], &mut w);
        let mut p = *x;
        for j in 0..m {
            p.axpy(h * w[j], &self.adams.fs[j], 1.0);
        }
        p
    }

    /// x + h (w_0 f_new + Σ w_{j+1} f_j): corrector of order m+1 through `m` past points.
    fn adams_correct(
        &self,
        x: &SVector<f64, N>,
        tau: &[f64],
        h: f64,
        m: usize,
        f_new: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let mut nodes = [0.0; HIST + 1];
        nodes[0] = 1.0;
        nodes[1..=m].copy_from_slice(&tau[..m]);
        let mut w = [0.0; HIST + 1];
        lagrange_integrals(&nodes[..=m], &mut w);
        let mut c = *x;
        c.axpy(h * w[0], f_new, 1.0);
        for j in 0..m {
            c.axpy(h * w[j + 1], &self.adams.fs[j], 1.0);
        }
        c
    }

    pub(super) fn adams_step<Sy: System<N>>(
        &mut self,
        sys: &mut Sy,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> Result<(), StepError> {
        if self.adams.n == 0 {
            let f0 = self.eval(sys, *t, x);
            self.adams.push(*t, f0);
            self.adams.k = 1;
            let h0 = self.initial_step(sys, *t, x, &f0, 1, t_stop);
            self.h = if self.h > 0.0 { self.h.min(h0) } else { h0 };
        }
        let mut grow_limit = 2.0;
        loop {
            let h_prop = self.h.min(self.settings.max_step);
            let (h, reaches) = Self::fit(h_prop, *t, t_stop);
            let t_new = if reaches { t_stop } else { *t + h };
            let n = self.adams.n;
            let k = self.adams.k.min(n);
            let mut tau = [0.0; HIST];
            for j in 0..n {
                tau[j] = (self.adams.ts[j] - *t) / h;
            }
            let p = self.adams_predict(x, &tau, h, k);
            let fp = self.eval(sys, t_new, &p);
            let c = self.adams_correct(x, &tau, h, k, &fp);
            let finite = super::all_finite(&c) && super::all_finite(&fp);
            let err = if finite {
                self.err_norm(&(c - p), x, &c)
            } else {
                f64::INFINITY
            };
            if err <= 1.0 || self.floor_accept(h, h_prop, finite) {
                if err > 1.0 {
                    self.stats.clamped_min_step += 1;
                }
                let fc = self.eval(sys, t_new, &c); // E of PECE
                let inv = |e: f64, order: usize| {
                    if e == 0.0 {
                        1e3
                    } else {
                        e.powf(-1.0 / (order as f64 + 1.0))
                    }
                };
                let mut fac = inv(err, k);
                let mut new_k = k;
                if k >= 2 {
                    let pm = self.adams_predict(x, &tau, h, k - 1);
                    let fm = inv(self.err_norm(&(c - pm), x, &c), k - 1);
                    if fm > fac {
                        fac = fm;
                        new_k = k - 1;
                    }
                }
                // Raise only after k+1 steps at this order, so that the history the
                // higher-order formula extrapolates from spans comparable steps (ode113).
                if new_k == k && k < KMAX && n > k && self.adams.steps_at_order > k {
                    let pp = self.adams_predict(x, &tau, h, k + 1);
                    let cp = self.adams_correct(x, &tau, h, k + 1, &fp);
                    let fp1 = inv(self.err_norm(&(cp - pp), x, &c), k + 1);
                    if fp1 > fac {
                        fac = fp1;
                        new_k = k + 1;
                    }
                }
                let mut h_next = h * (0.9 * fac).clamp(0.2, grow_limit);
                if reaches {
                    h_next = h_next.max(h_prop.min(h_next * 2.0));
                }
                self.h = h_next
                    .min(self.settings.max_step)
                    .max(self.settings.min_step);
                self.adams.steps_at_order = if new_k == k {
                    self.adams.steps_at_order + 1
                } else {
                    0
                };
                self.adams.k = new_k;
                self.adams.fails = 0;
                self.adams.push(t_new, fc);
                *x = c;
                *t = t_new;
                self.stats.accept(h);
                return Ok(());
            }
            self.adams.fails += 1;
            // Second failure in a row: drop an order; third: restart at order 1 (ode113).
            if self.adams.fails == 2 && self.adams.k > 1 {
                self.adams.k -= 1;
                self.adams.steps_at_order = 0;
            } else if self.adams.fails >= 3 {
                self.adams.k = 1;
                self.adams.steps_at_order = 0;
            }
            grow_limit = 1.0;
            self.after_reject(*t, h, err, k as f64, finite, 0.9, h_prop)?;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_reproduce_known_adams_coefficients() {
        // Constant-step AB3: nodes 0, −1, −2 → 23/12, −16/12, 5/12.
        let mut w = [0.0; 4];
        lagrange_integrals(&[0.0, -1.0, -2.0], &mut w);
        for (a, b) in w.iter().zip([23.0 / 12.0, -16.0 / 12.0, 5.0 / 12.0]) {
            assert!((a - b).abs() < 1e-14, "{a} {b}");
        }
        // AM3 (order 3 through 1, 0, −1): 5/12, 8/12, −1/12.
        lagrange_integrals(&[1.0, 0.0, -1.0], &mut w);
        for (a, b) in w.iter().zip([5.0 / 12.0, 8.0 / 12.0, -1.0 / 12.0]) {
            assert!((a - b).abs() < 1e-14);
        }
        // 13 nodes: the rule integrates every monomial of degree ≤ 12 exactly, up to
        // round-off relative to the sum's condition number Σ|w_j||s_j|^d.
        let nodes: Vec<f64> = (0..13).map(|i| -(i as f64) * 0.7).collect();
        let mut w = [0.0; 13];
        lagrange_integrals(&nodes, &mut w);
        for d in 0..13 {
            let sum: f64 = nodes.iter().zip(w.iter()).map(|(s, w)| w * s.powi(d)).sum();
            let cond: f64 = nodes
                .iter()
                .zip(w.iter())
                .map(|(s, w)| (w * s.powi(d)).abs())
                .sum();
            let exact = 1.0 / (d as f64 + 1.0);
            assert!(
                (sum - exact).abs() <= 1e-13 * cond.max(1.0),
                "degree {d}: {sum} vs {exact}"
            );
        }
    }
}
