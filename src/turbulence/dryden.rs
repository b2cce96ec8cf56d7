//! Dryden forming filters in FDC form (docs/design/model.md §7, docs/design/turbulence.md §1.3), driven by
//! unit-intensity white noise (E[w(t)w(t+τ)] = δ(τ)), MIL-F-8785C lengths.
//!
//! State coordinates are those of FDC's UDRYD2/VDRYD2/WDRYD2 (which for a fixed V are
//! the same filters as UDRYD1/VDRYD1/WDRYD1):
//! - u: x' = w − (V/L)x,  u_g = σ√(2V/L)·x,  u̇_g = σ√(2V/L)·x'
//!   ⇔ H_u = σ√(2L/V)/(1 + (L/V)s).
//! - v, w: x₁' = x₂, x₂' = w − a₀x₁ − a₁x₂,  g = b₀x₁ + b₁x₂,  ġ = b₀x₂ + b₁x₂'
//!   with a₀ = (V/L)², a₁ = 2V/L, b₀ = σ√(L/V)(V/L)², b₁ = σ√(3L/V)(V/L)
//!   ⇔ H = σ√(L/V)(1 + √3(L/V)s)/(1 + (L/V)s)².
//!
//! With these the output variance is exactly σ² (Lyapunov), at any V.

use crate::error::{Error, Result};
use nalgebra::{Matrix2, Matrix4, Vector2};

/// Feet to metres.
pub const FT_M: f64 = 0.3048;
/// Knots to m/s.
pub const KT_MPS: f64 = 1852.0 / 3600.0;

/// Which specification's scale-length convention the user's lengths follow.
///
/// MIL-HDBK-1797 halves the v and w lengths of MIL-F-8785C and changes the spectrum
/// formula so that the spectra are identical (docs/design/turbulence.md §1.1). Internally all
/// filters use 8785C lengths; 1797 lengths are converted (L_v, L_w × 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LengthConvention {
    /// MIL-F-8785C lengths (FDC's and the engine's internal convention).
    #[default]
    Mil8785c,
    /// MIL-HDBK-1797 lengths (L_v = L_u/2, L_w = h/2 at low altitude).
    Mil1797,
}

crate::names::named!(LengthConvention, "length_convention" { Mil8785c => "mil-f-8785c", Mil1797 => "mil-hdbk-1797" });

impl LengthConvention {
    /// Label used in outputs (its name, [`crate::names::Named`]).
    pub fn label(self) -> &'static str {
        crate::names::Named::name(self)
    }
}

/// Turbulence intensity class for the MIL-F-8785C presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// W20 = 15 kt; exceedance curve 3 (probability 10⁻²).
    Light,
    /// W20 = 30 kt; exceedance curve 4 (10⁻³).
    Moderate,
    /// W20 = 45 kt; exceedance curve 6 (10⁻⁵).
    Severe,
}

crate::names::named!(Severity, "severity" { Light => "light", Moderate => "moderate", Severe => "severe" });

impl Severity {
    /// Wind speed at 20 ft [m/s] (MIL-F-8785C §3.7.3).
    pub fn w20_mps(self) -> f64 {
        KT_MPS
            * match self {
                Severity::Light => 15.0,
                Severity::Moderate => 30.0,
                Severity::Severe => 45.0,
            }
    }
    fn poe_row(self) -> usize {
        match self {
            Severity::Light => 2,
            Severity::Moderate => 3,
            Severity::Severe => 5,
        }
    }
}

/// Dryden parameters, 8785C lengths, per body axis.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DrydenParams {
    /// σ_u [m/s].
    pub sigma_u_mps: f64,
    /// σ_v [m/s].
    pub sigma_v_mps: f64,
    /// σ_w [m/s].
    pub sigma_w_mps: f64,
    /// L_u \[m\] (8785C).
    pub l_u_m: f64,
    /// L_v \[m\] (8785C).
    pub l_v_m: f64,
    /// L_w \[m\] (8785C).
    pub l_w_m: f64,
}

