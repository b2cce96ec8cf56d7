//! Numerical linearisation and mode analysis (the job of FDC's ACLIN plus the
//! eigenvalue analysis of the thesis' tables 5-2 and 5-3).
//!
//! A = ∂f/∂x and B = ∂f/∂u by central differences with a per-variable step
//! h_j = ε^(1/3)·max(1, |x_j|) (ε = 2.2e-16), which balances the O(h²) truncation
//! against the O(ε/h) round-off. FDC's ACLIN used Simulink LINMOD (forward differences,
//! δ_j = 1e-5·(1 + 1e-3|x_j|)) and so carries truncation errors up to 2.25e-4 (docs/design/model.md §9).

use crate::model::state::{iu, ix};
use crate::model::{Beaver, Vec12};
use nalgebra::{Complex, DMatrix, SMatrix};

/// 12×12 matrix.
pub type Mat12 = SMatrix<f64, 12, 12>;

/// Number of extra output quantities in C, D.
pub const N_OUTPUTS: usize = 10;

/// Output quantities of C and D (besides the states themselves), with units.
pub const OUTPUT_NAMES: [&str; N_OUTPUTS] = [
    "gamma_rad",
    "nx_g",
    "ny_g",
    "nz_g",
    "qdyn_pa",
    "power_kw",
    "dpt",
    "mach",
    "ground_speed_mps",
    "hdot_mps",
];

/// Longitudinal ("symmetric") core states [V α q θ].
pub const LONG_STATES: [usize; 4] = [ix::V, ix::ALPHA, ix::Q, ix::THETA];
/// Longitudinal states with FDC's additions [V α q θ H xe].
pub const LONG_STATES_EXT: [usize; 6] = [ix::V, ix::ALPHA, ix::Q, ix::THETA, ix::H, ix::XE];
/// Longitudinal inputs [δe pz].
pub const LONG_INPUTS: [usize; 2] = [iu::DE, iu::PZ];
/// Lateral ("asymmetric") core states [β p r φ].
pub const LAT_STATES: [usize; 4] = [ix::BETA, ix::P, ix::R, ix::PHI];
/// Lateral states with FDC's additions [β p r φ ψ ye].
pub const LAT_STATES_EXT: [usize; 6] = [ix::BETA, ix::P, ix::R, ix::PHI, ix::PSI, ix::YE];
/// Lateral inputs [δa δr].
pub const LAT_INPUTS: [usize; 2] = [iu::DA, iu::DR];

/// Output quantities as a vector (order of [`OUTPUT_NAMES`]).
pub fn outputs(model: &Beaver, x: &Vec12, u: &Vec12) -> SMatrix<f64, N_OUTPUTS, 1> {
    outputs_rot(model, x, u, &[0.0; 3])
}

/// [`outputs`] with the rotational gusts `rot_radps` acting.
fn outputs_rot(
    model: &Beaver,
    x: &Vec12,
    u: &Vec12,
    rot_radps: &[f64; 3],
) -> SMatrix<f64, N_OUTPUTS, 1> {
    let e = model.evaluate_rot(x, u, rot_radps);
    SMatrix::<f64, N_OUTPUTS, 1>::from([
        e.gamma_rad,
        e.nx_g,
        e.ny_g,
        e.nz_g,
        e.qdyn_pa,
        e.power_kw,
        e.dpt,
        e.mach,
        e.ground_speed_mps,
        e.xdot[ix::H],
    ])
}

