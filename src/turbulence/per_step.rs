//! The theory of the historical per-step noise (FDC/Simulink's RandomNumber block in the
//! integration loop): each accepted integrator step k holds one sample w_k ~ N(0, s_k²)
//! over its length h_k — `per-step`: s² = 1, `per-step-scaled`: s² = 1/h — so the
//! forming filter is driven by a zero-order-hold process of variable hold. Its state
//! obeys exactly x_{k+1} = Φ(h_k) x_k + Γ(h_k) w_k (docs/design/turbulence.md §1.4), so
//! its covariance obeys P_{k+1} = Φ P Φᵀ + s_k² Γ Γᵀ.
//!
//! Two forms of that one law:
//! - [`Predictor`]: propagated during a run over the run's own accepted steps (any
//!   integrator, fixed or adaptive), for constant filter coefficients: the expected
//!   mean square of the gust at every output time of that run — exact when the steps
//!   do not depend on the samples (a fixed step). An adaptive controller does not
//!   ignore them: a sample changes the error of the step that holds it, so steps and
//!   samples are dependent and the prediction is then an approximation (the v gust
//!   runs 7–9 % below it at rk45 rtol 1e-7, docs/results.md).
//! - [`PerStepProcess`]: a fixed step h dividing the output interval Δ = m·h, sampled
//!   at the output times: x_{n+1} = F x_n + v_n with F = Φ(h)^m and
//!   Cov v = Σ_{k<m} Φ^k (s²ΓΓᵀ) Φ^kᵀ, from the filters' start (zero, or the stationary
//!   state of the process as made): the expected mean square and the expected Welch
//!   estimate of the records, start-up transient included.
//!
//! With h ≪ L/V both reduce to the continuous Dryden spectrum with the intensity
//! scaled by s²·h — for per-step noise the time-weighted law σ²·Σh²/Σh.

use super::dryden::DrydenParams;
use super::rotational::StateSpace;
use super::spectra::{discrete_lyapunov, state_form, zoh, Axis};
use super::von_karman::{ModalFilter, MAX_STATES};
use crate::welch::Welch;
use nalgebra::{DMatrix, Matrix2, SMatrix, SVector, Vector2};

/// Variance of the sample drawn for a step of length `h_s`: 1 for `per-step`, 1/h for
/// `per-step-scaled`.
pub fn sample_variance(scaled: bool, h_s: f64) -> f64 {
    if scaled {
        1.0 / h_s
    } else {
        1.0
    }
}

/// One axis of a [`Predictor`].
#[derive(Debug, Clone, Copy)]
struct AxisCov {
    a: Matrix2<f64>,
    b: Vector2<f64>,
    c: Vector2<f64>,
    p: Matrix2<f64>,
    /// Φ, Γ of the last hold (a fixed step reuses them).
    last: Option<(f64, Matrix2<f64>, Vector2<f64>)>,
}

/// One von Kármán axis of a [`Predictor`]: the modal filter's covariance, whose hold
/// has the closed form Φ = diag(e^(−ω_i h)), Γ_i = 1 − e^(−ω_i h).
#[derive(Debug, Clone, Copy)]
struct ModalCov {
    f: ModalFilter,
    p: [[f64; MAX_STATES]; MAX_STATES],
    /// φ_i of the last hold (a fixed step reuses them).
    last: Option<(f64, [f64; MAX_STATES])>,
}

impl ModalCov {
    fn step(&mut self, h_s: f64, var: f64) {
        let n = self.f.n;
        let phi = match self.last {
            Some((h, phi)) if h == h_s => phi,
            _ => {
                let mut phi = [0.0; MAX_STATES];
                for (p, w) in phi.iter_mut().zip(&self.f.omega).take(n) {
                    *p = (-w * h_s).exp();
                }
                self.last = Some((h_s, phi));
                phi
            }
        };
        for i in 0..n {
            for j in 0..n {
                self.p[i][j] =
                    phi[i] * self.p[i][j] * phi[j] + (1.0 - phi[i]) * (1.0 - phi[j]) * var;
            }
        }
    }

    fn mean_square(&self) -> f64 {
        let (c, n) = (&self.f.c, self.f.n);
        (0..n)
            .map(|i| c[i] * (0..n).map(|j| c[j] * self.p[i][j]).sum::<f64>())
            .sum()
    }
}

