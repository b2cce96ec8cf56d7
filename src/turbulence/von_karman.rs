//! von Kármán turbulence (MIL-F-8785C §3.7.2.3; MIL-HDBK-1797 App. A; FAR/CS-25.341):
//! the exact spectra and autocorrelations, and the rational shaping filters that
//! realise them in the engine (docs/turbulence-von-karman.md).
//!
//! Spatial spectra, one-sided (∫₀^∞ Φ dΩ = σ²), a = 1.339:
//!
//! ```text
//! Φu(Ω)   = σu² (2Lu/π) / [1 + (a Lu Ω)²]^(5/6)
//! Φv,w(Ω) = σ² (L/π) [1 + (8/3)(a L Ω)²] / [1 + (a L Ω)²]^(11/6)
//! ```
//!
//! Both need one irrational factor: with τ = a L s / V (τ = j a Ω L on the imaginary
//! axis), the shaping filters driven by unit white noise (R_n(τ) = δ(τ), the Dryden
//! filters' drive; |H(jω)|² = π Φ(ω) for the one-sided temporal Φ) are exactly
//! H_u = σ √(2L/V) G(τ) and H_v = σ √(L/V) (1 + √(8/3) τ)/(1 + τ) · G(τ) with
//! G(τ) = (1 + τ)^(−5/6). G is realised by a rational function of order 5 with real
//! interlaced poles and zeros ([`FIT_POLES`], [`FIT_ZEROS`]), fitted once in the
//! dimensionless frequency (`scripts/fit_von_karman.py`: iteratively reweighted least
//! squares on the log-magnitude, started from Oustaloup's recursive pole–zero
//! distribution): |ln(|G_fit|²/|G|²)| ≤ 0.0146 for Ω L from 0.01 to 1000 — for every
//! L and V, because the fit is in Ω L. Above the band the fit falls as f⁻² (one pole more
//! than zeros) instead of f^(−5/3).
//!
//! The filter is held in modal form: n real poles ω_i = p_i V/(a L), states
//! ξ̇_i = ω_i (n − ξ_i), gust g = Σ c_i ξ_i (partial fractions). With the noise held over
//! an interval the states have a closed form at any time inside it,
//! ξ_i(t₀ + τ) = n + (ξ_i(t₀) − n) e^(−ω_i τ) — the engine evaluates the gusts that way
//! instead of integrating the filter, whose fastest pole (ω ≈ 1 260 V/L) would make an
//! explicit integrator unstable at the usual steps.

use super::dryden::DrydenParams;
use super::spectra::{Axis, SampledModel};
use nalgebra::{Complex, DMatrix};
use std::f64::consts::PI;

/// The constant a of the spectra as the standards print it. The value that makes
/// ∫₀^∞ Φ dΩ = σ² exactly is Γ(1/3)/(√π Γ(5/6)) = 1.338 98…, so with 1.339 the
/// spectra integrate to 0.999 985 σ² (the autocovariances below are normalised exactly).
pub const A_VK: f64 = 1.339;

/// Poles p_i of the fitted G(τ) ≈ (1 + τ)^(−5/6), in τ units (scripts/fit_von_karman.py).
pub const FIT_POLES: [f64; 5] = [
    1.0840963673890376,
    4.463059881485523,
    30.106171275446844,
    214.6997451558199,
    1683.7432546395573,
];

/// Zeros z_j of the fitted G(τ), in τ units.
pub const FIT_ZEROS: [f64; 4] = [
    3.3132962422312584,
    21.763112264164935,
    154.43385917725715,
    1166.2369148046796,
];

/// Most modal states of one axis (v, w: the fit's 5 poles and the pole at τ = 1).
pub const MAX_STATES: usize = 6;

/// Γ(1/3).
const GAMMA_THIRD: f64 = 2.678_938_534_707_747_6;

fn sl(p: &DrydenParams, axis: Axis) -> (f64, f64) {
    (p.sigma()[axis.index()], p.length()[axis.index()])
}