/// A linear model ẋ = A δx + B δu, y = C δx + D δu about (x0, u0).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// Operating-point state.
    pub x0: Vec12,
    /// Operating-point input.
    pub u0: Vec12,
    /// ∂f/∂x.
    pub a: Mat12,
    /// ∂f/∂u (columns: δe δa δr δf n pz uw vw ww u̇w v̇w ẇw).
    pub b: Mat12,
    /// ∂y/∂x for [`OUTPUT_NAMES`].
    pub c: SMatrix<f64, N_OUTPUTS, 12>,
    /// ∂y/∂u for [`OUTPUT_NAMES`].
    pub d: SMatrix<f64, N_OUTPUTS, 12>,
    /// ∂f/∂(p_g, q_g, r_g): the rotational gust inputs (an extension of FDC,
    /// [`Beaver::derivatives_rot`]), at zero gust.
    pub b_rot: SMatrix<f64, 12, 3>,
    /// ∂y/∂(p_g, q_g, r_g) for [`OUTPUT_NAMES`].
    pub d_rot: SMatrix<f64, N_OUTPUTS, 3>,
}

fn step(v: f64) -> f64 {
    6.055e-6 * v.abs().max(1.0) // ε^(1/3) = 6.055e-6
}

/// Linearise the model about (x0, u0) by central differences.
pub fn linearize(model: &Beaver, x0: &Vec12, u0: &Vec12) -> LinearModel {
    let mut a = Mat12::zeros();
    let mut b = Mat12::zeros();
    let mut c = SMatrix::<f64, N_OUTPUTS, 12>::zeros();
    let mut d = SMatrix::<f64, N_OUTPUTS, 12>::zeros();
    for j in 0..12 {
        let h = step(x0[j]);
        let (mut xp, mut xm) = (*x0, *x0);
        xp[j] += h;
        xm[j] -= h;
        let inv = 1.0 / (xp[j] - xm[j]);
        a.set_column(
            j,
            &((model.derivatives(&xp, u0) - model.derivatives(&xm, u0)) * inv),
        );
        c.set_column(
            j,
            &((outputs(model, &xp, u0) - outputs(model, &xm, u0)) * inv),
        );
        let h = step(u0[j]);
        let (mut up, mut um) = (*u0, *u0);
        up[j] += h;
        um[j] -= h;
        let inv = 1.0 / (up[j] - um[j]);
        b.set_column(
            j,
            &((model.derivatives(x0, &up) - model.derivatives(x0, &um)) * inv),
        );
        d.set_column(
            j,
            &((outputs(model, x0, &up) - outputs(model, x0, &um)) * inv),
        );
    }
    // The rotational gusts, about zero (step ε^(1/3) as for a zero input).
    let mut b_rot = SMatrix::<f64, 12, 3>::zeros();
    let mut d_rot = SMatrix::<f64, N_OUTPUTS, 3>::zeros();
    for j in 0..3 {
        let h = step(0.0);
        let (mut gp, mut gm) = ([0.0; 3], [0.0; 3]);
        gp[j] = h;
        gm[j] = -h;
        let inv = 1.0 / (2.0 * h);
        b_rot.set_column(
            j,
            &((model.derivatives_rot(x0, u0, &gp) - model.derivatives_rot(x0, u0, &gm)) * inv),
        );
        d_rot.set_column(
            j,
            &((outputs_rot(model, x0, u0, &gp) - outputs_rot(model, x0, u0, &gm)) * inv),
        );
    }
    LinearModel {
        x0: *x0,
        u0: *u0,
        a,
        b,
        c,
        d,
        b_rot,
        d_rot,
    }
}

impl LinearModel {
    /// Sub-matrix of A for the given states.
    pub fn a_block(&self, states: &[usize]) -> DMatrix<f64> {
        DMatrix::from_fn(states.len(), states.len(), |i, j| {
            self.a[(states[i], states[j])]
        })
    }
    /// Longitudinal and lateral modes of the decoupled 4×4 blocks.
    pub fn modes(&self) -> Vec<Mode> {
        let mut m = longitudinal_modes(&self.a_block(&LONG_STATES));
        m.extend(lateral_modes(&self.a_block(&LAT_STATES)));
        m
    }
    /// Eigenvalues of the full coupled 12×12 A, sorted by real part.
    pub fn full_eigenvalues(&self) -> Vec<Complex<f64>> {
        let mut e: Vec<_> = self.a.complex_eigenvalues().iter().copied().collect();
        e.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        e
    }
}

