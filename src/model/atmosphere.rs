//! ISA troposphere with FDC's altitude-dependent gravity (FDC `Atmosph` block, docs/design/model.md §3).

/// Specific gas constant of air used by FDC [J/(kg K)].
pub const R_AIR: f64 = 287.053;
/// Sea-level standard gravity [m/s²].
pub const G0_MPS2: f64 = 9.80665;
/// Earth radius used by FDC's gravity model \[m\].
pub const R_EARTH_M: f64 = 6_371_020.0;
/// Temperature lapse rate [K/m].
pub const LAPSE_K_PER_M: f64 = 0.0065;
/// Sea-level temperature \[K\].
pub const T0_K: f64 = 288.15;
/// Sea-level pressure \[Pa\].
pub const P0_PA: f64 = 101_325.0;
/// λ·R as FDC writes it in the pressure exponent (0.0065 · 287.053).
pub const LAMBDA_R: f64 = 1.86584;

/// Air data at one altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Atmosphere {
    /// Temperature T \[K\].
    pub t_k: f64,
    /// Static pressure ps \[Pa\].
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
///
/// g(H) as [`gravity`]; ρ(H) from [`DensityTable`] (1.7 ulp of the exact formula at
/// worst, see there), lane i equal to the `f64` result of lane i's H bit for bit.
#[inline(always)]
pub fn density_gravity_t<T: crate::numerics::Real>(h_m: T) -> (T, T) {
    let k = T::splat(R_EARTH_M) / (h_m + R_EARTH_M);
    let g = T::splat(G0_MPS2) * k * k;
    (DENSITY_TABLE.density(h_m), g)
}

/// ρ(H) by FDC's formula, ρ = ps/(R t) = ρ_ref·x^(e−1), x = t/T0, e = g(H)/(λR), with
/// the local g(H) in the exponent (docs/design/model.md §3; the FDC data discriminate this),
/// evaluated as exp((e−1)·ln x) with the fdlibm functions of [`crate::numerics::trig`]: within a
/// few ulp of the `powf` form (|(e−1)·ln x| < 1.3 in the troposphere).
pub fn density_exact(h_m: f64) -> f64 {
    let t = T0_K - h_m * LAPSE_K_PER_M;
    let g = gravity(h_m);
    RHO_REF
        * crate::numerics::trig::exp(
            (g * INV_LAMBDA_R - 1.0) * crate::numerics::trig::ln(t * INV_T0),
        )
}

const RHO_REF: f64 = P0_PA / (R_AIR * T0_K);
const INV_LAMBDA_R: f64 = 1.0 / LAMBDA_R;
const INV_T0: f64 = 1.0 / T0_K;

/// ρ at a node H (an integer number of metres), in double-double arithmetic up to
/// the fdlibm exp and ln of the leading parts: t = T0 − λH, x = t/T0, e = g0·k²/(λR)
/// with k = R_E/(R_E + H), y = (e − 1)·ln x, ρ = ρ_ref·eʸ, every product and quotient
/// with its rounding error carried (Dekker). Left: exp's < 1 ulp, ln x's < 1 ulp times
/// (e − 1)·|ln x| ≤ 1.3, and the final rounding — where the plain formula also rounds x
/// and e, whose errors (e − 1) multiplies: up to 6.5·2⁻⁵²·ρ against a 40-digit
/// evaluation (mpmath), where the table built on these nodes stays within 1.7·2⁻⁵²·ρ.
fn node_density(h_m: f64) -> f64 {
    use dd::Dd;
    let t = Dd::from(T0_K).add(Dd::prod(-LAPSE_K_PER_M, h_m));
    let x = t.div(Dd::from(T0_K));
    let ln_x = Dd::sum(crate::numerics::trig::ln(x.hi), x.lo / x.hi);
    let k = Dd::from(R_EARTH_M).div(Dd::from(R_EARTH_M + h_m));
    let e = Dd::from(G0_MPS2).mul(k.mul(k)).div(Dd::from(LAMBDA_R));
    let y = e.add(Dd::from(-1.0)).mul(ln_x);
    let ey = crate::numerics::trig::exp(y.hi);
    let ey = Dd::sum(ey, ey * y.lo);
    let rho_ref = Dd::from(P0_PA).div(Dd::prod(R_AIR, T0_K));
    rho_ref.mul(ey).hi
}