/// The axes of a [`Predictor`]: the Dryden filters or the von Kármán ones.
#[derive(Debug, Clone)]
enum Axes {
    Dryden(Box<[AxisCov; 3]>),
    Modal(Box<[ModalCov; 3]>),
}

/// The filter covariance of one run, propagated over its accepted steps.
#[derive(Debug, Clone)]
pub struct Predictor {
    axes: Axes,
}

impl Predictor {
    /// For filters of `params` at airspeed `v_mps` (constant coefficients), starting
    /// from covariance `p0` per axis.
    pub fn new(params: &DrydenParams, v_mps: f64, p0: [Matrix2<f64>; 3]) -> Self {
        let axes = Axis::ALL.map(|ax| {
            let (a, b, c) = state_form(params, ax, v_mps);
            AxisCov {
                a,
                b,
                c,
                p: p0[ax.index()],
                last: None,
            }
        });
        Predictor {
            axes: Axes::Dryden(Box::new(axes)),
        }
    }

    /// For the von Kármán filters `f` (constant coefficients), starting from the state
    /// covariance `p0` per axis (n × n, n the axis's states).
    pub fn von_karman(f: &[ModalFilter; 3], p0: &[DMatrix<f64>; 3]) -> Self {
        let axes = std::array::from_fn(|a| {
            let mut p = [[0.0; MAX_STATES]; MAX_STATES];
            for (i, row) in p.iter_mut().enumerate().take(f[a].n) {
                for (j, x) in row.iter_mut().enumerate().take(f[a].n) {
                    *x = p0[a][(i, j)];
                }
            }
            ModalCov {
                f: f[a],
                p,
                last: None,
            }
        });
        Predictor {
            axes: Axes::Modal(Box::new(axes)),
        }
    }

    /// A sample of variance `var` was held over an accepted step of `h_s`.
    pub fn step(&mut self, h_s: f64, var: f64) {
        let axes = match &mut self.axes {
            Axes::Dryden(axes) => axes,
            Axes::Modal(axes) => {
                axes.iter_mut().for_each(|ax| ax.step(h_s, var));
                return;
            }
        };
        for ax in axes.iter_mut() {
            let (phi, gamma) = match ax.last {
                Some((h, phi, gamma)) if h == h_s => (phi, gamma),
                _ => {
                    let (phi, gamma) = zoh(&ax.a, &ax.b, h_s);
                    ax.last = Some((h_s, phi, gamma));
                    (phi, gamma)
                }
            };
            ax.p = phi * ax.p * phi.transpose() + gamma * gamma.transpose() * var;
        }
    }

    /// The expected mean square of the gusts u, v, w now [m²/s²].
    pub fn mean_squares(&self) -> [f64; 3] {
        match &self.axes {
            Axes::Dryden(axes) => axes.map(|ax| (ax.c.transpose() * ax.p * ax.c)[(0, 0)]),
            Axes::Modal(axes) => axes.map(|ax| ax.mean_square()),
        }
    }
}

/// The stationary state covariance of the per-step process of `axis` at a fixed step
/// `h_s` (the start a stationary per-step run draws from).
pub fn stationary_covariance(
    params: &DrydenParams,
    axis: Axis,
    v_mps: f64,
    h_s: f64,
    scaled: bool,
) -> Matrix2<f64> {
    let (a, b, _) = state_form(params, axis, v_mps);
    let (phi, gamma) = zoh(&a, &b, h_s);
    discrete_lyapunov(
        &phi,
        &(gamma * gamma.transpose() * sample_variance(scaled, h_s)),
    )
}

/// A Cholesky factor L (L Lᵀ = P) of a 2 × 2 covariance (a singular one gives zeros
/// where it has no variance).
pub fn cholesky2(p: &Matrix2<f64>) -> Matrix2<f64> {
    let l11 = p[(0, 0)].max(0.0).sqrt();
    let l21 = if l11 > 0.0 { p[(1, 0)] / l11 } else { 0.0 };
    let l22 = (p[(1, 1)] - l21 * l21).max(0.0).sqrt();
    Matrix2::new(l11, 0.0, l21, l22)
}

/// Most states of a per-step process built from a [`StateSpace`]: a von Kármán axis (6)
/// with a rotational gust's lag (1).
pub const MAX_PS: usize = MAX_STATES + 1;