/// A characteristic motion: eigenvalue and the usual handling-qualities figures.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Mode {
    /// `short_period`, `phugoid`, `dutch_roll`, `roll`, `spiral` (or a descriptive
    /// name for an unusual root pattern).
    pub name: String,
    /// Eigenvalue [re, im] (im ≥ 0 for a pair) [1/s].
    pub eigenvalue: [f64; 2],
    /// Natural frequency ωn [rad/s] (oscillatory modes).
    pub wn: Option<f64>,
    /// Damping ratio ζ (oscillatory modes).
    pub zeta: Option<f64>,
    /// Damped period 2π/ωd \[s\] (oscillatory modes).
    pub period: Option<f64>,
    /// Time constant 1/|λ| \[s\] (aperiodic modes).
    pub time_constant: Option<f64>,
    /// Time to half amplitude ln2/(−Re λ) \[s\] (stable modes).
    pub t_half: Option<f64>,
    /// Time to double amplitude ln2/Re λ \[s\] (unstable modes).
    pub t_double: Option<f64>,
}

impl Mode {
    /// Characteristics of eigenvalue `l`, named `name`.
    pub fn from_eigenvalue(name: &str, l: Complex<f64>) -> Self {
        let ln2 = std::f64::consts::LN_2;
        let oscillatory = l.im.abs() > 1e-12;
        let wn = l.norm();
        Mode {
            name: name.to_string(),
            eigenvalue: [l.re, l.im.abs()],
            wn: oscillatory.then_some(wn),
            zeta: oscillatory.then(|| -l.re / wn),
            period: oscillatory.then(|| 2.0 * std::f64::consts::PI / l.im.abs()),
            time_constant: (!oscillatory && l.re != 0.0).then(|| 1.0 / l.re.abs()),
            t_half: (l.re < 0.0).then(|| ln2 / -l.re),
            t_double: (l.re > 0.0).then(|| ln2 / l.re),
        }
    }
}

fn eig4(a: &DMatrix<f64>) -> (Vec<Complex<f64>>, Vec<f64>) {
    let e = a.complex_eigenvalues();
    let pairs: Vec<_> = e.iter().copied().filter(|l| l.im > 1e-12).collect();
    let reals: Vec<_> = e
        .iter()
        .filter(|l| l.im.abs() <= 1e-12)
        .map(|l| l.re)
        .collect();
    (pairs, reals)
}

/// Name the roots of the longitudinal 4×4 block: the faster pair is the short period,
/// the slower the phugoid.
pub fn longitudinal_modes(a: &DMatrix<f64>) -> Vec<Mode> {
    let (mut pairs, mut reals) = eig4(a);
    pairs.sort_by(|x, y| y.norm().total_cmp(&x.norm()));
    reals.sort_by(|x, y| y.abs().total_cmp(&x.abs()));
    let mut out = Vec::new();
    match pairs.len() {
        2 => {
            out.push(Mode::from_eigenvalue("short_period", pairs[0]));
            out.push(Mode::from_eigenvalue("phugoid", pairs[1]));
        }
        1 => {
            out.push(Mode::from_eigenvalue("short_period", pairs[0]));
            for (k, r) in reals.iter().enumerate() {
                out.push(Mode::from_eigenvalue(
                    &format!("phugoid_aperiodic_{}", k + 1),
                    Complex::new(*r, 0.0),
                ));
            }
        }
        _ => {
            for (k, r) in reals.iter().enumerate() {
                out.push(Mode::from_eigenvalue(
                    &format!("longitudinal_aperiodic_{}", k + 1),
                    Complex::new(*r, 0.0),
                ));
            }
        }
    }
    out
}