/// One-sided temporal PSD Φ(ω) [(m/s)² per rad/s] of the exact von Kármán spectrum at
/// airspeed `v_mps` (Φ(ω) = Φ(Ω = ω/V)/V).
pub fn phi_omega(p: &DrydenParams, axis: Axis, omega: f64, v_mps: f64) -> f64 {
    let (s, l) = sl(p, axis);
    let y2 = (A_VK * l * omega / v_mps).powi(2);
    match axis {
        Axis::U => s * s * 2.0 * l / (PI * v_mps) / (1.0 + y2).powf(5.0 / 6.0),
        _ => s * s * l / (PI * v_mps) * (1.0 + 8.0 / 3.0 * y2) / (1.0 + y2).powf(11.0 / 6.0),
    }
}

/// One-sided temporal PSD per Hz, 2π Φ(2πf) [(m/s)²/Hz], of the exact spectrum.
pub fn psd_per_hz(p: &DrydenParams, axis: Axis, f_hz: f64, v_mps: f64) -> f64 {
    2.0 * PI * phi_omega(p, axis, 2.0 * PI * f_hz, v_mps)
}

/// Autocovariance R(τ) of the exact spectrum (von Kármán 1948; MIL-HDBK-1797 App. A):
/// with ζ = V|τ|/(a L) and c = 2^(2/3)/Γ(1/3),
/// u: σ² c ζ^(1/3) K_{1/3}(ζ); v, w: σ² c ζ^(1/3) [K_{1/3}(ζ) − (ζ/2) K_{2/3}(ζ)]
/// (the lateral function g = f + (ζ/2) f′ of isotropic turbulence).
pub fn autocovariance(p: &DrydenParams, axis: Axis, tau_s: f64, v_mps: f64) -> f64 {
    let (s, l) = sl(p, axis);
    let z = v_mps * tau_s.abs() / (A_VK * l);
    // Below ζ = 1e-200 (and for a NaN) the Bessel series would not converge; there
    // R = σ² to every digit.
    if z.is_nan() || z <= 1e-200 {
        return s * s;
    }
    // K decays as e^(−ζ): beyond ζ = 700 the covariance is below 1e-300 of σ².
    if z > 700.0 {
        return 0.0;
    }
    let c = 2f64.powf(2.0 / 3.0) / GAMMA_THIRD * z.powf(1.0 / 3.0);
    let k13 = puruspe::besselik(1.0 / 3.0, z).1;
    match axis {
        Axis::U => s * s * c * k13,
        _ => s * s * c * (k13 - 0.5 * z * puruspe::besselik(2.0 / 3.0, z).1),
    }
}

/// The fitted G(jy) at dimensionless y = a Ω L.
pub fn fitted_g(y: f64) -> Complex<f64> {
    let s = Complex::new(0.0, y);
    let num: Complex<f64> = FIT_ZEROS.iter().map(|z| 1.0 + s / z).product();
    let den: Complex<f64> = FIT_POLES.iter().map(|p| 1.0 + s / p).product();
    num / den
}

/// The shaping filter of one axis in modal form: ξ̇_i = ω_i (n − ξ_i), g = Σ c_i ξ_i,
/// n unit white noise (R(τ) = δ(τ)), as the Dryden filters are driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalFilter {
    /// Number of states (5 for u, 6 for v and w).
    pub n: usize,
    /// Poles ω_i [rad/s] (the filter's eigenvalues are −ω_i).
    pub omega: [f64; MAX_STATES],
    /// Output weights c_i [m/s].
    pub c: [f64; MAX_STATES],
}

