//! Distributions behind the acceptance rules: the standard normal and χ²/ν quantiles,
//! and the variance of a Gaussian process's sample mean square.

/// Standard normal quantile (Acklam's rational approximation, relative error < 1.2e-9).
#[allow(clippy::excessive_precision)] // coefficients as published by Acklam
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383577518672690e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let pl = 0.02425;
    if p < pl {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - pl {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -normal_quantile(1.0 - p)
    }
}

/// Quantile of χ²_ν/ν (Wilson–Hilferty; accurate to < 0.1 % for ν ≥ 30).
pub fn chi2_over_nu_quantile(p: f64, nu: f64) -> f64 {
    let z = normal_quantile(p);
    let c = 2.0 / (9.0 * nu);
    (1.0 - c + z * c.sqrt()).powi(3)
}

/// Variance of the mean square (1/N)Σx² of N samples of a zero-mean Gaussian process
/// with autocovariance r: (2/N²)[N r₀² + 2Σ_{k≥1}(N − k) r_k²] (docs/design/turbulence.md §3).
pub fn mean_square_variance(r: &[f64], n: usize) -> f64 {
    let nf = n as f64;
    let mut s = nf * r[0] * r[0];
    for (k, rk) in r.iter().enumerate().skip(1).take(n.saturating_sub(1)) {
        s += 2.0 * (nf - k as f64) * rk * rk;
    }
    2.0 * s / (nf * nf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles() {
        assert!((normal_quantile(0.995) - 2.5758293035489).abs() < 1e-8);
        assert!((normal_quantile(0.5)).abs() < 1e-12);
        // docs/design/turbulence.md §3: ν = 3052 → 99 % band [0.935, 1.067].
        assert!((chi2_over_nu_quantile(0.005, 3052.0) - 0.935).abs() < 0.001);
        assert!((chi2_over_nu_quantile(0.995, 3052.0) - 1.067).abs() < 0.001);
    }
}