/// The per-step process of one gust at a fixed step, sampled at the output interval:
/// D states — a Dryden axis (2, the default), or any filter given as a [`StateSpace`]
/// ([`PerStepProcess::from_state_space`], padded to [`MAX_PS`] with states that never
/// move: Φ, Q and c zero there).
#[derive(Debug, Clone, Copy)]
pub struct PerStepProcess<const D: usize = 2> {
    f: SMatrix<f64, D, D>,
    q: SMatrix<f64, D, D>,
    c: SVector<f64, D>,
    p0: SMatrix<f64, D, D>,
    p_inf: SMatrix<f64, D, D>,
}

impl PerStepProcess<2> {
    /// The gust of `axis` (filters of `params` at `v_mps`) with a fixed step `h_s`,
    /// `mstep` steps per output interval, from the stationary state of the process as
    /// made (`stationary`) or from zero.
    pub fn new(
        params: &DrydenParams,
        axis: Axis,
        v_mps: f64,
        h_s: f64,
        mstep: usize,
        scaled: bool,
        stationary: bool,
    ) -> Self {
        let (a, b, c) = state_form(params, axis, v_mps);
        let (phi, gamma) = zoh(&a, &b, h_s);
        let q1 = gamma * gamma.transpose() * sample_variance(scaled, h_s);
        let p_inf = discrete_lyapunov(&phi, &q1);
        Self::from_hold(phi, q1, c, p_inf, mstep, stationary)
    }
}

impl PerStepProcess<MAX_PS> {
    /// The output of `ss` (driven by the per-step noise) with a fixed step `h_s`, `mstep`
    /// steps per output interval, from the stationary state of the process as made or
    /// from zero. At most [`MAX_PS`] states.
    pub fn from_state_space(
        ss: &StateSpace,
        h_s: f64,
        mstep: usize,
        scaled: bool,
        stationary: bool,
    ) -> Self {
        let n = ss.a.nrows();
        assert!(n <= MAX_PS, "a per-step process of {n} states");
        // zoh: Q = ΓΓᵀ/h (held noise of variance 1/h); per-step: ΓΓᵀ·s².
        let k = h_s * sample_variance(scaled, h_s);
        let (phi, q) = ss.zoh(h_s);
        let p_inf = ss.stationary_zoh(h_s) * k;
        let pad = |m: &DMatrix<f64>| {
            SMatrix::from_fn(|i, j| if i < n && j < n { m[(i, j)] } else { 0.0 })
        };
        let c = SVector::from_fn(|i, _| if i < n { ss.c[i] } else { 0.0 });
        Self::from_hold(pad(&phi), pad(&(q * k)), c, pad(&p_inf), mstep, stationary)
    }
}

impl<const D: usize> PerStepProcess<D> {
    /// From one step's hold: x' = Φ x + v, Cov v = `q1`, output c, stationary
    /// covariance `p_inf`.
    fn from_hold(
        phi: SMatrix<f64, D, D>,
        q1: SMatrix<f64, D, D>,
        c: SVector<f64, D>,
        p_inf: SMatrix<f64, D, D>,
        mstep: usize,
        stationary: bool,
    ) -> Self {
        let (mut f, mut q) = (SMatrix::identity(), SMatrix::zeros());
        for _ in 0..mstep {
            q = phi * q * phi.transpose() + q1;
            f = phi * f;
        }
        let p0 = if stationary { p_inf } else { SMatrix::zeros() };
        PerStepProcess { f, q, c, p0, p_inf }
    }

    /// The state covariance at output samples 0, 1, …, n − 1 (sample 0 at t = 0).
    fn covariances(&self, n: usize) -> Vec<SMatrix<f64, D, D>> {
        let mut out = Vec::with_capacity(n);
        let mut p = self.p0;
        for _ in 0..n {
            out.push(p);
            p = self.f * p * self.f.transpose() + self.q;
        }
        out
    }

    /// The expected mean square of output samples `skip .. skip + n`.
    pub fn expected_mean_square(&self, skip: usize, n: usize) -> f64 {
        let ps = self.covariances(skip + n);
        ps[skip..]
            .iter()
            .map(|p| (self.c.transpose() * p * self.c)[(0, 0)])
            .sum::<f64>()
            / n as f64
    }