impl ModalFilter {
    /// The filter of `axis` for `params` at airspeed `v_mps`.
    pub fn new(params: &DrydenParams, axis: Axis, v_mps: f64) -> Self {
        let (s, l) = sl(params, axis);
        let unit = v_mps / (A_VK * l); // rad/s per τ unit
        let mut poles: Vec<f64> = FIT_POLES.to_vec();
        let mut zeros: Vec<f64> = FIT_ZEROS.to_vec();
        let gain = match axis {
            Axis::U => s * (2.0 * l / v_mps).sqrt(),
            _ => {
                poles.insert(0, 1.0);
                zeros.insert(0, 1.0 / (8.0f64 / 3.0).sqrt());
                s * (l / v_mps).sqrt()
            }
        };
        let n = poles.len();
        let mut f = ModalFilter {
            n,
            omega: [0.0; MAX_STATES],
            c: [0.0; MAX_STATES],
        };
        // Partial fractions of Π(1 + τ/z_j)/Π(1 + τ/p_i): residue of pole i at τ = −p_i.
        for i in 0..n {
            let num: f64 = zeros.iter().map(|z| 1.0 - poles[i] / z).product();
            let den: f64 = (0..n)
                .filter(|&k| k != i)
                .map(|k| 1.0 - poles[i] / poles[k])
                .product();
            f.omega[i] = poles[i] * unit;
            f.c[i] = gain * num / den;
        }
        f
    }

    /// H(jω) [m/s per unit noise].
    pub fn response(&self, omega: f64) -> Complex<f64> {
        (0..self.n)
            .map(|i| self.c[i] / Complex::new(1.0, omega / self.omega[i]))
            .sum()
    }

    /// One-sided PSD per Hz of the output, G(f) = 2|H(j2πf)|² (unit white noise,
    /// R_n(τ) = δ(τ)); equal to [`psd_per_hz`] up to the fit.
    pub fn psd_per_hz(&self, f_hz: f64) -> f64 {
        2.0 * self.response(2.0 * PI * f_hz).norm_sqr()
    }

    /// Stationary covariance of the states under continuous unit white noise:
    /// P_ij = ω_i ω_j / (ω_i + ω_j).
    pub fn stationary_continuous(&self) -> DMatrix<f64> {
        let w = &self.omega;
        DMatrix::from_fn(self.n, self.n, |i, j| w[i] * w[j] / (w[i] + w[j]))
    }

    /// Stationary covariance at the sample instants of the filter driven by noise held
    /// over `dt_s` (variance 1/dt): P = Φ P Φᵀ + Q with Φ = diag(e^(−ω dt)),
    /// Q_ij = (1 − φ_i)(1 − φ_j)/dt, so P_ij = Q_ij / (1 − φ_i φ_j).
    pub fn stationary_zoh(&self, dt_s: f64) -> DMatrix<f64> {
        let phi: Vec<f64> = (0..self.n).map(|i| (-self.omega[i] * dt_s).exp()).collect();
        DMatrix::from_fn(self.n, self.n, |i, j| {
            (1.0 - phi[i]) * (1.0 - phi[j]) / dt_s / (1.0 - phi[i] * phi[j])
        })
    }

    /// Exact discretisation over `dt_s` (samples of the continuous process):
    /// ξ_{k+1} = Φ ξ_k + e_k, Φ = diag(e^(−ω dt)), e_k ~ N(0, Q) with
    /// Q_ij = ω_i ω_j (1 − e^(−(ω_i+ω_j) dt))/(ω_i + ω_j) (Van Loan's integral, in closed
    /// form for a diagonal system). Returns (φ_i, a square root S of Q, S Sᵀ = Q, by the
    /// eigen-decomposition: Q is nearly singular where poles are close).
    pub fn exact_discrete(&self, dt_s: f64) -> ([f64; MAX_STATES], DMatrix<f64>) {
        let w = &self.omega;
        let mut phi = [0.0; MAX_STATES];
        for i in 0..self.n {
            phi[i] = (-w[i] * dt_s).exp();
        }
        let q = DMatrix::from_fn(self.n, self.n, |i, j| {
            w[i] * w[j] * (1.0 - phi[i] * phi[j]) / (w[i] + w[j])
        });
        (phi, sqrt_psd(&q))
    }

