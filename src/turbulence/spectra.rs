//! Theoretical Dryden spectra, variances and autocorrelations (docs/design/turbulence.md §1.1),
//! MIL-F-8785C form, one-sided: ∫₀^∞ Φ dω = σ².
//!
//! Temporal spectra at airspeed V (frozen field, ω = VΩ); `per_hz` gives G(f) =
//! 2π Φ(2πf), which `scipy.signal.welch(scaling="density")` estimates.

use super::dryden::{coeffs_u, coeffs_vw, stationary_u, stationary_vw, DrydenParams};
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;

/// Gust axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Longitudinal (body X).
    U,
    /// Lateral (body Y).
    V,
    /// Vertical (body Z).
    W,
}

impl Axis {
    /// All three.
    pub const ALL: [Axis; 3] = [Axis::U, Axis::V, Axis::W];
    /// 0, 1, 2.
    pub fn index(self) -> usize {
        self as usize
    }
    fn sl(self, p: &DrydenParams) -> (f64, f64) {
        (p.sigma()[self.index()], p.length()[self.index()])
    }
}

/// One-sided temporal PSD Φ(ω) [(m/s)² per rad/s] at airspeed `v_mps`.
pub fn phi_omega(p: &DrydenParams, axis: Axis, omega: f64, v_mps: f64) -> f64 {
    let (s, l) = axis.sl(p);
    let x = l * omega / v_mps;
    match axis {
        Axis::U => s * s * 2.0 * l / (PI * v_mps) / (1.0 + x * x),
        _ => s * s * l / (PI * v_mps) * (1.0 + 3.0 * x * x) / (1.0 + x * x).powi(2),
    }
}

/// One-sided temporal PSD per Hz: G(f) = 2π Φ(2πf) [(m/s)²/Hz].
pub fn psd_per_hz(p: &DrydenParams, axis: Axis, f_hz: f64, v_mps: f64) -> f64 {
    2.0 * PI * phi_omega(p, axis, 2.0 * PI * f_hz, v_mps)
}

/// Variance σ².
pub fn variance(p: &DrydenParams, axis: Axis) -> f64 {
    let (s, _) = axis.sl(p);
    s * s
}

/// Start-up window of docs/design/turbulence.md §3.1 test 7, T/N_eff = 2∫₀^∞ρ²(τ)dτ \[s\]: L/V for u,
/// 5L/(8V) for v and w (one "independent sample" of the mean square).
pub fn startup_window_s(p: &DrydenParams, axis: Axis, v_mps: f64) -> f64 {
    let (_, l) = axis.sl(p);
    match axis {
        Axis::U => l / v_mps,
        _ => 5.0 * l / (8.0 * v_mps),
    }
}

/// Autocovariance R(τ): u: σ²e^(−x); v, w: σ²e^(−x)(1 − x/2), x = V|τ|/L.
pub fn autocovariance(p: &DrydenParams, axis: Axis, tau_s: f64, v_mps: f64) -> f64 {
    let (s, l) = axis.sl(p);
    let x = v_mps * tau_s.abs() / l;
    match axis {
        Axis::U => s * s * (-x).exp(),
        _ => s * s * (-x).exp() * (1.0 - 0.5 * x),
    }
}

/// How the recorded samples were produced, for the autocovariance of the sampled process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SampledModel {
    /// Samples of the continuous process (exact discretisation).
    Exact,
    /// The continuous filter driven by white noise held over each sample interval
    /// (variance 1/Ts), sampled synchronously (docs/design/turbulence.md §1.4 "ZOH-driven").
    Zoh,
}

/// Autocovariance R\[k\], k = 0..n, of the gust sampled every `ts` seconds.
pub fn sampled_autocovariance(
    p: &DrydenParams,
    axis: Axis,
    v_mps: f64,
    ts: f64,
    model: SampledModel,
    n: usize,
) -> Vec<f64> {
    match model {
        SampledModel::Exact => (0..n)
            .map(|k| autocovariance(p, axis, k as f64 * ts, v_mps))
            .collect(),
        SampledModel::Zoh => {
            let (a, b, c) = state_form(p, axis, v_mps);
            let (phi, gamma) = zoh(&a, &b, ts);
            // Var n = 1/Ts (unit intensity).
            let q = gamma * gamma.transpose() / ts;
            let pk = discrete_lyapunov(&phi, &q);
            let mut out = Vec::with_capacity(n);
            let mut pk_lag = pk; // Φ^k P
            for _ in 0..n {
                out.push((c.transpose() * pk_lag * c)[(0, 0)]);
                pk_lag = phi * pk_lag;
            }
            out
        }
    }
}