/// Double-double arithmetic (Dekker 1971; no FMA, so the same bits everywhere) for the
/// density table's nodes.
mod dd {
    /// hi + lo, |lo| ≤ ½ ulp(hi).
    #[derive(Debug, Clone, Copy)]
    pub struct Dd {
        pub hi: f64,
        pub lo: f64,
    }

    impl From<f64> for Dd {
        fn from(hi: f64) -> Dd {
            Dd { hi, lo: 0.0 }
        }
    }

    fn split(a: f64) -> (f64, f64) {
        let c = 134_217_729.0 * a;
        let hi = c - (c - a);
        (hi, a - hi)
    }

    fn fast_two_sum(a: f64, b: f64) -> Dd {
        let hi = a + b;
        Dd {
            hi,
            lo: b - (hi - a),
        }
    }

    impl Dd {
        /// a + b exactly (Knuth's two-sum).
        pub fn sum(a: f64, b: f64) -> Dd {
            let hi = a + b;
            let bb = hi - a;
            Dd {
                hi,
                lo: (a - (hi - bb)) + (b - bb),
            }
        }
        /// a·b exactly (Dekker's two-product).
        pub fn prod(a: f64, b: f64) -> Dd {
            let p = a * b;
            let ((ah, al), (bh, bl)) = (split(a), split(b));
            Dd {
                hi: p,
                lo: ((ah * bh - p) + ah * bl + al * bh) + al * bl,
            }
        }
        /// self + o.
        pub fn add(self, o: Dd) -> Dd {
            let s = Dd::sum(self.hi, o.hi);
            fast_two_sum(s.hi, s.lo + self.lo + o.lo)
        }
        /// self·o.
        pub fn mul(self, o: Dd) -> Dd {
            let p = Dd::prod(self.hi, o.hi);
            fast_two_sum(p.hi, p.lo + self.hi * o.lo + self.lo * o.hi)
        }
        /// self/o.
        pub fn div(self, o: Dd) -> Dd {
            let q1 = self.hi / o.hi;
            let r = self.add(o.mul(Dd::from(-q1)));
            fast_two_sum(q1, r.hi / o.hi)
        }
    }
}

/// ρ(H) on a grid of nodes H_i every [`DensityTable::SPACING_M`] from −2 km to 12 km:
/// ρ(H_i + δ) = ρ_i + δ·(d1 + d2 δ + … + d5 δ⁴) for |δ| ≤ 64 m, with ρ_i the node's
/// density in double-double arithmetic (`node_density`) and d_n = ρ_i·ψ_n, ψ_n the
/// Taylor coefficients of ψ(δ) = ρ(H_i + δ)/ρ_i − 1 from the exact series of the
/// formula (see [`DensityTable::new`]).
///
/// Why: the equations of motion evaluate ρ in every call, and exp(·ln ·) put two
/// polynomial chains and two divisions (≈ 150 cycles) on the path ρ → q̄ → forces; the
/// polynomial in δ is a few multiplications deep. Accuracy: |ψ| < 6.4·10⁻³, so the
/// coefficients' own round-off (~10⁻¹⁶ relative) is < 10⁻¹⁸ of ρ, and the first term
/// left out, ψ_6 δ⁶, is < 10⁻²⁰: the result is ρ_i plus a correction, rounded once —
/// within 1.7·2⁻⁵²·ρ of FDC's formula evaluated to 40 digits, where the plain
/// [`density_exact`] is up to 6.5·2⁻⁵²·ρ off (tests `density_table_against_forty_digits`,
/// `density_table_equals_exact`).
/// Built once per process from plain IEEE arithmetic and the fdlibm functions, so the
/// same bits on every machine. Outside the grid [`DensityTable::density`] gives
/// [`density_exact`] itself.
#[derive(Debug)]
pub struct DensityTable {
    nodes: Vec<Node>,
}

/// One node: ρ_i, d1 … d5, H_i and a pad, in one 64-byte cache line.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Node([f64; 8]);

/// The process's [`DensityTable`], built on first use.
pub static DENSITY_TABLE: std::sync::LazyLock<DensityTable> =
    std::sync::LazyLock::new(DensityTable::new);

impl DensityTable {
    /// Distance between nodes \[m\].
    pub const SPACING_M: f64 = 128.0;
    /// Lowest node \[m\].
    pub const H_MIN_M: f64 = -2048.0;
    /// Number of nodes (up to 12 160 m).
    pub const NODES: usize = 112;
    /// Degree of the polynomial in δ.
    const DEGREE: usize = 5;