impl DrydenParams {
    /// OLOOP2 / FDC Turbulence Group 1 defaults: L = 150 m, σ = 1 m/s on all axes.
    pub const OLOOP2: DrydenParams = DrydenParams {
        sigma_u_mps: 1.0,
        sigma_v_mps: 1.0,
        sigma_w_mps: 1.0,
        l_u_m: 150.0,
        l_v_m: 150.0,
        l_w_m: 150.0,
    };

    /// From user values in the given length convention; validated (σ ≥ 0, L > 0).
    pub fn new(sigma: [f64; 3], length_m: [f64; 3], convention: LengthConvention) -> Result<Self> {
        for (i, ax) in ["u", "v", "w"].iter().enumerate() {
            if !(sigma[i].is_finite() && sigma[i] >= 0.0) {
                return Err(Error::invalid(
                    format!("turbulence.sigma_{ax}"),
                    format!("must be >= 0 m/s, got {}", sigma[i]),
                ));
            }
            if !(length_m[i].is_finite() && length_m[i] > 0.0) {
                return Err(Error::invalid(
                    format!("turbulence.length_{ax}"),
                    format!("must be > 0 m, got {}", length_m[i]),
                ));
            }
        }
        let k = if convention == LengthConvention::Mil1797 {
            2.0
        } else {
            1.0
        };
        Ok(DrydenParams {
            sigma_u_mps: sigma[0],
            sigma_v_mps: sigma[1],
            sigma_w_mps: sigma[2],
            l_u_m: length_m[0],
            l_v_m: length_m[1] * k,
            l_w_m: length_m[2] * k,
        })
    }

    /// σ per axis.
    pub fn sigma(&self) -> [f64; 3] {
        [self.sigma_u_mps, self.sigma_v_mps, self.sigma_w_mps]
    }
    /// L per axis (8785C).
    pub fn length(&self) -> [f64; 3] {
        [self.l_u_m, self.l_v_m, self.l_w_m]
    }
    /// Lengths expressed in `convention` (for labelling outputs).
    pub fn length_in(&self, convention: LengthConvention) -> [f64; 3] {
        let k = if convention == LengthConvention::Mil1797 {
            0.5
        } else {
            1.0
        };
        [self.l_u_m, self.l_v_m * k, self.l_w_m * k]
    }

    /// MIL-F-8785C preset at altitude `h_m` above ground for `severity`.
    ///
    /// Below 1000 ft: L_w = h, L_u = L_v = h/(0.177 + 0.000823h)^1.2, σ_w = 0.1·W20,
    /// σ_u = σ_v = σ_w/(0.177 + 0.000823h)^0.4 (8785C Figs. 10, 11; h in ft, clipped at
    /// 10 ft). Above 2000 ft: L = 1750 ft, σ from the exceedance chart (8785C Fig. 7,
    /// as tabulated in JSBSim `FGWinds.cpp`). In between: linear interpolation of L
    /// and σ (JSBSim's rule).
    pub fn mil_8785c(h_m: f64, severity: Severity) -> Result<Self> {
        Self::mil_8785c_for(h_m, severity, super::Spectrum::Dryden)
    }

    /// MIL-F-8785C preset for `spectrum`: as [`DrydenParams::mil_8785c`], but above
    /// 2000 ft L = 2500 ft for von Kármán (1750 ft for Dryden; 8785C §3.7.2.3), and
    /// between 1000 and 2000 ft interpolated to that.
    pub fn mil_8785c_for(h_m: f64, severity: Severity, spectrum: super::Spectrum) -> Result<Self> {
        let l_high_ft = match spectrum {
            super::Spectrum::Dryden => 1750.0,
            super::Spectrum::VonKarman => 2500.0,
        };
        if !(h_m.is_finite() && h_m >= 0.0) {
            return Err(Error::invalid(
                "altitude",
                format!("must be >= 0 m for a turbulence preset, got {h_m}"),
            ));
        }
        let h = (h_m / FT_M).max(10.0);
        let w20 = severity.w20_mps();
        let (lu, lv, lw, su, sv, sw);
        if h <= 1000.0 {
            let d = 0.177 + 0.000823 * h;
            lu = h / d.powf(1.2);
            lv = lu;
            lw = h;
            sw = 0.1 * w20;
            su = sw / d.powf(0.4);
            sv = su;
        } else if h <= 2000.0 {
            let f = (h - 1000.0) / 1000.0;
            lu = 1000.0 + f * (l_high_ft - 1000.0);
            lv = lu;
            lw = lu;
            let s = 0.1 * w20 + f * (poe_sigma_fps(severity, h) * FT_M - 0.1 * w20);
            su = s;
            sv = s;
            sw = s;
        } else {
            lu = l_high_ft;
            lv = lu;
            lw = lu;
            let s = poe_sigma_fps(severity, h) * FT_M;
            su = s;
            sv = s;
            sw = s;
        }
        Ok(DrydenParams {
            sigma_u_mps: su,
            sigma_v_mps: sv,
            sigma_w_mps: sw,
            l_u_m: lu * FT_M,
            l_v_m: lv * FT_M,
            l_w_m: lw * FT_M,
        })
    }
}