/// The forming filter of `axis` in state form x' = A x + B w, g = Cᵀ x, at airspeed
/// `v_mps` (u: one state, padded with a decoupled stable second state so that every
/// axis is 2 × 2).
pub fn state_form(
    p: &DrydenParams,
    axis: Axis,
    v_mps: f64,
) -> (Matrix2<f64>, Vector2<f64>, Vector2<f64>) {
    let (s, l) = axis.sl(p);
    if axis == Axis::U {
        let k = coeffs_u(s, l, v_mps);
        let _ = stationary_u(&k);
        (
            Matrix2::new(-k.a0, 0.0, 0.0, -1.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(k.b0, 0.0),
        )
    } else {
        let k = coeffs_vw(s, l, v_mps);
        let _ = stationary_vw(&k);
        (
            Matrix2::new(0.0, 1.0, -k.a0, -k.a1),
            Vector2::new(0.0, 1.0),
            Vector2::new(k.b0, k.b1),
        )
    }
}

/// Zero-order-hold discretisation over `h`: Φ = e^(A h), Γ = ∫₀^h e^(As) ds B (one
/// augmented exponential), so that x(t + h) = Φ x(t) + Γ w for w held over the step.
pub fn zoh(a: &Matrix2<f64>, b: &Vector2<f64>, h: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    m.fixed_view_mut::<2, 2>(0, 0).copy_from(&(a * h));
    m.fixed_view_mut::<2, 1>(0, 2).copy_from(&(b * h));
    let e = m.exp();
    (
        e.fixed_view::<2, 2>(0, 0).into_owned(),
        e.fixed_view::<2, 1>(0, 2).into_owned(),
    )
}

/// The stationary covariance P = Φ P Φᵀ + Q, by doubling (converges quadratically).
pub fn discrete_lyapunov(phi: &Matrix2<f64>, q: &Matrix2<f64>) -> Matrix2<f64> {
    let (mut pk, mut ak) = (*q, *phi);
    for _ in 0..60 {
        let next = pk + ak * pk * ak.transpose();
        ak *= ak;
        if (next - pk).amax() <= 1e-16 * next.amax() {
            return next;
        }
        pk = next;
    }
    pk
}

#[cfg(test)]
mod tests {
    use super::*;

    fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        // Simpson on [a, b].
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    /// ∫₀^∞ Φ dω = σ² (with the substitution ω = tan θ·V/L to reach infinity).
    #[test]
    fn spectra_integrate_to_variance() {
        let p = DrydenParams {
            sigma_u_mps: 1.5,
            sigma_v_mps: 0.7,
            sigma_w_mps: 2.0,
            l_u_m: 533.0,
            l_v_m: 150.0,
            l_w_m: 91.0,
        };
        for ax in Axis::ALL {
            let l = p.length()[ax.index()];
            let v = 45.0;
            let total = integrate(
                |th: f64| {
                    let w = th.tan() * v / l;
                    phi_omega(&p, ax, w, v) * v / l / th.cos().powi(2)
                },
                0.0,
                PI / 2.0 - 1e-9,
                20000,
            );
            assert!(
                (total / variance(&p, ax) - 1.0).abs() < 1e-6,
                "{ax:?}: {total}"
            );
            // Per Hz integrates to the same.
            assert!(
                (psd_per_hz(&p, ax, 0.0, v) - 2.0 * PI * phi_omega(&p, ax, 0.0, v)).abs() < 1e-15
            );
        }
        // G_u(0) = 4σ²L/V (docs/design/turbulence.md §1.1).
        assert!((psd_per_hz(&p, Axis::U, 0.0, 45.0) - 4.0 * 1.5 * 1.5 * 533.0 / 45.0).abs() < 1e-9);
    }

    /// The ZOH-driven sampled process has the exact process's poles; for the first-order
    /// filter its variance differs only by the factor tanh(h/2τ)·2τ/h (docs/design/turbulence.md §1.4).
    #[test]
    fn zoh_sampled_autocovariance() {
        let p = DrydenParams::OLOOP2;
        let (v, ts) = (45.0, 0.05);
        let r = sampled_autocovariance(&p, Axis::U, v, ts, SampledModel::Zoh, 10);
        let tau = 150.0 / 45.0;
        let want0 = (ts / (2.0 * tau)).tanh() * 2.0 * tau / ts;
        assert!((r[0] - want0).abs() < 1e-12, "{} vs {want0}", r[0]);
        assert!((r[3] / r[0] - (-3.0 * ts / tau).exp()).abs() < 1e-12);
        let rv = sampled_autocovariance(&p, Axis::W, v, ts, SampledModel::Zoh, 3);
        let re = sampled_autocovariance(&p, Axis::W, v, ts, SampledModel::Exact, 3);
        assert!((rv[0] / re[0] - 1.0).abs() < 1e-3, "{rv:?} {re:?}");
    }
}