    /// Builds the table: at each node, the Taylor series of ψ(δ) = ρ(H_i+δ)/ρ_i − 1 from
    /// ln ρ = ln ρ_ref + (e(H) − 1)·ln x(H) with
    /// ln x(H_i+δ) = ln x_i + ln(1 − aδ), a = λ/t_i, and
    /// e(H_i+δ) = e_i·(1 + bδ)⁻², b = 1/(R_E + H_i),
    /// so φ(δ) = ln ρ(H_i+δ) − ln ρ_i = e_i((1+bδ)⁻² − 1)·ln x_i + (e(δ) − 1)·ln(1 − aδ),
    /// and ψ = exp(φ) − 1 by the recurrence n E_n = Σ k φ_k E_(n−k).
    pub fn new() -> DensityTable {
        const N: usize = DensityTable::DEGREE + 1;
        let nodes = (0..Self::NODES)
            .map(|i| {
                let h = Self::H_MIN_M + i as f64 * Self::SPACING_M;
                let t = T0_K - h * LAPSE_K_PER_M;
                let ln_x = crate::numerics::trig::ln(t * INV_T0);
                let e_i = gravity(h) * INV_LAMBDA_R;
                let a = LAPSE_K_PER_M / t;
                let b = 1.0 / (R_EARTH_M + h);
                // ln(1 − aδ) = −Σ (aδ)ⁿ/n; e(δ) = e_i Σ (n+1)(−bδ)ⁿ.
                let mut ell = [0.0; N];
                let mut e = [0.0; N];
                let (mut an, mut bn) = (1.0, 1.0);
                for n in 0..N {
                    if n > 0 {
                        ell[n] = -an / n as f64;
                    }
                    e[n] = e_i * (n + 1) as f64 * bn;
                    an *= a;
                    bn *= -b;
                }
                // φ = (e − e_i)·ln x_i + (e − 1)·ℓ (truncated product).
                let mut phi = [0.0; N];
                for n in 1..N {
                    let em1 = |k: usize| if k == 0 { e[0] - 1.0 } else { e[k] };
                    phi[n] = e[n] * ln_x + (1..=n).map(|k| em1(n - k) * ell[k]).sum::<f64>();
                }
                let mut ex = [0.0; N];
                ex[0] = 1.0;
                for n in 1..N {
                    ex[n] = (1..=n).map(|k| k as f64 * phi[k] * ex[n - k]).sum::<f64>() / n as f64;
                }
                let r0 = node_density(h);
                let d = |n: usize| r0 * ex[n];
                Node([r0, d(1), d(2), d(3), d(4), d(5), h, 0.0])
            })
            .collect();
        DensityTable { nodes }
    }

    /// ρ at altitude `h_m` (each lane's): the polynomial of the nearest node in δ =
    /// H − H_i; off the grid (or H not a number), [`density_exact`].
    #[inline(always)]
    pub fn density<T: crate::numerics::Real>(&self, h_m: T) -> T {
        let fi = Self::position(h_m);
        if fi.all_lanes(Self::on_grid) {
            self.polynomial(h_m, fi)
        } else {
            h_m.map_lanes(|h| self.density_mixed(h))
        }
    }

    /// (H − H_min)/spacing + ½: the nearest node's index plus a fraction.
    #[inline(always)]
    fn position<T: crate::numerics::Real>(h_m: T) -> T {
        (h_m - Self::H_MIN_M) * (1.0 / Self::SPACING_M) + 0.5
    }

    #[inline(always)]
    fn on_grid(fi: f64) -> bool {
        fi >= 0.0 && fi < Self::NODES as f64
    }

    #[inline(always)]
    fn polynomial<T: crate::numerics::Real>(&self, h_m: T, fi: T) -> T {
        let [r0, d1, d2, d3, d4, d5, h_i, _] = fi.gather(|v| &self.nodes[v as usize].0);
        let dh = h_m - h_i;
        let dh2 = dh * dh;
        r0 + dh * ((d1 + d2 * dh) + dh2 * ((d3 + d4 * dh) + dh2 * d5))
    }

    /// One lane of a batch of which some lane is off the grid.
    #[cold]
    #[inline(never)]
    fn density_mixed(&self, h_m: f64) -> f64 {
        let fi = Self::position(h_m);
        if Self::on_grid(fi) {
            self.polynomial(h_m, fi)
        } else {
            density_exact(h_m)
        }
    }
}