/// MIL-F-8785C Fig. 7 probability-of-exceedance chart: σ [ft/s] by curve (rows 1–7) and
/// altitude [ft] (JSBSim `FGWinds.cpp` transcription).
const POE_ALT_FT: [f64; 12] = [
    500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0, 55000.0, 65000.0, 75000.0,
    80000.0,
];
const POE_SIGMA_FPS: [[f64; 12]; 7] = [
    [3.2, 2.2, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [4.2, 3.6, 3.3, 1.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
    [8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0],
    [
        11.8, 13.0, 16.0, 15.1, 11.6, 9.7, 8.1, 8.2, 7.9, 4.9, 3.2, 2.1,
    ],
    [
        15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1,
    ],
    [
        18.7, 21.5, 28.4, 30.2, 30.7, 31.0, 25.2, 23.1, 17.5, 10.7, 8.4, 7.2,
    ],
];

fn poe_sigma_fps(severity: Severity, h_ft: f64) -> f64 {
    let row = &POE_SIGMA_FPS[severity.poe_row()];
    if h_ft <= POE_ALT_FT[0] {
        return row[0];
    }
    for i in 1..POE_ALT_FT.len() {
        if h_ft <= POE_ALT_FT[i] {
            let f = (h_ft - POE_ALT_FT[i - 1]) / (POE_ALT_FT[i] - POE_ALT_FT[i - 1]);
            return row[i - 1] + f * (row[i] - row[i - 1]);
        }
    }
    row[11]
}

/// Coefficients of one axis' filter at airspeed V (see module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coeffs {
    /// u: a = V/L; v/w: a₀ = (V/L)².
    pub a0: f64,
    /// v/w: a₁ = 2V/L (unused for u).
    pub a1: f64,
    /// u: gain σ√(2V/L); v/w: b₀.
    pub b0: f64,
    /// v/w: b₁ (unused for u).
    pub b1: f64,
}

/// u-filter coefficients at V.
#[inline]
pub fn coeffs_u(sigma: f64, l: f64, v: f64) -> Coeffs {
    let a = v / l;
    Coeffs {
        a0: a,
        a1: 0.0,
        b0: sigma * (2.0 * a).sqrt(),
        b1: 0.0,
    }
}

/// v/w-filter coefficients at V.
#[inline]
pub fn coeffs_vw(sigma: f64, l: f64, v: f64) -> Coeffs {
    let r = v / l;
    let s = (l / v).sqrt();
    Coeffs {
        a0: r * r,
        a1: 2.0 * r,
        b0: sigma * s * r * r,
        b1: sigma * 3f64.sqrt() * s * r,
    }
}

/// Stationary state covariance: u: Var x = 1/(2a); v/w: diag(1/(2a₀a₁), 1/(2a₁)).
pub fn stationary_u(c: &Coeffs) -> f64 {
    1.0 / (2.0 * c.a0)
}

/// See [`stationary_u`].
pub fn stationary_vw(c: &Coeffs) -> [f64; 2] {
    [1.0 / (2.0 * c.a0 * c.a1), 1.0 / (2.0 * c.a1)]
}

/// Exact discretisation x_{k+1} = Φ x_k + w_k, w_k ~ N(0, Q_d), of one filter at step
/// `dt` (Van Loan, "Computing integrals involving the matrix exponential", IEEE TAC
/// 23(3), 1978): exp([[−A, BBᵀ], [0, Aᵀ]]·dt) = [[·, G], [0, Φᵀ]], Q_d = Φ G.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discrete2 {
    /// Transition matrix Φ (u uses the (0,0) element only).
    pub phi: Matrix2<f64>,
    /// Lower Cholesky factor of Q_d.
    pub chol_q: Matrix2<f64>,
    /// Output row: g = c·x.
    pub c: Vector2<f64>,
    /// Stationary covariance P∞ (for the initial state).
    pub p_inf: Matrix2<f64>,
    /// 1 for u, 2 for v/w.
    pub order: usize,
}

