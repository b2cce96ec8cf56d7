//! Other tools' discrete Dryden generators, reproduced from their published equations
//! so the engine can show which of them give the Dryden spectrum (docs/generators.md).
//! Each is a recursion run once per sample time T (= noise_dt) outside the integrator,
//! like the exact discrete filter ([`super::dryden::Discrete2`]); the coefficients are
//! fixed at the design airspeed V (the trim).
//!
//! Every form is written in one state-space shape, one N(0, 1) draw η_k per axis and
//! sample:  x_{k+1} = Φ x_k + γ η_k,  g_k = c·x_k + d η_k  (x has two states; the
//! first-order forms leave the second at zero). The forms, in the engine's
//! MIL-F-8785C lengths L (MIL-HDBK-1797 lengths are L_v/2, L_w/2):
//!
//! - [`Form::Hdbk1797`] — MIL-HDBK-1797 (1997) first-order difference equations, as
//!   cited by Yeager, "Implementation and testing of turbulence models for the F18-HARV
//!   simulation", NASA CR-1998-206937, eqs. (30)–(32), used by JSBSim's `ttMilspec`
//!   (FGWinds.cpp; the Aerospace Blockset's "Dryden Wind Turbulence Model (Discrete)"
//!   block names the same MIL-HDBK-1797 finite difference equations, whose table was not
//!   legible in the copy read, docs/generators.md): u_{k+1} = (1 − VT/L_u) u_k + σ_u √(2VT/L_u) η_k and the same for v, w
//!   with the 1797 lengths L_v/2, L_w/2, i.e. (1 − 2VT/L_v) and σ_v √(4VT/L_v).
//!   First order on every axis: its v, w are not the second-order Dryden spectra.
//! - [`Form::JsbsimTustin`] — JSBSim's `ttTustin` (Yeager eqs. (18)–(20)): the
//!   continuous Dryden transfer functions under the bilinear transform
//!   s = C (1 − z⁻¹)/(1 + z⁻¹), prewarped at ω = V/L_u (C = ω / tan(ωT/2); JSBSim
//!   prewarps every axis at V/L_u), driven by η_k/√T (white noise of intensity 1
//!   sampled at T). Its output spectrum is the Dryden one with the frequency axis
//!   warped by tan: exact only at the prewarp frequency and at 0.
//! - [`Form::ForwardEuler`] — forward-Euler integration of the continuous filters of
//!   [`super::dryden`]: x_{k+1} = x_k + T (A x_k + B n_k), n_k ~ N(0, 1/T), i.e.
//!   Φ = I + T A, γ = √T B. For u this is the 1797 u equation exactly.

use super::dryden::{coeffs_u, coeffs_vw, Coeffs, DrydenParams};
use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

/// A published discrete form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// MIL-HDBK-1797 first-order difference equations.
    Hdbk1797,
    /// JSBSim's Tustin (bilinear, prewarped) form.
    JsbsimTustin,
    /// Forward-Euler integration of the continuous Dryden filters.
    ForwardEuler,
}

/// One axis' recursion: x_{k+1} = Φ x_k + γ η_k, g_k = c·x_k + d η_k, η_k ~ N(0, 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recursion {
    /// Transition matrix Φ.
    pub phi: Matrix2<f64>,
    /// Noise input γ.
    pub gamma: Vector2<f64>,
    /// Output row c.
    pub c: Vector2<f64>,
    /// Direct feedthrough d (the Tustin form's g_k depends on η_k).
    pub d: f64,
}

/// Bilinear-transform constant prewarped at ω: C = ω / tan(ωT/2) (Yeager eq. (19)).
fn tustin_c(omega: f64, t: f64) -> f64 {
    omega / (omega * t / 2.0).tan()
}

impl Recursion {
    /// First-order recursion y_{k+1} = p y_k + q η_k, g = y.
    fn first_order(p: f64, q: f64) -> Self {
        Recursion {
            phi: Matrix2::new(p, 0.0, 0.0, 0.0),
            gamma: Vector2::new(q, 0.0),
            c: Vector2::new(1.0, 0.0),
            d: 0.0,
        }
    }

