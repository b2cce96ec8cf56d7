//! Rotational gusts p_g, q_g, r_g of MIL-F-8785C §3.7.3 (docs/rotational-gusts.md): their
//! spectra, their shaping filters as the engine runs them, and the theory of the sampled
//! processes that `analyze` judges the simulated channels against.
//!
//! # Convention
//! p_g, q_g, r_g are the angular velocity of the air mass in body axes: the aerodynamic
//! model sees p − p_g, q − q_g, r − r_g ([`crate::model::Beaver::derivatives_rot`]). A
//! gust field varying along the span or the fuselage rotates the air relative to the
//! aircraft: p_g = ∂w_g/∂y, q_g = −∂w_g/∂x, r_g = ∂v_g/∂x (x forward, y right, z down;
//! Etkin's definitions). Under the frozen field the aircraft meets at time t the field
//! at Vt, so ∂/∂x = (1/V) d/dt:
//!
//! ```text
//! q_g = −(s/V) / (1 + (4b/πV) s) · w_g,    r_g = +(s/V) / (1 + (3b/πV) s) · v_g,
//! ```
//!
//! the first-order lags being MIL-F-8785C's averaging over the aircraft's size (b the
//! wingspan). MIL-F-8785C prints q_g = ∂w_g/∂x and r_g = −∂v_g/∂x, MIL-HDBK-1797
//! other signs; the spectra are the same for every sign, the responses are not
//! (docs/rotational-gusts.md "Signs"). p_g has its own spectrum (the spanwise gradient
//! of w_g is not a function of w_g along the path) and its own noise stream:
//!
//! ```text
//! Φp(ω) = (σw² / (V Lw)) · 0.8 (π Lw / 4b)^(1/3) / (1 + (4bω/πV)²),
//! Φq(ω) = (ω/V)² / (1 + (4bω/πV)²) · Φw(ω),   Φr(ω) = (ω/V)² / (1 + (3bω/πV)²) · Φv(ω),
//! ```
//!
//! one-sided in ω as the translational spectra ([`super::spectra`]); Φp is the same for
//! the Dryden and the von Kármán cells (MIL-F-8785C gives one form), Φq, Φr take the
//! cell's own Φw, Φv.

use super::spectra::{state_form, SampledModel};
use super::von_karman::ModalFilter;
use super::{Axis, DrydenParams, Spectrum};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// A rotational gust component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RotAxis {
    /// Roll, p_g.
    P,
    /// Pitch, q_g.
    Q,
    /// Yaw, r_g.
    R,
}

impl RotAxis {
    /// All three.
    pub const ALL: [RotAxis; 3] = [RotAxis::P, RotAxis::Q, RotAxis::R];
    /// 0, 1, 2.
    pub fn index(self) -> usize {
        self as usize
    }
    /// The rotational gust of a channel name (`pg_radps` …), if it is one.
    pub fn of_channel(name: &str) -> Option<RotAxis> {
        CHANNELS
            .iter()
            .position(|c| *c == name)
            .map(|i| Self::ALL[i])
    }
}

/// The channels of the rotational gusts, in the order of [`RotAxis::ALL`].
pub const CHANNELS: [&str; 3] = ["pg_radps", "qg_radps", "rg_radps"];

/// Constants of the rotational filters at one airspeed: ṗ_x = k_p n_p − a_p p_x
/// (p_g = p_x), q̇_g = a_q (−ẇ_g/V − q_g), ṙ_g = a_r (v̇_g/V − r_g).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotCoeffs {
    /// πV/(4b) [1/s].
    pub a_p: f64,
    /// Gain of the p filter, σp √(2 a_p) [rad/s per unit noise], so that its variance
    /// k_p²/(2a_p) is σp².
    pub k_p: f64,
    /// πV/(4b) [1/s].
    pub a_q: f64,
    /// πV/(3b) [1/s].
    pub a_r: f64,
    /// 1/V [s/m].
    pub inv_v: f64,
}

impl RotCoeffs {
    /// The constants for `params`, airspeed `v_mps` and wingspan `b_m`.
    pub fn new(params: &DrydenParams, v_mps: f64, b_m: f64) -> Self {
        let a_p = PI * v_mps / (4.0 * b_m);
        RotCoeffs {
            a_p,
            k_p: variance_p(params, b_m).sqrt() * (2.0 * a_p).sqrt(),
            a_q: a_p,
            a_r: PI * v_mps / (3.0 * b_m),
            inv_v: 1.0 / v_mps,
        }
    }
}

