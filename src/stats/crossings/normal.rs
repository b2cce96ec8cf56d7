//! The standard normal CDF Φ and the standard bivariate normal CDF Φ₂ (Genz's
//! implementation of the Drezner–Wesolowsky method: A. Genz, "Numerical computation of
//! rectangular bivariate and trivariate normal and t probabilities", Statistics and
//! Computing 14 (2004) 251–260; Z. Drezner, G.O. Wesolowsky, J. Statist. Comput. Simul.
//! 35 (1990) 101–107). Double precision; tested against Owen's T values from scipy
//! (`scripts/make_bvn_golden.py`, `tests/data/bvn_golden.json`).

use std::f64::consts::PI;

/// erfc(x) for x ≥ 0: 1 − the positive-term series of erf below 2, Laplace's continued
/// fraction from 2 on (relative error < 1e-13 over the range the crossing theory uses).
fn erfc_nonneg(x: f64) -> f64 {
    if x < 2.0 {
        // erf(x) = (2/√π) e^(−x²) Σ_n (2x²)^n x / (1·3·…·(2n+1)): every term positive.
        let (mut term, mut sum) = (x, x);
        let two_x2 = 2.0 * x * x;
        let mut n = 0.0;
        while term > 1e-17 * sum {
            n += 1.0;
            term *= two_x2 / (2.0 * n + 1.0);
            sum += term;
        }
        1.0 - 2.0 / PI.sqrt() * (-x * x).exp() * sum
    } else {
        // erfc(x) = e^(−x²)/√π · 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + …)))).
        let mut t = x;
        for k in (1..=120).rev() {
            t = x + 0.5 * k as f64 / t;
        }
        (-x * x).exp() / PI.sqrt() / t
    }
}

/// Standard normal CDF Φ(z) (NaN for NaN).
pub fn normal_cdf(z: f64) -> f64 {
    if z.is_nan() {
        return f64::NAN;
    }
    if z == f64::INFINITY {
        return 1.0;
    }
    if z == f64::NEG_INFINITY {
        return 0.0;
    }
    let x = z.abs() / std::f64::consts::SQRT_2;
    let tail = 0.5 * erfc_nonneg(x);
    if z < 0.0 {
        tail
    } else {
        1.0 - tail
    }
}

/// Gauss–Legendre half-rules (abscissae < 0, weights) with 6, 12 and 20 points, as in
/// Genz's BVND.
#[allow(clippy::excessive_precision)]
const GL: [&[(f64, f64)]; 3] = [
    &[
        (-0.9324695142031522, 0.1713244923791705),
        (-0.6612093864662647, 0.3607615730481384),
        (-0.2386191860831970, 0.4679139345726904),
    ],
    &[
        (-0.9815606342467191, 0.4717533638651177e-01),
        (-0.9041172563704750, 0.1069393259953183),
        (-0.7699026741943050, 0.1600783285433464),
        (-0.5873179542866171, 0.2031674267230659),
        (-0.3678314989981802, 0.2334925365383547),
        (-0.1252334085114692, 0.2491470458134029),
    ],
    &[
        (-0.9931285991850949, 0.1761400713915212e-01),
        (-0.9639719272779138, 0.4060142980038694e-01),
        (-0.9122344282513259, 0.6267204833410906e-01),
        (-0.8391169718222188, 0.8327674157670475e-01),
        (-0.7463319064601508, 0.1019301198172404),
        (-0.6360536807265150, 0.1181945319615184),
        (-0.5108670019508271, 0.1316886384491766),
        (-0.3737060887154196, 0.1420961093183821),
        (-0.2277858511416451, 0.1491729864726037),
        (-0.7652652113349733e-01, 0.1527533871307259),
    ],
];