    /// The stationary autocovariance at output lags 0 … n − 1 (the standard errors of
    /// the moment tests use it).
    pub fn stationary_autocovariance(&self, n: usize) -> Vec<f64> {
        let mut out = Vec::with_capacity(n);
        let mut pk = self.p_inf;
        for _ in 0..n {
            out.push((self.c.transpose() * pk * self.c)[(0, 0)]);
            pk = self.f * pk;
        }
        out
    }

    /// The expected Welch estimate of records `skip .. skip + n` at `fs_hz`, averaged over
    /// the records' segments, exact for this start: per segment the window-weighted lag
    /// sums c\[d\] = Σ_i w_i w_{i+d} cᵀ F^d P_i c ([`Welch::expected_from_lag_sums`]).
    pub fn expected_welch(&self, welch: &mut Welch, fs_hz: f64, skip: usize, n: usize) -> Vec<f64> {
        let cfg = *welch.config();
        let l = cfg.nperseg;
        let step = l - cfg.noverlap;
        let segments = cfg.segments(n);
        let ps = self.covariances(skip + n);
        // u_d = (Fᵀ)^d c, so cᵀ F^d P c = u_dᵀ (P c).
        let mut u = Vec::with_capacity(l);
        let mut ud = self.c;
        for _ in 0..l {
            u.push(ud);
            ud = self.f.transpose() * ud;
        }
        let w = welch.window().to_vec();
        let mut mean: Vec<f64> = vec![];
        for s in 0..segments {
            let n0 = skip + s * step;
            let mut c = vec![0.0; l];
            for i in 0..l {
                let pc = ps[n0 + i] * self.c;
                for d in 0..l - i {
                    c[d] += w[i] * w[i + d] * u[d].dot(&pc);
                }
            }
            let e = welch.expected_from_lag_sums(&c, fs_hz);
            if mean.is_empty() {
                mean = vec![0.0; e.len()];
            }
            for (m, v) in mean.iter_mut().zip(&e) {
                *m += v / segments as f64;
            }
        }
        mean
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::turbulence::spectra::{psd_per_hz, sampled_autocovariance, SampledModel};

    /// The per-step process at a fixed step from its stationary state equals the
    /// held-noise (ZOH) model at noise_dt = h scaled by h (per-step) or as it is
    /// (per-step-scaled): two formulations of one process.
    #[test]
    fn theory_val_per_step_is_the_zoh_model_scaled_by_h() {
        let p = DrydenParams::OLOOP2;
        for (h, m) in [(0.005, 4), (0.02, 1)] {
            for scaled in [false, true] {
                let ps = PerStepProcess::new(&p, Axis::W, 45.0, h, m, scaled, true);
                let r = ps.stationary_autocovariance(64);
                let zoh: Vec<f64> =
                    sampled_autocovariance(&p, Axis::W, 45.0, h, SampledModel::Zoh, 64 * m)
                        .into_iter()
                        .step_by(m)
                        .collect();
                let k = if scaled { 1.0 } else { h };
                for (a, b) in r.iter().zip(&zoh) {
                    assert!((a - k * b).abs() <= 1e-12 * b.abs().max(1e-300), "{a} {b}");
                }
                // Stationary: every sample has the stationary mean square.
                let ms = ps.expected_mean_square(10, 100);
                assert!((ms / r[0] - 1.0).abs() < 1e-12);
            }
        }
    }

    /// The run-time predictor over uniform steps equals the sampled process, and from
    /// zero it approaches the stationary level; with h ≪ L/V the intensity is σ²·h.
    #[test]
    fn theory_val_predictor_matches_the_sampled_process_and_the_h_law() {
        let p = DrydenParams::OLOOP2;
        let h = 0.01;
        let ps = PerStepProcess::new(&p, Axis::U, 45.0, h, 2, false, false);
        let mut pred = Predictor::new(&p, 45.0, [Matrix2::zeros(); 3]);
        for n in 1..200 {
            pred.step(h, 1.0);
            pred.step(h, 1.0);
            let want = ps.expected_mean_square(n, 1);
            let got = pred.mean_squares()[0];
            assert!((got / want - 1.0).abs() < 1e-12, "{n}: {got} {want}");
        }
        let r0 = ps.stationary_autocovariance(1)[0];
        assert!((r0 / (h * 1.0) - 1.0).abs() < 0.01, "σ²·h law: {r0}");
        // The continuous shape is the Dryden one at low frequency (sanity of c, b).
        assert!(psd_per_hz(&p, Axis::U, 0.01, 45.0) > 0.0);
    }
}