/// σp² = ∫₀^∞ Φp dω = 0.1 π² σw² (π Lw / 4b)^(1/3) / (b Lw) [(rad/s)²], independent of V.
pub fn variance_p(params: &DrydenParams, b_m: f64) -> f64 {
    let (s, l) = (params.sigma_w_mps, params.l_w_m);
    0.1 * PI * PI * s * s * (PI * l / (4.0 * b_m)).cbrt() / (b_m * l)
}

/// One-sided temporal PSD Φ(ω) [(rad/s)² per rad/s] of rotational gust `rot` at airspeed
/// `v_mps`, wingspan `b_m`, for the cell's `spectrum` (module docs).
pub fn phi_omega(
    params: &DrydenParams,
    spectrum: Spectrum,
    rot: RotAxis,
    omega: f64,
    v_mps: f64,
    b_m: f64,
) -> f64 {
    let translational = |axis: Axis| match spectrum {
        Spectrum::Dryden => super::spectra::phi_omega(params, axis, omega, v_mps),
        Spectrum::VonKarman => super::von_karman::phi_omega(params, axis, omega, v_mps),
    };
    let lag = |k: f64| {
        let x = k * b_m * omega / (PI * v_mps);
        1.0 / (1.0 + x * x)
    };
    let d = omega / v_mps;
    match rot {
        RotAxis::P => {
            let (s, l) = (params.sigma_w_mps, params.l_w_m);
            s * s / (v_mps * l) * 0.8 * (PI * l / (4.0 * b_m)).cbrt() * lag(4.0)
        }
        RotAxis::Q => d * d * lag(4.0) * translational(Axis::W),
        RotAxis::R => d * d * lag(3.0) * translational(Axis::V),
    }
}

/// One-sided PSD per Hz, G(f) = 2π Φ(2πf) [(rad/s)²/Hz] (what Welch estimates).
pub fn psd_per_hz(
    params: &DrydenParams,
    spectrum: Spectrum,
    rot: RotAxis,
    f_hz: f64,
    v_mps: f64,
    b_m: f64,
) -> f64 {
    2.0 * PI * phi_omega(params, spectrum, rot, 2.0 * PI * f_hz, v_mps, b_m)
}

/// A linear system ẋ = A x + B n, y = C x driven by unit white noise n (R(τ) = δ(τ)).
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// A.
    pub a: DMatrix<f64>,
    /// B (one noise input).
    pub b: DVector<f64>,
    /// C (one output).
    pub c: DVector<f64>,
}

/// The translational filter of `axis` as the engine runs it, in state form (Dryden: the
/// u filter padded to two states by `state_form`; von Kármán: the modal states).
pub fn filter_state_space(
    params: &DrydenParams,
    spectrum: Spectrum,
    axis: Axis,
    v_mps: f64,
) -> StateSpace {
    match spectrum {
        Spectrum::Dryden => {
            let (a, b, c) = state_form(params, axis, v_mps);
            // The u filter is padded to 2 × 2 by state_form; v and w (the ones used
            // here) are genuinely second order.
            StateSpace {
                a: DMatrix::from_fn(2, 2, |i, j| a[(i, j)]),
                b: DVector::from_fn(2, |i, _| b[i]),
                c: DVector::from_fn(2, |i, _| c[i]),
            }
        }
        Spectrum::VonKarman => {
            let f = ModalFilter::new(params, axis, v_mps);
            StateSpace {
                a: DMatrix::from_fn(f.n, f.n, |i, j| if i == j { -f.omega[i] } else { 0.0 }),
                b: DVector::from_fn(f.n, |i, _| f.omega[i]),
                c: DVector::from_fn(f.n, |i, _| f.c[i]),
            }
        }
    }
}

