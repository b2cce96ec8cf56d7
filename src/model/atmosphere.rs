//! ISA troposphere with FDC's altitude-dependent gravity (FDC `Atmosph` block, MODEL.md §3).

/// Specific gas constant of air used by FDC [J/(kg K)].
pub const R_AIR: f64 = 287.053;
/// Sea-level standard gravity [m/s²].
pub const G0_MPS2: f64 = 9.80665;
/// Earth radius used by FDC's gravity model [m].
pub const R_EARTH_M: f64 = 6_371_020.0;
/// Temperature lapse rate [K/m].
pub const LAPSE_K_PER_M: f64 = 0.0065;
/// Sea-level temperature [K].
pub const T0_K: f64 = 288.15;
/// Sea-level pressure [Pa].
pub const P0_PA: f64 = 101_325.0;
/// λ·R as FDC writes it in the pressure exponent (0.0065 · 287.053).
pub const LAMBDA_R: f64 = 1.86584;

/// Air data at one altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Atmosphere {
    /// Temperature T [K].
    pub t_k: f64,
    /// Static pressure ps [Pa].
    pub ps_pa: f64,
    /// Density ρ [kg/m³].
    pub rho_kgm3: f64,
    /// Speed of sound a [m/s].
    pub a_mps: f64,
    /// Gravity g(H) [m/s²].
    pub g_mps2: f64,
    /// Dynamic viscosity μ [kg/(m s)] (Sutherland).
    pub mu_pas: f64,
}

/// Gravity g(H) = g0·(R/(R+H))² (FDC `Atmosph`).
#[inline]
pub fn gravity(h_m: f64) -> f64 {
    let k = R_EARTH_M / (R_EARTH_M + h_m);
    G0_MPS2 * k * k
}

/// Density and gravity only — the part the equations of motion need.
#[inline]
pub fn density_gravity(h_m: f64) -> (f64, f64) {
    density_gravity_t(h_m)
}

/// [`density_gravity`] for `f64` or lanes of it.
#[inline(always)]
pub fn density_gravity_t<T: super::real::Real>(h_m: T) -> (T, T) {
    let t = T::splat(T0_K) - h_m * LAPSE_K_PER_M;
    let k = T::splat(R_EARTH_M) / (h_m + R_EARTH_M);
    let g = T::splat(G0_MPS2) * k * k;
    // FDC uses the local g(H) in the exponent (MODEL.md §3); the FDC data discriminate this.
    // ρ = ps/(R t) = ρ_ref·x^(e−1), x = t/T0, e = g/(λR), evaluated as exp((e−1)·ln x):
    // |(e−1)·ln x| < 0.2 in the troposphere below 4 km, so the result is within a few
    // ulp of the powf form at a third of its cost and without its division (glibc pow
    // was 8 % of a run).
    const RHO_REF: f64 = P0_PA / (R_AIR * T0_K);
    const INV_LAMBDA_R: f64 = 1.0 / LAMBDA_R;
    const INV_T0: f64 = 1.0 / T0_K;
    let rho = T::splat(RHO_REF) * ((g * INV_LAMBDA_R - 1.0) * (t * INV_T0).ln()).exp();
    (rho, g)
}

/// Full ISA state at altitude `h_m` (valid in the troposphere, H < 11 km).
pub fn atmosphere(h_m: f64) -> Atmosphere {
    let t = T0_K - LAPSE_K_PER_M * h_m;
    let g = gravity(h_m);
    let ps = P0_PA * (t / T0_K).powf(g / LAMBDA_R);
    Atmosphere {
        t_k: t,
        ps_pa: ps,
        rho_kgm3: ps / (R_AIR * t),
        a_mps: (401.8743 * t).sqrt(),
        g_mps2: g,
        mu_pas: 1.458e-6 * t.powf(1.5) / (t + 110.4),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MODEL.md §3 densities: ρ(609.6)=1.154913, ρ(1828.8)=1.024058, ρ(2000)=1.006642.
    #[test]
    fn model_md_densities() {
        for (h, rho) in [(609.6, 1.154913), (1828.8, 1.024058), (2000.0, 1.006642)] {
            let a = atmosphere(h);
            assert!((a.rho_kgm3 - rho).abs() < 5e-7, "h={h}: {}", a.rho_kgm3);
        }
        assert!((atmosphere(0.0).rho_kgm3 - 1.2250).abs() < 1e-4);
    }
}

#[cfg(test)]
mod pow_tests {
    use super::*;

    /// The exp·ln form of the density equals the powf form to a few ulp over the
    /// model's altitude range (0 … 4 km).
    #[test]
    fn density_exp_ln_equals_powf() {
        let mut worst = 0.0f64;
        for i in 0..=4000 {
            let h = i as f64;
            let (rho, _) = density_gravity(h);
            let want = atmosphere(h).rho_kgm3;
            worst = worst.max((rho / want - 1.0).abs());
        }
        assert!(worst < 8.0 * f64::EPSILON, "{worst:e}");
    }
}