impl Default for DensityTable {
    fn default() -> Self {
        Self::new()
    }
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

    /// docs/design/model.md §3 densities: ρ(609.6)=1.154913, ρ(1828.8)=1.024058, ρ(2000)=1.006642.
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
    /// troposphere and below sea level (−2 … 11 km).
    #[test]
    fn density_exp_ln_equals_powf() {
        let mut worst = 0.0f64;
        for i in -2000..=11000 {
            let h = i as f64;
            let want = atmosphere(h).rho_kgm3;
            worst = worst.max((density_exact(h) / want - 1.0).abs());
        }
        assert!(worst < 8.0 * f64::EPSILON, "{worst:e}");
    }

    /// ρ(H) of the equations of motion (the table) against FDC's formula evaluated with
    /// 40 significant digits (mpmath 1.3.0, the decimal constants of this module; the
    /// values rounded to the nearest double: tests/data/scripts/make_density_forty_digits.py). Bound, in ulp of ρ: exp's < 1, ln x's < 1
    /// times (e − 1)·|ln x| ≤ 1.3, the node's and the correction's final roundings ½
    /// each, the pinned value's rounding ½ — 3.8. (The plain formula, whose rounded x
    /// and e are multiplied by e − 1, is up to 6.5 ulp off.)
    #[test]
    fn density_table_against_forty_digits() {
        let truth: [(f64, f64); 28] = [
            (-2000.0, 1.4782915094437385),
            (-1111.25, 1.361182805533745),
            (-64.0, 1.2325439975092922),
            (0.0, 1.2249994633486807),
            (0.5, 1.22494066258283),
            (37.0, 1.2206540967816788),
            (127.999, 1.210017647864621),
            (300.0, 1.1901090604406535),
            (609.6, 1.1549126883614995),
            (640.0, 1.151500598845435),
            (704.0, 1.1443427194049198),
            (1000.0, 1.1116835743994353),
            (1828.8, 1.0240576412059104),
            (2000.0, 1.0066424292231935),
            (2432.75, 0.9636399725694111),
            (3000.0, 0.9094359468567831),
            (3333.3, 0.8787039327206274),
            (4000.0, 0.8196388766720619),
            (4500.0, 0.7773899725573417),
            (5003.0, 0.7366022758740669),
            (6400.0, 0.6319287842401605),
            (7777.7, 0.5403119419336384),
            (8000.0, 0.5265445765328836),
            (9100.5, 0.4623158026751723),
            (10000.0, 0.4144451759139354),
            (11000.0, 0.36580009022101356),
            (12000.0, 0.3216664867267564),
            (12200.0, 0.3133542769766977),
        ];
        for (h, want) in truth {
            let (rho, _) = density_gravity(h);
            let ulp = f64::EPSILON * 2f64.powi(want.log2().floor() as i32);
            assert!((rho - want).abs() <= 3.8 * ulp, "H = {h}: {rho} vs {want}");
        }
    }

    /// The table against the plain formula on a fine grid over the whole table (−2.1 …
    /// 12.2 km, every 7 mm), node boundaries included: within the plain formula's own
    /// error plus the table's (6.5 + 1.7 ulp against the 40-digit values); off the grid
    /// the plain formula itself.
    #[test]
    fn density_table_equals_exact() {
        let n = 2_000_000;
        for k in 0..=n {
            let h = -2100.0 + 14300.0 * k as f64 / n as f64;
            let (rho, _) = density_gravity(h);
            let ex = density_exact(h);
            assert!(
                (rho - ex).abs() <= 8.2 * f64::EPSILON * ex,
                "H = {h}: {rho} vs {ex}"
            );
        }
        for h in [-2113.0, 12224.5, 15_000.0, -1e5] {
            assert_eq!(density_gravity(h).0, density_exact(h), "H = {h}");
        }
        assert!(density_gravity(f64::NAN).0.is_nan());
    }

    /// Lanes look the table up per lane: each lane equals the scalar ρ bit for bit, a
    /// lane off the grid included.
    #[test]
    fn density_lanes_equal_scalar() {
        use crate::numerics::F64x4;
        let h = [609.6, -2500.0, 3000.25, 12_223.9];
        let (rho, g) = density_gravity_t(F64x4(h));
        for i in 0..4 {
            let (r, gi) = density_gravity(h[i]);
            assert_eq!(rho.0[i].to_bits(), r.to_bits());
            assert_eq!(g.0[i].to_bits(), gi.to_bits());
        }
    }
}