/// The shaping filter of rotational gust `rot` from unit white noise, as the engine
/// runs it: p — its own first-order filter (one state); q, r — the w or v filter of
/// the cell's spectrum (its states first, in the engine's order) followed by the
/// first-order lag of ∓ġ/V (one state, last).
pub fn state_space(
    params: &DrydenParams,
    spectrum: Spectrum,
    rot: RotAxis,
    v_mps: f64,
    b_m: f64,
) -> StateSpace {
    let k = RotCoeffs::new(params, v_mps, b_m);
    let (axis, a_lag, sign) = match rot {
        RotAxis::P => {
            return StateSpace {
                a: DMatrix::from_element(1, 1, -k.a_p),
                b: DVector::from_element(1, k.k_p),
                c: DVector::from_element(1, 1.0),
            }
        }
        RotAxis::Q => (Axis::W, k.a_q, -1.0),
        RotAxis::R => (Axis::V, k.a_r, 1.0),
    };
    let f = filter_state_space(params, spectrum, axis, v_mps);
    let n = f.a.nrows();
    // ġ = Cᵀ(A x + B n); lag: ẏ = a (sign·ġ/V − y).
    let g = sign * a_lag * k.inv_v;
    let ca = f.c.transpose() * &f.a;
    let mut a = DMatrix::zeros(n + 1, n + 1);
    a.view_mut((0, 0), (n, n)).copy_from(&f.a);
    for j in 0..n {
        a[(n, j)] = g * ca[(0, j)];
    }
    a[(n, n)] = -a_lag;
    let mut b = DVector::zeros(n + 1);
    b.rows_mut(0, n).copy_from(&f.b);
    b[n] = g * f.c.dot(&f.b);
    let mut c = DVector::zeros(n + 1);
    c[n] = 1.0;
    StateSpace { a, b, c }
}

impl StateSpace {
    /// Stationary state covariance under continuous unit white noise: the solution of
    /// A P + P Aᵀ + B Bᵀ = 0 (A stable), by the Kronecker form
    /// (I ⊗ A + A ⊗ I) vec P = −vec(B Bᵀ), symmetrised.
    pub fn stationary_continuous(&self) -> DMatrix<f64> {
        self.lyapunov(&(&self.b * self.b.transpose()))
    }

    /// The solution X of A X + X Aᵀ + Q = 0 (A stable), by the Kronecker form
    /// (I ⊗ A + A ⊗ I) vec X = −vec Q, symmetrised.
    pub fn lyapunov(&self, q: &DMatrix<f64>) -> DMatrix<f64> {
        let n = self.a.nrows();
        let id = DMatrix::<f64>::identity(n, n);
        let m = id.kronecker(&self.a) + self.a.kronecker(&id);
        let rhs = -DVector::from_column_slice(q.as_slice());
        let x = m
            .lu()
            .solve(&rhs)
            .expect("a stable filter has a unique stationary covariance");
        let p = DMatrix::from_column_slice(n, n, x.as_slice());
        (&p + p.transpose()) * 0.5
    }

    /// Exact ZOH discretisation over `h`: x_{k+1} = Φ x_k + Γ n_k with n_k held, of
    /// variance 1/h; returns (Φ, Q = Γ Γᵀ/h).
    pub fn zoh(&self, h: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.a.nrows();
        let mut big = DMatrix::zeros(n + 1, n + 1);
        big.view_mut((0, 0), (n, n)).copy_from(&(&self.a * h));
        big.view_mut((0, n), (n, 1)).copy_from(&(&self.b * h));
        let e = big.exp();
        let phi = e.view((0, 0), (n, n)).into_owned();
        let gam = e.view((0, n), (n, 1)).into_owned();
        let q = &gam * gam.transpose() / h;
        (phi, q)
    }

    /// Stationary covariance at the sample instants of the system driven by noise held
    /// over `h`: P = Φ P Φᵀ + Q, by doubling.
    pub fn stationary_zoh(&self, h: f64) -> DMatrix<f64> {
        let (phi, q) = self.zoh(h);
        let (mut p, mut ak) = (q, phi);
        for _ in 0..80 {
            let next = &p + &ak * &p * ak.transpose();
            ak = &ak * &ak;
            let done = (&next - &p).amax() <= 1e-16 * next.amax();
            p = next;
            if done {
                break;
            }
        }
        p
    }

    /// Autocovariance R\[k\] = C Φ^k P Cᵀ, k = 0..count, of the output sampled every
    /// `ts_s`: samples of the continuous stationary process (`Exact`) or of the system
    /// driven by noise held over `ts_s` (`Zoh`).
    pub fn sampled_autocovariance(&self, ts_s: f64, model: SampledModel, count: usize) -> Vec<f64> {
        let p = match model {
            SampledModel::Exact => self.stationary_continuous(),
            SampledModel::Zoh => self.stationary_zoh(ts_s),
        };
        let phi = (&self.a * ts_s).exp();
        let mut v = &p * &self.c; // Φ^k P C
        let mut out = Vec::with_capacity(count);
        for _ in 0..count {
            out.push(self.c.dot(&v));
            v = &phi * v;
        }
        out
    }