/// P(X > h, Y > k) for standard normals of correlation ρ (Genz's BVND).
pub fn bvn_upper(h: f64, k: f64, rho: f64) -> f64 {
    let two_pi = 2.0 * PI;
    let rule = if rho.abs() < 0.3 {
        GL[0]
    } else if rho.abs() < 0.75 {
        GL[1]
    } else {
        GL[2]
    };
    let phi = normal_cdf;
    if rho.abs() < 0.925 {
        // Drezner–Wesolowsky: integrate dΦ₂/dρ from 0 to ρ in the variable asin(ρ).
        let hs = (h * h + k * k) / 2.0;
        let hk = h * k;
        let asr = rho.asin();
        let mut bvn = 0.0;
        for &(x, w) in rule {
            for s in [x, -x] {
                let sn = (asr * (s + 1.0) / 2.0).sin();
                bvn += w * ((sn * hk - hs) / (1.0 - sn * sn)).exp();
            }
        }
        return bvn * asr / (2.0 * two_pi) + phi(-h) * phi(-k);
    }
    // |ρ| ≥ 0.925: integrate from ρ = ±1 with the singular part taken out.
    let (k, hk) = if rho < 0.0 { (-k, -h * k) } else { (k, h * k) };
    let mut bvn = 0.0;
    if rho.abs() < 1.0 {
        let as_ = (1.0 - rho) * (1.0 + rho);
        let mut a = as_.sqrt();
        let bs = (h - k) * (h - k);
        let c = (4.0 - hk) / 8.0;
        let d = (12.0 - hk) / 16.0;
        bvn = a
            * (-(bs / as_ + hk) / 2.0).exp()
            * (1.0 - c * (bs - as_) * (1.0 - d * bs / 5.0) / 3.0 + c * d * as_ * as_ / 5.0);
        if hk > -160.0 {
            let b = bs.sqrt();
            bvn -= (-hk / 2.0).exp()
                * two_pi.sqrt()
                * phi(-b / a)
                * b
                * (1.0 - c * bs * (1.0 - d * bs / 5.0) / 3.0);
        }
        a /= 2.0;
        for &(x, w) in rule {
            let xs = (a * (x + 1.0)).powi(2);
            let rs = (1.0 - xs).sqrt();
            bvn += a
                * w
                * ((-bs / (2.0 * xs) - hk / (1.0 + rs)).exp() / rs
                    - (-(bs / xs + hk) / 2.0).exp() * (1.0 + c * xs * (1.0 + d * xs)));
            let xs = as_ * (1.0 - x).powi(2) / 4.0;
            let rs = (1.0 - xs).sqrt();
            bvn += a
                * w
                * (-(bs / xs + hk) / 2.0).exp()
                * ((-hk * (1.0 - rs) / (2.0 * (1.0 + rs))).exp() / rs
                    - (1.0 + c * xs * (1.0 + d * xs)));
        }
        bvn = -bvn / two_pi;
    }
    if rho > 0.0 {
        bvn + phi(-h.max(k))
    } else {
        -bvn + (phi(-h) - phi(-k)).max(0.0)
    }
}

/// The standard bivariate normal CDF Φ₂(h, k; ρ) = P(X < h, Y < k), −1 ≤ ρ ≤ 1.
pub fn bvn_cdf(h: f64, k: f64, rho: f64) -> f64 {
    bvn_upper(-h, -k, rho)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Φ at a few points against scipy.special.ndtr (Cephes; scipy 1.17.1).
    #[test]
    fn scipy_val_normal_cdf() {
        for (z, p) in [
            (0.0, 0.5),
            (1.0, 0.841_344_746_068_543),
            (2.0, 0.977_249_868_051_821),
            (3.0, 0.998_650_101_968_370),
            (-4.0, 3.167_124_183_311_99e-5),
            (-6.0, 9.865_876_450_377e-10),
        ] {
            let got = normal_cdf(z);
            assert!(((got - p) / p).abs() < 1e-12, "Φ({z}) = {got}, table {p}");
        }
    }

    /// Φ₂(0, 0; ρ) = 1/4 + asin(ρ)/(2π) exactly (Sheppard 1899), on every branch.
    #[test]
    fn theory_val_bvn_orthant_sheppard() {
        for rho in [
            -0.999, -0.95, -0.6, -0.2, 0.0, 0.1, 0.5, 0.8, 0.93, 0.99, 0.9999,
        ] {
            let exact = 0.25 + f64::asin(rho) / (2.0 * PI);
            let got = bvn_cdf(0.0, 0.0, rho);
            assert!((got - exact).abs() < 1e-15, "ρ {rho}: {got} vs {exact}");
        }
    }

    /// Φ₂ against Owen's formula evaluated with scipy's Owen's T (490 points, every
    /// branch of the algorithm, ρ from −0.99 to 0.999) and the up-crossing probability
    /// per sample 2T(a, √((1 − ρ)/(1 + ρ))) (64 points): `tests/data/bvn_golden.json`,
    /// made by `tests/data/scripts/make_bvn_golden.py`. Tolerance: Genz (2004) reports
    /// about 1e-15 absolute for double precision; 5e-15 leaves room for Φ's own error.
    #[test]
    fn scipy_val_bvn_cdf_owens_t_golden() {
        let g: serde_json::Value =
            serde_json::from_str(include_str!("../../../tests/data/bvn_golden.json")).unwrap();
        let rows = g["cdf"].as_array().unwrap();
        assert_eq!(rows.len(), 490);
        for r in rows {
            let v: Vec<f64> = r
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            let got = bvn_cdf(v[0], v[1], v[2]);
            assert!(
                (got - v[3]).abs() < 5e-15,
                "Φ₂({}, {}; {}) = {got}, golden {}",
                v[0],
                v[1],
                v[2],
                v[3]
            );
        }
        for r in g["up_crossings_per_sample"].as_array().unwrap() {
            let v: Vec<f64> = r
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            let got = super::super::rates::up_crossings_per_sample(v[0], v[1]);
            let rel = ((got - v[2]) / v[2]).abs();
            assert!(
                rel < 1e-9,
                "rate(a {}, ρ {}) = {got}, golden {} (rel {rel:.1e})",
                v[0],
                v[1],
                v[2]
            );
        }
    }
}