    /// Variance of the output under continuous white noise, cᵀ P c [(m/s)²].
    pub fn variance(&self) -> f64 {
        let p = self.stationary_continuous();
        self.quadratic(&p, 0.0)
    }

    /// Start-up window T/N_eff = 2∫₀^∞ ρ²(τ) dτ \[s\] of the output (docs/design/turbulence.md
    /// §3.1 test 7), in closed form: R(τ) = Σ α_i e^(−ω_i τ) with α_i = c_i Σ_j c_j P_ij,
    /// so ∫R² = Σ α_i α_k/(ω_i + ω_k).
    pub fn startup_window_s(&self) -> f64 {
        let p = self.stationary_continuous();
        let alpha: Vec<f64> = (0..self.n)
            .map(|i| self.c[i] * (0..self.n).map(|j| self.c[j] * p[(i, j)]).sum::<f64>())
            .collect();
        let r0: f64 = alpha.iter().sum();
        let mut i2 = 0.0;
        for i in 0..self.n {
            for k in 0..self.n {
                i2 += alpha[i] * alpha[k] / (self.omega[i] + self.omega[k]);
            }
        }
        2.0 * i2 / (r0 * r0)
    }

    /// Σ c_i c_j e^(−ω_i τ) P_ij: the autocovariance at lag τ ≥ 0 of a stationary
    /// output whose state covariance is P.
    fn quadratic(&self, p: &DMatrix<f64>, tau_s: f64) -> f64 {
        let mut r = 0.0;
        for i in 0..self.n {
            let e = (-self.omega[i] * tau_s).exp();
            for j in 0..self.n {
                r += self.c[i] * self.c[j] * e * p[(i, j)];
            }
        }
        r
    }

    /// Autocovariance R\[k\], k = 0..count, of the output sampled every `ts_s`: samples of
    /// the continuous process (`Exact`) or of the filter driven by noise held over `ts_s`
    /// (`Zoh`), stationary.
    pub fn sampled_autocovariance(&self, ts_s: f64, model: SampledModel, count: usize) -> Vec<f64> {
        let p = match model {
            SampledModel::Exact => self.stationary_continuous(),
            SampledModel::Zoh => self.stationary_zoh(ts_s),
        };
        (0..count)
            .map(|k| self.quadratic(&p, k as f64 * ts_s))
            .collect()
    }
}