    /// Variance of the output under continuous white noise, C P Cᵀ.
    pub fn variance(&self) -> f64 {
        let p = self.stationary_continuous();
        self.c.dot(&(&p * &self.c))
    }

    /// One-sided PSD per Hz of the output, 2 |C (jωI − A)⁻¹ B|² at ω = 2πf.
    pub fn psd_per_hz(&self, f_hz: f64) -> f64 {
        use nalgebra::Complex;
        let n = self.a.nrows();
        let w = 2.0 * PI * f_hz;
        let m = DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j {
                Complex::new(0.0, w)
            } else {
                Complex::new(0.0, 0.0)
            };
            d - Complex::new(self.a[(i, j)], 0.0)
        });
        let b = self.b.map(|x| Complex::new(x, 0.0));
        let x = m
            .lu()
            .solve(&b)
            .expect("jω is not a pole of a stable filter");
        let y: Complex<f64> = (0..n).map(|i| x[i] * self.c[i]).sum();
        2.0 * y.norm_sqr()
    }
}

/// The start-up window T/N_eff = 2∫₀^∞ ρ²(τ) dτ \[s\] of the output of `ss` (stationary,
/// ρ = R/R(0)), in closed form: R(τ) = cᵀ e^(Aτ) P c, so ∫R² = cᵀ X c with
/// A X + X Aᵀ + (P c)(P c)ᵀ = 0 (the integral of e^(Aτ) Q e^(Aᵀτ) is the solution of
/// that Lyapunov equation).
pub fn startup_window_s(ss: &StateSpace) -> f64 {
    let p = ss.stationary_continuous();
    let pc = &p * &ss.c;
    let x = ss.lyapunov(&(&pc * pc.transpose()));
    let r0 = ss.c.dot(&pc);
    2.0 * ss.c.dot(&(&x * &ss.c)) / (r0 * r0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::B_M;

    const V: f64 = 45.0;

    fn params() -> DrydenParams {
        DrydenParams {
            sigma_u_mps: 1.5,
            sigma_v_mps: 1.2,
            sigma_w_mps: 1.0,
            l_u_m: 533.0,
            l_v_m: 266.0,
            l_w_m: 150.0,
        }
    }

    /// ∫₀^∞ Φ dω by Simpson after ω = tan θ · a (θ to π/2).
    fn integral(f: impl Fn(f64) -> f64, a: f64) -> f64 {
        let n = 200_000;
        let hi = PI / 2.0 - 1e-7;
        let h = hi / n as f64;
        let g = |th: f64| f(th.tan() * a) * a / th.cos().powi(2);
        let mut s = g(0.0) + g(hi);
        for i in 1..n {
            s += g(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    /// theory_val: the closed-form σp² against the numerical integral of MIL-F-8785C's
    /// Φp, and every filter's variance (Lyapunov) against the integral of its exact
    /// spectrum — Dryden to 1e-6 (the filters are exact), von Kármán within its fit
    /// (|ln| ≤ 0.0146 in Φw, Φv: the variance within 3 %). Defects tried (each fails
    /// it): the lag of r given 4b/πV instead of 3b/πV; ġ taken as Cᵀ A x without the
    /// Cᵀ B n term.
    #[test]
    fn theory_val_rotational_variances() {
        let p = params();
        let sp = integral(
            |w| phi_omega(&p, Spectrum::Dryden, RotAxis::P, w, V, B_M),
            1.0,
        );
        assert!((sp / variance_p(&p, B_M) - 1.0).abs() < 1e-6, "{sp}");
        for spectrum in [Spectrum::Dryden, Spectrum::VonKarman] {
            for rot in RotAxis::ALL {
                let exact = integral(|w| phi_omega(&p, spectrum, rot, w, V, B_M), 1.0);
                let ss = state_space(&p, spectrum, rot, V, B_M);
                let tol = if spectrum == Spectrum::Dryden || rot == RotAxis::P {
                    1e-6
                } else {
                    0.03
                };
                let ratio = ss.variance() / exact;
                assert!((ratio - 1.0).abs() < tol, "{spectrum:?} {rot:?}: {ratio}");
            }
        }
    }

    /// theory_val: the filters' spectra |H|² against the standard's Φ at 0.01–20 Hz:
    /// Dryden to 1e-9 (exact rational forms), von Kármán within the fit's 0.0146.
    /// Defects tried (each fails it): the lag of r given 4b/πV; ġ taken as Cᵀ A x
    /// without the Cᵀ B n term. A wrong sign of q_g leaves every spectrum unchanged:
    /// `q_gust_opposes_w_gradient` catches it.
    #[test]
    fn theory_val_filter_spectra_match_the_standard() {
        let p = params();
        for spectrum in [Spectrum::Dryden, Spectrum::VonKarman] {
            for rot in RotAxis::ALL {
                let ss = state_space(&p, spectrum, rot, V, B_M);
                let tol = if spectrum == Spectrum::Dryden || rot == RotAxis::P {
                    1e-9
                } else {
                    0.0147
                };
                for f in [0.01, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0] {
                    let got = ss.psd_per_hz(f);
                    let want = psd_per_hz(&p, spectrum, rot, f, V, B_M);
                    assert!(
                        (got / want).ln().abs() < tol,
                        "{spectrum:?} {rot:?} {f}: {got} {want}"
                    );
                }
            }
        }
    }

    /// The sign convention (module docs): q_g = −∂w_g/∂x = −ẇ_g/V (low-passed), so
    /// q_g(t) correlates negatively with the recent increase of w_g, w_g(t) − w_g(t − Δ),
    /// and r_g positively with that of v_g. On the stationary augmented filter:
    /// E[y(t) g(t − Δ)] = e_yᵀ e^(AΔ) P C_g. Defect tried: sign +1 for q (the
    /// assertion flips).
    #[test]
    fn q_gust_opposes_w_gradient() {
        let p = params();
        for (rot, axis, want) in [(RotAxis::Q, Axis::W, -1.0), (RotAxis::R, Axis::V, 1.0)] {
            for spectrum in [Spectrum::Dryden, Spectrum::VonKarman] {
                let ss = state_space(&p, spectrum, rot, V, B_M);
                let n = ss.a.nrows();
                let pc = ss.stationary_continuous();
                let f = filter_state_space(&p, spectrum, axis, V);
                let mut cg = DVector::zeros(n);
                cg.rows_mut(0, n - 1).copy_from(&f.c);
                let delta = 1.0 / RotCoeffs::new(&p, V, B_M).a_q;
                let lagged = (&ss.a * delta).exp() * &pc * &cg;
                let now = &pc * &cg;
                let cov = now[n - 1] - lagged[n - 1];
                assert_eq!(cov.signum(), want, "{rot:?} {spectrum:?}: {cov}");
            }
        }
    }

    /// The start-up window in closed form against the filters' own closed forms: p's
    /// first-order filter 2∫e^(−2aτ) = 1/a; the Dryden v, w filters 5L/(8V)
    /// (`spectra::startup_window_s`); the von Kármán modal filters (`ModalFilter::
    /// startup_window_s`, Σ α_i α_k/(ω_i + ω_k)) — all to 1e-9 — and, for the q lag, a
    /// trapezoid sum of the sampled ρ² on a fine grid (1e-3). Defect tried: the
    /// Lyapunov right-hand side P c cᵀ instead of (P c)(P c)ᵀ (fails).
    #[test]
    fn theory_val_startup_window_closed_form() {
        let p = DrydenParams::OLOOP2;
        let v = 45.0;
        let k = RotCoeffs::new(&p, v, B_M);
        let sp = startup_window_s(&state_space(&p, Spectrum::Dryden, RotAxis::P, v, B_M));
        assert!((sp * k.a_p - 1.0).abs() < 1e-9, "{sp}");
        for axis in [Axis::V, Axis::W] {
            let ss = filter_state_space(&p, Spectrum::Dryden, axis, v);
            let want = crate::turbulence::spectra::startup_window_s(&p, axis, v);
            assert!(
                (startup_window_s(&ss) / want - 1.0).abs() < 1e-9,
                "{axis:?}"
            );
        }
        for axis in Axis::ALL {
            let ss = filter_state_space(&p, Spectrum::VonKarman, axis, v);
            let want = ModalFilter::new(&p, axis, v).startup_window_s();
            assert!(
                (startup_window_s(&ss) / want - 1.0).abs() < 1e-9,
                "{axis:?}"
            );
        }
        let ss = state_space(&p, Spectrum::Dryden, RotAxis::Q, v, B_M);
        let dt = 1e-4;
        let r = ss.sampled_autocovariance(dt, SampledModel::Exact, 400_000);
        let sum: f64 = r.iter().map(|x| (x / r[0]).powi(2)).sum::<f64>() - 0.5;
        let num = 2.0 * dt * sum;
        assert!((startup_window_s(&ss) / num - 1.0).abs() < 1e-3, "{num}");
    }
}
