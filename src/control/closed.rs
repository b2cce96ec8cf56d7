//! The closed loop linearised at the trim: the aircraft's Δẋ = A Δx + B Δu, the
//! controller and the actuators' lags as one system ξ̇ = A_cl ξ + B_r r + B_w w over
//! ξ = [Δx (12), xc (n)] (the limits left out: the linear theory of the loop); its
//! eigenvalues and the stability verdict; the loop broken at one input and its
//! frequency response; gain and phase margins.

use super::law::Law;
use super::spec::Feedback;
use crate::error::{ControllerFault, Error, Result};
use crate::linearize::LinearModel;
use crate::model::state::ix;
use nalgebra::{Complex, DMatrix, DVector};

/// Largest real part \[1/s\] an eigenvalue may have and still count as stable: the
/// accuracy of eigenvalues of a Jacobian made by central differences (≈ 1e-8 relative
/// to the entries of A, which are O(1–10) 1/s; an amplitude doubling in more than a
/// week of flight is no instability of the loop).
pub const STABLE_RE_MAX: f64 = 1e-6;

/// The closed loop as a linear system.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoop {
    /// A_cl over ξ = [Δx, xc] (12 + n).
    pub a: DMatrix<f64>,
    /// Reference inputs (one column per measured channel; zero for `measurement`).
    pub b_ref: DMatrix<f64>,
    /// Wind inputs uw vw ww u̇w v̇w ẇw (B's columns 6..12 in the Δx rows).
    pub b_wind: DMatrix<f64>,
    /// Applied Δu of each driven input as rows over ξ (G) and over r (H).
    pub g: DMatrix<f64>,
    /// H.
    pub h: DMatrix<f64>,
    /// The driven inputs (FDC indices), in the order of the rows of G.
    pub inputs: Vec<usize>,
}

impl ClosedLoop {
    /// The closed loop of `law` around the aircraft's linear model `lin`.
    pub fn new(lin: &LinearModel, law: &Law) -> ClosedLoop {
        let (n, nl, m, k) = (law.n, law.n_loop, law.measured.len(), law.inputs.len());
        let nx = 12 + n;
        // e = F ξ + R r.
        let mut f = DMatrix::zeros(m, nx);
        let mut r = DMatrix::zeros(m, m);
        for (i, (s, fb, _)) in law.measured.iter().enumerate() {
            match fb {
                Feedback::Error => {
                    f[(i, *s)] = -1.0;
                    r[(i, i)] = 1.0;
                }
                Feedback::Measurement => f[(i, *s)] = 1.0,
            }
        }
        // uc = Cx ξ + D e, Cx = [0, C, 0].
        let mut cx = DMatrix::zeros(k, nx);
        cx.view_mut((0, 12), (k, nl)).copy_from(&law.c);
        let uc_xi = &cx + &law.d * &f;
        let uc_r = &law.d * &r;
        let mut a = DMatrix::zeros(nx, nx);
        let mut b_ref = DMatrix::zeros(nx, m);
        let (mut g, mut h) = (DMatrix::zeros(k, nx), DMatrix::zeros(k, m));
        for kk in 0..k {
            match law.actuators[kk].lag {
                Some((tau, s)) => {
                    g[(kk, 12 + s)] = 1.0;
                    // δ̇ = (uc − δ)/τ
                    for j in 0..nx {
                        a[(12 + s, j)] = uc_xi[(kk, j)] / tau;
                    }
                    a[(12 + s, 12 + s)] -= 1.0 / tau;
                    for j in 0..m {
                        b_ref[(12 + s, j)] = uc_r[(kk, j)] / tau;
                    }
                }
                None => {
                    g.row_mut(kk).copy_from(&uc_xi.row(kk));
                    h.row_mut(kk).copy_from(&uc_r.row(kk));
                }
            }
        }
        // Δẋ = A Δx + B_u (G ξ + H r)
        let b_u = DMatrix::from_fn(12, k, |i, j| lin.b[(i, law.inputs[j])]);
        a.view_mut((0, 0), (12, 12))
            .copy_from(&DMatrix::from_fn(12, 12, |i, j| lin.a[(i, j)]));
        let bg = &b_u * &g;
        let bh = &b_u * &h;
        for i in 0..12 {
            for j in 0..nx {
                a[(i, j)] += bg[(i, j)];
            }
            for j in 0..m {
                b_ref[(i, j)] += bh[(i, j)];
            }
        }
        // ẋc (loop states) = A_c xc + B_c (F ξ + R r)
        let bf = &law.b * &f;
        let br = &law.b * &r;
        for i in 0..nl {
            for j in 0..nx {
                a[(12 + i, j)] += bf[(i, j)];
            }
            for j in 0..nl {
                a[(12 + i, 12 + j)] += law.a[(i, j)];
            }
            for j in 0..m {
                b_ref[(12 + i, j)] += br[(i, j)];
            }
        }
        let b_wind = DMatrix::from_fn(nx, 6, |i, j| if i < 12 { lin.b[(i, 6 + j)] } else { 0.0 });
        ClosedLoop {
            a,
            b_ref,
            b_wind,
            g,
            h,
            inputs: law.inputs.clone(),
        }
    }

