//! Expected level-crossing and maxima rates of a stationary Gaussian sequence sampled
//! every Δt (docs/design/crossings.md): per sample, from its mean μ, variance σ² and
//! sampled autocovariance R(Δt), R(2Δt) — and Rice's continuous rate where the process
//! is differentiable.

use super::normal::{bvn_upper, normal_cdf};
use std::f64::consts::PI;

/// Expected up-crossings of the standardised level `a` = (u − μ)/σ per sample,
/// P(x_k < u ≤ x_{k+1}) = Φ(a) − Φ₂(a, a; ρ), ρ = R(Δt)/R(0) (Kedem 1994; Rice 1945 in
/// the limit). Evaluated in the form whose two terms are small (Φ(−a) − P(X > a, Y > a)
/// for a > 0), so the tails keep their relative precision.
pub fn up_crossings_per_sample(a: f64, rho: f64) -> f64 {
    let v = if a > 0.0 {
        normal_cdf(-a) - bvn_upper(a, a, rho)
    } else {
        normal_cdf(a) - bvn_upper(-a, -a, rho)
    };
    v.max(0.0)
}

/// Expected up-crossings of the mean per sample: arccos(ρ)/(2π) (the value of
/// [`up_crossings_per_sample`] at a = 0 in closed form).
pub fn mean_crossings_per_sample(rho: f64) -> f64 {
    rho.clamp(-1.0, 1.0).acos() / (2.0 * PI)
}

/// Expected local maxima (x_{k−1} < x_k > x_{k+1}) per interior sample:
/// 1/4 + asin(r)/(2π), r = (R₀ − 2R₁ + R₂)/(2(R₀ − R₁)) the correlation of the two
/// differences x_k − x_{k−1} and x_k − x_{k+1} (Sheppard's orthant probability).
pub fn maxima_per_sample(r0: f64, r1: f64, r2: f64) -> f64 {
    let r = ((r0 - 2.0 * r1 + r2) / (2.0 * (r0 - r1))).clamp(-1.0, 1.0);
    0.25 + r.asin() / (2.0 * PI)
}

/// Expected probability of a sample below the standardised level `a`: Φ(a).
pub fn below_probability(a: f64) -> f64 {
    normal_cdf(a)
}

/// Rice's zero up-crossing rate \[Hz\] of a differentiable stationary Gaussian process,
/// N₀ = √(m₂/m₀), from the one-sided spectral moments in Hz, m_k = ∫₀^∞ f^k S(f) df
/// (equal to (1/2π)√(λ₂/λ₀) in angular frequency); None when m₂ is not finite (the
/// Dryden and von Kármán gusts: their spectra fall as f⁻² and f⁻⁵ᐟ³, the process is not
/// differentiable and its continuous crossing rate is infinite).
pub fn rice_n0_hz(m0: f64, m2_hz2: f64) -> Option<f64> {
    (m0 > 0.0 && m2_hz2.is_finite() && m2_hz2 >= 0.0).then(|| (m2_hz2 / m0).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form at the mean equals Φ(0) − Φ₂(0, 0; ρ) on every branch of Φ₂.
    #[test]
    fn theory_val_mean_rate_is_arccos() {
        for rho in [-0.9, -0.3, 0.0, 0.2, 0.6, 0.9, 0.95, 0.999] {
            let a = up_crossings_per_sample(0.0, rho);
            let b = mean_crossings_per_sample(rho);
            assert!((a - b).abs() < 1e-15, "ρ {rho}: {a} vs {b}");
        }
    }

    /// As Δt → 0 the sampled rate of a differentiable process tends to Rice: the
    /// damped-cosine autocovariance R(τ) = e^(−α|τ|)(cos βτ + (α/β) sin β|τ|) has
    /// −R''(0)/R(0) = α² + β², so N₀ = √(α² + β²)/(2π); per second the sampled rate at
    /// a = 1.5 approaches N₀·exp(−a²/2). The error is O(Δt) here (R'''(0⁺) ≠ 0: the
    /// derivative is itself not differentiable), so a tenth of the step gives a tenth of
    /// the error.
    #[test]
    fn theory_val_sampled_rate_tends_to_rice_for_differentiable_process() {
        let (al, be) = (0.7_f64, 2.3_f64);
        let r = |t: f64| (-al * t).exp() * ((be * t).cos() + al / be * (be * t).sin());
        let n0 = rice_n0_hz(1.0, (al * al + be * be) / (4.0 * PI * PI)).unwrap();
        let a = 1.5_f64;
        let rice = n0 * (-a * a / 2.0).exp();
        let err = |dt: f64| (up_crossings_per_sample(a, r(dt)) / dt / rice - 1.0).abs();
        let (e1, e2) = (err(0.01), err(0.001));
        assert!(e2 < 3e-4, "error at Δt = 0.001: {e2}");
        assert!((e1 / e2 - 10.0).abs() < 0.5, "error ratio {}", e1 / e2);
    }

    /// A non-differentiable process (Dryden u, R(τ) = e^(−|τ|/T)): 1 − ρ ≈ Δt/T, so the
    /// sampled rate per second grows as Δt^(−1/2) — a quarter of the step, twice the rate.
    #[test]
    fn theory_val_ou_rate_grows_as_inverse_sqrt_dt() {
        let t = 3.3;
        let rate = |dt: f64| mean_crossings_per_sample((-dt / t).exp()) / dt;
        let ratio = rate(0.0025) / rate(0.01);
        assert!((ratio - 2.0).abs() < 2e-3, "ratio {ratio}");
    }
}