/// Name the roots of the lateral 4×4 block: the complex pair is the Dutch roll, the
/// fast real root the roll subsidence, the slow one the spiral.
pub fn lateral_modes(a: &DMatrix<f64>) -> Vec<Mode> {
    let (mut pairs, mut reals) = eig4(a);
    pairs.sort_by(|x, y| y.norm().total_cmp(&x.norm()));
    reals.sort_by(|x, y| y.abs().total_cmp(&x.abs()));
    let mut out = Vec::new();
    if pairs.len() == 1 && reals.len() == 2 {
        out.push(Mode::from_eigenvalue("dutch_roll", pairs[0]));
        out.push(Mode::from_eigenvalue("roll", Complex::new(reals[0], 0.0)));
        out.push(Mode::from_eigenvalue("spiral", Complex::new(reals[1], 0.0)));
    } else if pairs.len() == 2 {
        out.push(Mode::from_eigenvalue("dutch_roll", pairs[0]));
        out.push(Mode::from_eigenvalue("lateral_phugoid", pairs[1]));
    } else {
        for (k, p) in pairs.iter().enumerate() {
            out.push(Mode::from_eigenvalue(
                &format!("lateral_oscillatory_{}", k + 1),
                *p,
            ));
        }
        for (k, r) in reals.iter().enumerate() {
            out.push(Mode::from_eigenvalue(
                &format!("lateral_aperiodic_{}", k + 1),
                Complex::new(*r, 0.0),
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trim::{trim, TrimSpec};

    /// theory_val: the rotational-gust columns are the aerodynamic part of the rate
    /// columns, negated — the aerodynamics see p − p_g, q − q_g, r − r_g — so A + B_rot
    /// leaves the kinematic and inertial parts of ∂f/∂(p, q, r), known in closed form at
    /// a trim without wind: ∂α̇/∂q = 1 (α̇'s + q), ∂q̇/∂q = 0 (no q in q̇'s inertial terms;
    /// q = 0 at trim in ṗ, ṙ too), ∂θ̇/∂q = cos φ; the Euler rates and the navigation see
    /// no rotational gust at all. Central differences: to 1e-7 of the entries.
    /// Defect tried: B_rot's difference taken −h minus +h (sign flipped): ∂α̇ sum 2A − 1.
    #[test]
    fn theory_val_rotational_columns_are_minus_the_aerodynamic_rate_columns() {
        let b = Beaver::default();
        let t = trim(&b, &TrimSpec::default()).unwrap();
        let lin = linearize(&b, &t.x.to_vector(), &t.u.to_vector());
        let sum = |row: usize, k: usize| lin.a[(row, ix::P + k)] + lin.b_rot[(row, k)];
        let tol = |row: usize, k: usize| 1e-7 * (1.0 + lin.a[(row, ix::P + k)].abs());
        assert!(
            (sum(ix::ALPHA, 1) - 1.0).abs() < tol(ix::ALPHA, 1),
            "{}",
            sum(ix::ALPHA, 1)
        );
        for (row, k) in [
            (ix::Q, 1),
            (ix::P, 0),
            (ix::R, 2),
            (ix::P, 2),
            (ix::R, 0),
            (ix::V, 1),
        ] {
            assert!(
                sum(row, k).abs() < tol(row, k),
                "row {row} col {k}: {}",
                sum(row, k)
            );
        }
        let phi = t.x.to_vector()[ix::PHI];
        assert!((sum(ix::THETA, 1) - phi.cos()).abs() < 1e-12);
        for row in [ix::PSI, ix::THETA, ix::PHI, ix::XE, ix::YE, ix::H] {
            for k in 0..3 {
                assert_eq!(lin.b_rot[(row, k)], 0.0, "row {row}");
            }
        }
        // Pitch damping is there to be cancelled (Cmq of FDC).
        assert!(lin.b_rot[(ix::Q, 1)] > 0.0 && lin.a[(ix::Q, ix::Q)] < 0.0);
    }
}