    /// Eigenvalues of A_cl, sorted by real part (then imaginary part).
    pub fn eigenvalues(&self) -> Vec<Complex<f64>> {
        sorted(self.a.complex_eigenvalues().iter().copied().collect())
    }

    /// The states the stability verdict looks at: all but the positions xe, ye, and
    /// ψ and H unless the law measures them (neutral integrators of the kinematics
    /// that nothing feeds back: their eigenvalues are zero, or for H the ≈ 2e-4 1/s of
    /// the density gradient, in the open and in such a closed loop alike).
    pub fn judged_states(&self, law: &Law) -> Vec<usize> {
        let measured = |s: usize| law.measured.iter().any(|(m, _, _)| *m == s);
        (0..self.a.nrows())
            .filter(|&i| match i {
                ix::XE | ix::YE => measured(i),
                ix::PSI | ix::H => measured(i),
                _ => true,
            })
            .collect()
    }

    /// The rightmost eigenvalue over the judged states ([`ClosedLoop::judged_states`]).
    pub fn rightmost(&self, law: &Law) -> Complex<f64> {
        let keep = self.judged_states(law);
        let a = DMatrix::from_fn(keep.len(), keep.len(), |i, j| self.a[(keep[i], keep[j])]);
        let e = sorted(a.complex_eigenvalues().iter().copied().collect());
        *e.last().expect("at least the aircraft's states")
    }

    /// Refuse a loop whose rightmost eigenvalue has a real part above
    /// [`STABLE_RE_MAX`].
    pub fn check_stable(&self, law: &Law) -> Result<()> {
        let l = self.rightmost(law);
        if l.re > STABLE_RE_MAX {
            return Err(Error::Controller {
                loop_name: law.name.clone(),
                fault: ControllerFault::Unstable {
                    re_per_s: l.re,
                    im_radps: l.im.abs(),
                },
            });
        }
        Ok(())
    }

    /// The loop broken at the driven input `input` (FDC index): L(jω) at each of
    /// `omega_radps`, with the other loops closed. The plant sees an injected Δu and the
    /// law's applied output for that input is read; L = −(output/injection), so that
    /// 1 + L = 0 is the closed loop's characteristic equation.
    pub fn loop_response(
        &self,
        lin: &LinearModel,
        input: usize,
        omega_radps: &[f64],
    ) -> Option<Vec<Complex<f64>>> {
        let kk = self.inputs.iter().position(|&i| i == input)?;
        let nx = self.a.nrows();
        let mut a = self.a.clone();
        let bcol = DVector::from_fn(nx, |i, _| if i < 12 { lin.b[(i, input)] } else { 0.0 });
        // Remove B_u[:, kk] G[kk, :] from the aircraft's rows: the broken path.
        for i in 0..12 {
            for j in 0..nx {
                a[(i, j)] -= bcol[i] * self.g[(kk, j)];
            }
        }
        let c = self.g.row(kk).transpose();
        Some(
            omega_radps
                .iter()
                .map(|&w| -transfer(&a, &bcol, &c, w))
                .collect(),
        )
    }
}

/// c^T (jωI − A)^{-1} b.
pub fn transfer(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    c: &DVector<f64>,
    omega_radps: f64,
) -> Complex<f64> {
    let n = a.nrows();
    let m = DMatrix::from_fn(n, n, |i, j| {
        let d = if i == j {
            Complex::new(0.0, omega_radps)
        } else {
            Complex::new(0.0, 0.0)
        };
        d - Complex::new(a[(i, j)], 0.0)
    });
    let bc = DVector::from_fn(n, |i, _| Complex::new(b[i], 0.0));
    match m.lu().solve(&bc) {
        Some(x) => (0..n).map(|i| x[i] * c[i]).sum(),
        None => Complex::new(f64::INFINITY, 0.0),
    }
}

fn sorted(mut e: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
    e.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    e
}