fn van_loan(a: Matrix2<f64>, dt: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let bbt = Matrix2::new(0.0, 0.0, 0.0, 1.0);
    let mut m = Matrix4::<f64>::zeros();
    m.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-a * dt));
    m.fixed_view_mut::<2, 2>(0, 2).copy_from(&(bbt * dt));
    m.fixed_view_mut::<2, 2>(2, 2)
        .copy_from(&(a.transpose() * dt));
    let e = m.exp();
    let g = e.fixed_view::<2, 2>(0, 2).into_owned();
    let phi = e.fixed_view::<2, 2>(2, 2).transpose();
    (phi, phi * g)
}

fn chol2(q: &Matrix2<f64>) -> Matrix2<f64> {
    let l11 = q[(0, 0)].max(0.0).sqrt();
    let l21 = if l11 > 0.0 { q[(1, 0)] / l11 } else { 0.0 };
    let l22 = (q[(1, 1)] - l21 * l21).max(0.0).sqrt();
    Matrix2::new(l11, 0.0, l21, l22)
}

impl Discrete2 {
    /// Discretise the u filter (closed form: Φ = e^(−a dt), Q = (1 − e^(−2a dt))/(2a)).
    pub fn u(c: &Coeffs, dt: f64) -> Self {
        let phi = (-c.a0 * dt).exp();
        let q = (1.0 - (-2.0 * c.a0 * dt).exp()) / (2.0 * c.a0);
        Discrete2 {
            phi: Matrix2::new(phi, 0.0, 0.0, 0.0),
            chol_q: Matrix2::new(q.sqrt(), 0.0, 0.0, 0.0),
            c: Vector2::new(c.b0, 0.0),
            p_inf: Matrix2::new(stationary_u(c), 0.0, 0.0, 0.0),
            order: 1,
        }
    }
    /// Discretise a v/w filter by Van Loan's method.
    pub fn vw(c: &Coeffs, dt: f64) -> Self {
        let a = Matrix2::new(0.0, 1.0, -c.a0, -c.a1);
        let (phi, q) = van_loan(a, dt);
        let q = (q + q.transpose()) * 0.5;
        let p = stationary_vw(c);
        Discrete2 {
            phi,
            chol_q: chol2(&q),
            c: Vector2::new(c.b0, c.b1),
            p_inf: Matrix2::new(p[0], 0.0, 0.0, p[1]),
            order: 2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/design/turbulence.md §1.2 worked example: h = 300 ft, W20 = 30 kt gives L_u = L_v = 256 m,
    /// L_w = 91.4 m, σ_w = 1.54 m/s, σ_u = σ_v = 2.18 m/s.
    #[test]
    fn mil_8785c_low_altitude_worked_example() {
        let p = DrydenParams::mil_8785c(300.0 * FT_M, Severity::Moderate).unwrap();
        assert!(
            (p.l_u_m - 256.0).abs() < 0.5 && (p.l_v_m - 256.0).abs() < 0.5,
            "{p:?}"
        );
        assert!((p.l_w_m - 91.44).abs() < 0.01);
        assert!((p.sigma_w_mps - 1.543).abs() < 0.001);
        assert!((p.sigma_u_mps - 2.18).abs() < 0.005 && p.sigma_v_mps == p.sigma_u_mps);
    }

    #[test]
    fn mil_8785c_high_altitude_and_continuity() {
        // 5000 ft, moderate: curve 4 between 3750 (10.6) and 7500 ft (10.1) ft/s.
        let p = DrydenParams::mil_8785c(5000.0 * FT_M, Severity::Moderate).unwrap();
        let want = (10.6 + (5000.0 - 3750.0) / 3750.0 * (10.1 - 10.6)) * FT_M;
        assert!((p.sigma_u_mps - want).abs() < 1e-12 && (p.l_w_m - 1750.0 * FT_M).abs() < 1e-9);
        // Lengths continuous at 1000 ft and 2000 ft.
        let a = DrydenParams::mil_8785c(999.999 * FT_M, Severity::Light).unwrap();
        let b = DrydenParams::mil_8785c(1000.001 * FT_M, Severity::Light).unwrap();
        assert!((a.l_u_m - b.l_u_m).abs() < 0.01 && (a.l_w_m - b.l_w_m).abs() < 0.01);
        let c = DrydenParams::mil_8785c(2000.0 * FT_M, Severity::Severe).unwrap();
        assert!((c.l_u_m - 1750.0 * FT_M).abs() < 1e-9);
    }

    #[test]
    fn bad_parameters_are_rejected_with_their_key() {
        let e = DrydenParams::new([1.0, -1.0, 1.0], [150.0; 3], LengthConvention::Mil8785c)
            .unwrap_err();
        assert!(e.to_string().contains("turbulence.sigma_v"), "{e}");
        let e = DrydenParams::new([1.0; 3], [150.0, 150.0, 0.0], LengthConvention::Mil8785c)
            .unwrap_err();
        assert!(e.to_string().contains("turbulence.length_w"), "{e}");
        let p =
            DrydenParams::new([1.0; 3], [150.0, 75.0, 75.0], LengthConvention::Mil1797).unwrap();
        assert_eq!(p.length(), [150.0; 3]);
    }

    /// Lyapunov: stationary output variance is σ² for both filter orders.
    #[test]
    fn stationary_output_variance_is_sigma_squared() {
        let cu = coeffs_u(1.3, 150.0, 45.0);
        assert!((cu.b0 * cu.b0 * stationary_u(&cu) - 1.69).abs() < 1e-12);
        let cv = coeffs_vw(1.3, 150.0, 45.0);
        let p = stationary_vw(&cv);
        assert!((cv.b0 * cv.b0 * p[0] + cv.b1 * cv.b1 * p[1] - 1.69).abs() < 1e-12);
    }

    /// Van Loan against the closed form of a first-order system embedded in the 2×2
    /// form, and P∞ invariant under the discrete map: P∞ = Φ P∞ Φᵀ + Q_d.
    #[test]
    fn van_loan_discretisation_is_exact() {
        let cv = coeffs_vw(1.0, 150.0, 45.0);
        let d = Discrete2::vw(&cv, 0.01);
        let q = d.chol_q * d.chol_q.transpose();
        let p2 = d.phi * d.p_inf * d.phi.transpose() + q;
        assert!(
            (p2 - d.p_inf).amax() < 1e-12 * d.p_inf.amax(),
            "{p2} vs {}",
            d.p_inf
        );
        // Φ for a double pole −r: e^(−r dt)[[1 + r dt, dt], [−r² dt, 1 − r dt]].
        let r: f64 = 45.0 / 150.0;
        let e = (-r * 0.01).exp();
        let want = Matrix2::new(1.0 + r * 0.01, 0.01, -r * r * 0.01, 1.0 - r * 0.01) * e;
        assert!((d.phi - want).amax() < 1e-15);
        let du = Discrete2::u(&coeffs_u(1.0, 150.0, 45.0), 0.01);
        let pu = du.phi[(0, 0)].powi(2) * du.p_inf[(0, 0)] + du.chol_q[(0, 0)].powi(2);
        assert!((pu - du.p_inf[(0, 0)]).abs() < 1e-12);
    }
}