    /// Form `form` of axis `axis` (0 = u, 1 = v, 2 = w) at airspeed `v`, sample time `t`.
    pub fn new(form: Form, p: &DrydenParams, axis: usize, v: f64, t: f64) -> Self {
        let (s, l) = (p.sigma()[axis], p.length()[axis]);
        match form {
            Form::Hdbk1797 => {
                // The 1797 length: L_u, and L_v/2, L_w/2 of 8785C (8785C and 1797 give
                // the same second-order spectra; the first-order forms use 1797's).
                let l97 = if axis == 0 { l } else { l / 2.0 };
                let r = v * t / l97;
                Self::first_order(1.0 - r, s * (2.0 * r).sqrt())
            }
            Form::ForwardEuler if axis == 0 => {
                let c = coeffs_u(s, l, v);
                let mut f = Self::first_order(1.0 - t * c.a0, t.sqrt());
                f.c = Vector2::new(c.b0, 0.0);
                f
            }
            Form::ForwardEuler => {
                let c: Coeffs = coeffs_vw(s, l, v);
                let a = Matrix2::new(0.0, 1.0, -c.a0, -c.a1);
                Recursion {
                    phi: Matrix2::identity() + a * t,
                    gamma: Vector2::new(0.0, t.sqrt()),
                    c: Vector2::new(c.b0, c.b1),
                    d: 0.0,
                }
            }
            Form::JsbsimTustin => Self::tustin(s, l, p.l_u_m, axis, v, t),
        }
    }

    /// The Tustin form (Yeager eqs. (18), (20)), in transposed direct form II.
    fn tustin(s: f64, l: f64, l_u: f64, axis: usize, v: f64, t: f64) -> Self {
        let cb = tustin_c(v / l_u, t);
        if axis == 0 {
            // H = σ√(2τ)/(1 + τ s), τ = L/V: g_k = p g_{k−1} + q (η_k + η_{k−1}) with
            // p = −(1 − Cτ)/(1 + Cτ), q = σ√(2τ/T)/(1 + Cτ). With x_k = g_k − q η_k:
            // x_{k+1} = p x_k + q(1 + p) η_k, g_k = x_k + q η_k.
            let tau = l / v;
            let p = -(1.0 - cb * tau) / (1.0 + cb * tau);
            let q = s * (2.0 * tau / t).sqrt() / (1.0 + cb * tau);
            let mut f = Self::first_order(p, q * (1.0 + p));
            f.d = q;
            return f;
        }
        // H = σ√(3ω)(s + ω/√3)/(s + ω)², ω = V/L: with s = C(1 − z⁻¹)/(1 + z⁻¹),
        // g_k = −a1 g_{k−1} − a2 g_{k−2} + b0 η_k + b1 η_{k−1} + b2 η_{k−2}.
        let w = v / l;
        let den = (w + cb).powi(2);
        let (a1, a2) = (2.0 * (w * w - cb * cb) / den, (w - cb).powi(2) / den);
        let k = s * (3.0 * w / t).sqrt() / den;
        let r3 = 3f64.sqrt();
        let (b0, b1, b2) = (k * (cb + w / r3), k * 2.0 * w / r3, k * (w / r3 - cb));
        // Transposed direct form II: g = x1 + b0 η; x1' = −a1 x1 + x2 + (b1 − a1 b0) η;
        // x2' = −a2 x1 + (b2 − a2 b0) η.
        Recursion {
            phi: Matrix2::new(-a1, 1.0, -a2, 0.0),
            gamma: Vector2::new(b1 - a1 * b0, b2 - a2 * b0),
            c: Vector2::new(1.0, 0.0),
            d: b0,
        }
    }

    /// Spectral radius of Φ below 1: the recursion has a stationary state.
    pub fn is_stable(&self) -> bool {
        let (tr, det) = (self.phi.trace(), self.phi.determinant());
        let disc = tr * tr - 4.0 * det;
        let rho = if disc >= 0.0 {
            (tr.abs() + disc.sqrt()) / 2.0
        } else {
            det.abs().sqrt()
        };
        rho < 1.0
    }