/// A square root S of a symmetric positive semi-definite `p` (S Sᵀ = P): Q √Λ from its
/// eigen-decomposition, negative round-off eigenvalues clipped to zero.
pub fn sqrt_psd(p: &DMatrix<f64>) -> DMatrix<f64> {
    let e = p.clone().symmetric_eigen();
    let n = p.nrows();
    DMatrix::from_fn(n, n, |i, k| {
        e.eigenvectors[(i, k)] * e.eigenvalues[k].max(0.0).sqrt()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> DrydenParams {
        DrydenParams::OLOOP2
    }

    /// The fitted G against (1 + y²)^(−5/12) in magnitude: the stated bound over
    /// Ω L = 0.01 … 1000 holds on a dense grid, and the bound is tight (the fit is not
    /// better than stated by an order of magnitude, so the constant is the measured one).
    #[test]
    fn theory_val_fit_error_within_stated_bound() {
        let mut worst = 0.0f64;
        for k in 0..=5000 {
            let x = 10f64.powf(-2.0 + 5.0 * k as f64 / 5000.0); // Ω L
            let y = A_VK * x;
            let e = (fitted_g(y).norm_sqr() * (1.0 + y * y).powf(5.0 / 6.0)).ln();
            worst = worst.max(e.abs());
        }
        assert!(worst <= 0.0146 && worst > 0.01, "{worst}");
    }

    /// The modal filter's |H|² equals the exact spectrum times the fit's ratio, for u
    /// and w, at several L and V (the partial fractions are right).
    #[test]
    fn theory_val_modal_filter_matches_exact_spectrum_within_fit() {
        for (l, v) in [(150.0, 45.0), (533.0, 80.0), (30.0, 20.0)] {
            let p = DrydenParams::new([1.3, 0.8, 0.6], [l, l / 2.0, l / 2.0], Default::default())
                .unwrap();
            for axis in Axis::ALL {
                let f = ModalFilter::new(&p, axis, v);
                let lax = p.length()[axis.index()];
                for k in 0..200 {
                    let x = 10f64.powf(-2.0 + 5.0 * k as f64 / 199.0);
                    let fhz = x * v / lax / (2.0 * PI);
                    let got = f.psd_per_hz(fhz);
                    let want = psd_per_hz(&p, axis, fhz, v);
                    let r = (got / want).ln();
                    assert!(r.abs() <= 0.0147, "{axis:?} L {l} V {v} ΩL {x}: {r}");
                }
            }
        }
    }

    /// The exact spectra integrate to σ²·a₀/a with a₀ = Γ(1/3)/(√π Γ(5/6)) (trapezoid in
    /// ln Ω over 14 decades plus the analytic f^(−5/3) tail, 1e-6), and R(0) = σ² with
    /// R(τ) equal to the cosine transform of the spectrum (numerical, 1e-4 of σ²).
    #[test]
    fn theory_val_exact_spectrum_variance_and_autocovariance() {
        let p = params();
        let v = 45.0;
        for axis in Axis::ALL {
            let s2 = p.sigma()[axis.index()].powi(2);
            let lo: f64 = 1e-8;
            let hi: f64 = 1e6;
            let n = 200_000;
            let dl = (hi / lo).ln() / n as f64;
            let mut var = 0.0;
            for k in 0..=n {
                let w = lo * (k as f64 * dl).exp();
                let wt = if k == 0 || k == n { 0.5 } else { 1.0 };
                var += wt * phi_omega(&p, axis, w, v) * w * dl;
            }
            // Tail above hi: Φ ∝ ω^(−5/3), ∫ = Φ(hi)·hi·3/2.
            var += phi_omega(&p, axis, hi, v) * hi * 1.5;
            // Γ(1/3), √π, Γ(5/6) to 16 digits.
            let a0 = GAMMA_THIRD / (PI.sqrt() * 1.128_787_029_908_126);
            let want = a0 / A_VK;
            assert!(
                (var / s2 - want).abs() < 1e-6,
                "{axis:?}: {} vs {want}",
                var / s2
            );
            assert_eq!(autocovariance(&p, axis, 0.0, v), s2);
            for tau in [0.05, 0.5, 2.0, 10.0] {
                let mut r = 0.0;
                for k in 0..=n {
                    let w = lo * (k as f64 * dl).exp();
                    let wt = if k == 0 || k == n { 0.5 } else { 1.0 };
                    r += wt * phi_omega(&p, axis, w, v) * (w * tau).cos() * w * dl;
                }
                let want = autocovariance(&p, axis, tau, v);
                assert!(
                    (r - want).abs() < 1e-4 * s2,
                    "{axis:?} τ {tau}: {r} vs {want}"
                );
            }
        }
    }

    /// The MIL-F-8785C presets for von Kármán: L = 2500 ft above 2000 ft (Dryden: 1750),
    /// halfway at 1500 ft, the same low-altitude lengths and every σ unchanged.
    #[test]
    fn spec_val_presets_use_the_von_karman_lengths() {
        use crate::turbulence::{Severity, Spectrum};
        let ft = 0.3048;
        for (h_ft, l_vk, l_dr) in [(6000.0, 2500.0, 1750.0), (1500.0, 1750.0, 1375.0)] {
            let vk =
                DrydenParams::mil_8785c_for(h_ft * ft, Severity::Moderate, Spectrum::VonKarman)
                    .unwrap();
            let dr = DrydenParams::mil_8785c(h_ft * ft, Severity::Moderate).unwrap();
            for a in 0..3 {
                assert!(
                    (vk.length()[a] / ft - l_vk).abs() < 1e-9,
                    "{h_ft}: {:?}",
                    vk.length()
                );
                assert!(
                    (dr.length()[a] / ft - l_dr).abs() < 1e-9,
                    "{h_ft}: {:?}",
                    dr.length()
                );
                assert_eq!(vk.sigma()[a], dr.sigma()[a]);
            }
        }
        let low = |s| DrydenParams::mil_8785c_for(200.0, Severity::Light, s).unwrap();
        assert_eq!(low(Spectrum::VonKarman), low(Spectrum::Dryden));
    }

    /// The MIL-HDBK-1797 second/third-order forms (as MATLAB's von Kármán blocks
    /// document them: H_u = (1 + 0.25 T s)/(1 + 1.357 T s + 0.1987 T² s²), T = Lu/V;
    /// H_v = (1 + 2.7478 T s + 0.3398 T² s²)/(1 + 2.9958 T s + 1.9754 T² s² + 0.1539 T³ s³),
    /// T = 2Lv/V), normalised at DC, against the exact spectrum at L = 150 m,
    /// V = 45 m/s: they fall 10–46 % below it at 1–5 Hz (u 0.90 → 0.55, v 0.95 → 0.63),
    /// where this engine's filters stay within the fit's 1.5 %.
    #[test]
    fn theory_val_mil_hdbk_1797_forms_fall_below_exact() {
        let p = params();
        let (l, v) = (150.0, 45.0);
        let t = l / v;
        let hu = |s: Complex<f64>| {
            (1.0 + 0.25 * t * s) / (1.0 + 1.357 * t * s + 0.1987 * (t * s).powi(2))
        };
        let hv = |s: Complex<f64>| {
            (1.0 + 2.7478 * t * s + 0.3398 * (t * s).powi(2))
                / (1.0 + 2.9958 * t * s + 1.9754 * (t * s).powi(2) + 0.1539 * (t * s).powi(3))
        };
        let mut worst_hdbk = [1.0f64; 2];
        for fhz in [1.0, 2.0, 3.0, 5.0] {
            let s = Complex::new(0.0, 2.0 * PI * fhz);
            for (k, (axis, h)) in [(Axis::U, &hu as &dyn Fn(_) -> _), (Axis::V, &hv)]
                .into_iter()
                .enumerate()
            {
                let exact = psd_per_hz(&p, axis, fhz, v) / psd_per_hz(&p, axis, 0.0, v);
                let hdbk = h(s).norm_sqr() / exact;
                worst_hdbk[k] = worst_hdbk[k].min(hdbk);
                let f = ModalFilter::new(&p, axis, v);
                let ours = f.psd_per_hz(fhz) / psd_per_hz(&p, axis, fhz, v);
                assert!(ours.ln().abs() <= 0.0146, "{axis:?} {fhz} Hz: {ours}");
            }
        }
        assert!(
            worst_hdbk[0] < 0.56 && worst_hdbk[1] < 0.64,
            "{worst_hdbk:?}"
        );
    }

    /// The filter's variance is σ² to within the fit (the f⁻² tail above Ω L = 1000
    /// carries less power than f^(−5/3)); the ZOH-driven stationary covariance tends to
    /// the continuous one as dt → 0.
    #[test]
    fn theory_val_filter_variance_and_zoh_limit() {
        let p = params();
        for axis in Axis::ALL {
            let f = ModalFilter::new(&p, axis, 45.0);
            let s2 = p.sigma()[axis.index()].powi(2);
            let r = f.variance() / s2;
            assert!((r - 1.0).abs() < 0.01, "{axis:?}: {r}");
            let pc = f.stationary_continuous();
            let pz = f.stationary_zoh(1e-6);
            let d = (&pc - &pz).abs().max() / pc.abs().max();
            assert!(d < 1e-3, "{axis:?}: {d}");
        }
    }
}