    /// Stationary covariance of x: P = Φ P Φᵀ + γ γᵀ, solved exactly through
    /// (I − Φ⊗Φ) vec P = vec(γγᵀ). `None` if the recursion is unstable.
    pub fn stationary(&self) -> Option<Matrix2<f64>> {
        if !self.is_stable() {
            return None;
        }
        let f = self.phi;
        let mut k = Matrix4::<f64>::identity();
        for (i, j, r, s) in itertools_product() {
            // Row (i, j) of vec P (column-major index i + 2j), column (r, s).
            k[(i + 2 * j, r + 2 * s)] -= f[(i, r)] * f[(j, s)];
        }
        let q = self.gamma * self.gamma.transpose();
        let rhs = Vector4::new(q[(0, 0)], q[(1, 0)], q[(0, 1)], q[(1, 1)]);
        let x = k.lu().solve(&rhs)?;
        let p = Matrix2::new(x[0], x[2], x[1], x[3]);
        Some((p + p.transpose()) * 0.5)
    }

    /// Stationary variance of the output g_k = c·x_k + d η_k.
    pub fn output_variance(&self) -> Option<f64> {
        self.stationary()
            .map(|p| (self.c.transpose() * p * self.c)[(0, 0)] + self.d * self.d)
    }
}

/// Every (i, j, r, s) in {0, 1}⁴.
fn itertools_product() -> impl Iterator<Item = (usize, usize, usize, usize)> {
    (0..16).map(|n| (n & 1, (n >> 1) & 1, (n >> 2) & 1, (n >> 3) & 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1797 u recursion is AR(1): variance q²/(1 − p²) in closed form.
    #[test]
    fn stationary_variance_of_ar1_is_closed_form() {
        let p = DrydenParams::OLOOP2;
        let r = Recursion::new(Form::Hdbk1797, &p, 0, 45.0, 0.05);
        let (a, b) = (
            1.0 - 45.0 * 0.05 / 150.0,
            (2.0 * 45.0 * 0.05 / 150.0f64).sqrt(),
        );
        let want = b * b / (1.0 - a * a);
        assert!((r.output_variance().unwrap() - want).abs() < 1e-12 * want);
    }

    /// The Tustin u form is ARMA(1,1) with θ = 1, g_k = p g_{k−1} + q(η_k + η_{k−1}):
    /// its variance is q²(1 + 2p + 1)/(1 − p²) = 2q²/(1 − p) in closed form; the
    /// Lyapunov solution with the feedthrough must give it. Defect tried: the
    /// feedthrough d² left out of the output variance — 0.961 against 0.981: FAIL.
    #[test]
    fn tustin_u_stationary_variance_is_the_arma11_closed_form() {
        let p = DrydenParams::OLOOP2;
        let (v, t) = (60.0, 0.1);
        let r = Recursion::new(Form::JsbsimTustin, &p, 0, v, t);
        let tau = 150.0 / v;
        let c = 1.0 / tau / (t / 2.0 / tau).tan();
        let (pp, q) = (
            -(1.0 - c * tau) / (1.0 + c * tau),
            (2.0 * tau / t).sqrt() / (1.0 + c * tau),
        );
        let want = 2.0 * q * q / (1.0 - pp);
        let got = r.output_variance().unwrap();
        assert!((got - want).abs() < 1e-12 * want, "{got} vs {want}");
    }

    /// Forward Euler of u is the 1797 u equation.
    #[test]
    fn forward_euler_u_is_the_1797_u_equation() {
        let p = DrydenParams::OLOOP2;
        let fe = Recursion::new(Form::ForwardEuler, &p, 0, 60.0, 0.1);
        let h = Recursion::new(Form::Hdbk1797, &p, 0, 60.0, 0.1);
        assert!((fe.phi[(0, 0)] - h.phi[(0, 0)]).abs() < 1e-15);
        assert!((fe.c[0] * fe.gamma[0] - h.gamma[0]).abs() < 1e-15);
    }

    /// Unstable settings are recognised (no stationary state).
    #[test]
    fn unstable_recursion_has_no_stationary_state() {
        let p = DrydenParams::OLOOP2;
        assert!(Recursion::new(Form::Hdbk1797, &p, 1, 60.0, 3.0)
            .stationary()
            .is_none());
        assert!(Recursion::new(Form::JsbsimTustin, &p, 2, 60.0, 0.1).is_stable());
    }
}
