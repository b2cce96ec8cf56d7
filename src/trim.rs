//! Exact steady-flight trim (the job of FDC's ACTRIM).
//!
//! ACTRIM minimises a weighted sum of squared accelerations with a simplex method
//! (FMINS) and stops at residuals up to 1e-2 (docs/design/model.md §8). Here the six equations
//! V̇ = α̇ = β̇ = ṗ = q̇ = ṙ = 0 are solved directly by damped Newton iteration with a
//! central-difference Jacobian and nalgebra's LU, to a max-norm residual ≤ 1e-10.
//!
//! Kinematic constraints are ACTRIM's (Stevens & Lewis, *Aircraft Control and
//! Simulation*, 2nd ed., §3.6): the rate-of-climb constraint gives θ from (α, β, φ, γ),
//! the turn-coordination constraint gives φ from (α, β, γ, ψ̇) in a turn, and
//! p, q, r follow from ψ̇ with θ̇ = φ̇ = 0.

use crate::error::{require_finite, Error, Result, TrimLimit};
use crate::model::params::envelope::*;
use crate::model::state::{iu, ix};
use crate::model::{atmosphere::gravity, Beaver, Input, State, Vec12};
use nalgebra::{SMatrix, SVector};

/// Residual tolerance (max-norm over the six force/moment equations, SI units).
pub const TRIM_TOLERANCE: f64 = 1e-10;
const MAX_ITER: usize = 60;

/// How the vertical flight path is specified.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Vertical {
    /// Flight-path angle γ given \[rad\]; manifold pressure pz is solved.
    Gamma(f64),
    /// Manifold pressure pz given \[inHg\]; flight-path angle γ is solved.
    Pz(f64),
}

/// A trim request (ACTRIM's "steady-state flight" definitions).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrimSpec {
    /// True airspeed V [m/s].
    pub v_mps: f64,
    /// Altitude H \[m\].
    pub h_m: f64,
    /// Heading ψ \[rad\].
    pub psi_rad: f64,
    /// Flap deflection δf \[rad\].
    pub df_rad: f64,
    /// Engine speed n \[RPM\].
    pub n_rpm: f64,
    /// γ given (pz solved) or pz given (γ solved).
    pub vertical: Vertical,
    /// Turn rate ψ̇ [rad/s]; 0 for straight flight.
    pub turn_rate_radps: f64,
    /// Solve φ with β = 0 instead of the wings-level/coordination condition.
    pub zero_sideslip: bool,
}

impl Default for TrimSpec {
    /// CR4520: cruise, 45 m/s, 2000 ft (609.6 m), level, flaps up, 1800 RPM.
    fn default() -> Self {
        Self {
            v_mps: 45.0,
            h_m: 609.6,
            psi_rad: 0.0,
            df_rad: 0.0,
            n_rpm: 1800.0,
            vertical: Vertical::Gamma(0.0),
            turn_rate_radps: 0.0,
            zero_sideslip: false,
        }
    }
}

/// A solved trim point.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrimPoint {
    /// The request.
    pub spec: TrimSpec,
    /// Trimmed state.
    pub x: State,
    /// Trimmed input (wind inputs zero).
    pub u: Input,
    /// Flight-path angle γ \[rad\].
    pub gamma_rad: f64,
    /// Max-norm of [V̇ α̇ β̇ ṗ q̇ ṙ] at the solution.
    pub residual: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Non-fatal remarks (e.g. speed outside the model's validity range).
    pub warnings: Vec<String>,
}

impl TrimPoint {
    /// The trim as `beaver-mc trim --json` prints it (and the Python package's
    /// `to_dict()`): the state and input vectors with their names, each value by name,
    /// the residual, iterations and warnings.
    pub fn to_json(&self) -> serde_json::Value {
        use crate::model::{INPUT_NAMES, STATE_NAMES};
        let (x, u) = (self.x.to_vector(), self.u.to_vector());
        serde_json::json!({
            "x": x.as_slice(),
            "u": u.as_slice(),
            "x_names": STATE_NAMES,
            "u_names": INPUT_NAMES,
            "v": self.x.v_mps, "h": self.x.h_m, "psi": self.x.psi_rad,
            "alpha": self.x.alpha_rad, "beta": self.x.beta_rad, "theta": self.x.theta_rad, "phi": self.x.phi_rad,
            "p": self.x.p_radps, "q": self.x.q_radps, "r": self.x.r_radps,
            "gamma": self.gamma_rad,
            "de": self.u.de_rad, "da": self.u.da_rad, "dr": self.u.dr_rad, "df": self.u.df_rad,
            "n": self.u.n_rpm, "pz": self.u.pz_inhg,
            "residual": self.residual,
            "iterations": self.iterations,
            "warnings": self.warnings,
        })
    }
}

fn validate(spec: &TrimSpec) -> Result<()> {
    let v = require_finite("speed", spec.v_mps)?;
    if v <= 0.0 {
        return Err(Error::invalid("speed", format!("must be > 0 m/s, got {v}")));
    }
    let h = require_finite("altitude", spec.h_m)?;
    if !(0.0..=11_000.0).contains(&h) {
        return Err(Error::invalid(
            "altitude",
            format!("must be within the ISA troposphere 0..11000 m, got {h}"),
        ));
    }
    require_finite("heading", spec.psi_rad)?;
    let df = require_finite("flaps", spec.df_rad)?;
    if !(-0.1..=0.7).contains(&df) {
        return Err(Error::invalid(
            "flaps",
            format!("must be within -0.1..0.7 rad, got {df}"),
        ));
    }
    let n = require_finite("rpm", spec.n_rpm)?;
    if !(N_MIN_RPM..=N_MAX_RPM).contains(&n) {
        return Err(Error::invalid(
            "rpm",
            format!("engine speed must be within {N_MIN_RPM}..{N_MAX_RPM} RPM, got {n}"),
        ));
    }
    match spec.vertical {
        Vertical::Gamma(g) => {
            let g = require_finite("gamma", g)?;
            if g.abs() >= 0.5 {
                return Err(Error::invalid(
                    "gamma",
                    format!("|gamma| must be < 0.5 rad, got {g}"),
                ));
            }
        }
        Vertical::Pz(pz) => {
            let pz = require_finite("pz", pz)?;
            if !(PZ_MIN_INHG..=PZ_MAX_INHG).contains(&pz) {
                return Err(Error::invalid(
                    "pz",
                    format!(
                        "manifold pressure must be within the engine's range {PZ_MIN_INHG}..{PZ_MAX_INHG} inHg, got {pz}"
                    ),
                ));
            }
        }
    }
    let tr = require_finite("turn rate", spec.turn_rate_radps)?;
    if tr.abs() > 0.5 {
        return Err(Error::invalid(
            "turn rate",
            format!("|turn rate| must be <= 0.5 rad/s, got {tr}"),
        ));
    }
    Ok(())
}

/// Stevens & Lewis rate-of-climb constraint: θ from α, β, φ, γ.
fn theta_from_climb(alpha: f64, beta: f64, phi: f64, gamma: f64) -> f64 {
    let a = alpha.cos() * beta.cos();
    let b = phi.sin() * beta.sin() + phi.cos() * alpha.sin() * beta.cos();
    let sg = gamma.sin();
    let d = a * a - sg * sg;
    ((a * b + sg * (d + b * b).max(0.0).sqrt()) / d).atan()
}

/// Stevens & Lewis turn-coordination constraint: φ from α, β, γ and G = ψ̇V/g.
fn phi_coordinated(alpha: f64, beta: f64, gamma: f64, g_turn: f64) -> f64 {
    if g_turn == 0.0 {
        return 0.0;
    }
    let (sb, cb) = beta.sin_cos();
    let ta = alpha.tan();
    let a = 1.0 - g_turn * ta * sb;
    let b = gamma.sin() / cb;
    let c = 1.0 + g_turn * g_turn * cb * cb;
    let num = (a - b * b) + b * ta * (c * (1.0 - b * b) + g_turn * g_turn * sb * sb).sqrt();
    let den = a * a - b * b * (1.0 + c * ta * ta);
    (g_turn * cb / alpha.cos() * num / den).atan()
}

/// Build (x, u) from the six unknowns z = [α, β|φ, δe, δa, δr, pz|γ].
fn assemble(spec: &TrimSpec, z: &SVector<f64, 6>) -> (Vec12, Vec12, f64) {
    let alpha = z[0];
    let (gamma, pz) = match spec.vertical {
        Vertical::Gamma(g) => (g, z[5]),
        Vertical::Pz(pz) => (z[5], pz),
    };
    let g = gravity(spec.h_m);
    let g_turn = spec.turn_rate_radps * spec.v_mps / g;
    let (beta, phi) = if spec.zero_sideslip {
        (0.0, z[1])
    } else {
        (z[1], phi_coordinated(alpha, z[1], gamma, g_turn))
    };
    let theta = theta_from_climb(alpha, beta, phi, gamma);
    let psidot = spec.turn_rate_radps;
    let mut x = Vec12::zeros();
    x[ix::V] = spec.v_mps;
    x[ix::ALPHA] = alpha;
    x[ix::BETA] = beta;
    x[ix::P] = -psidot * theta.sin();
    x[ix::Q] = psidot * theta.cos() * phi.sin();
    x[ix::R] = psidot * theta.cos() * phi.cos();
    x[ix::PSI] = spec.psi_rad;
    x[ix::THETA] = theta;
    x[ix::PHI] = phi;
    x[ix::H] = spec.h_m;
    let mut u = Vec12::zeros();
    u[iu::DE] = z[2];
    u[iu::DA] = z[3];
    u[iu::DR] = z[4];
    u[iu::DF] = spec.df_rad;
    u[iu::N] = spec.n_rpm;
    u[iu::PZ] = pz;
    (x, u, gamma)
}

fn residual(model: &Beaver, spec: &TrimSpec, z: &SVector<f64, 6>) -> SVector<f64, 6> {
    let (x, u, _) = assemble(spec, z);
    let xd = model.derivatives(&x, &u);
    SVector::<f64, 6>::from_fn(|i, _| xd[i])
}

/// Trim the model for `spec`. Errors name the cause: invalid input, a flight condition
/// the engine cannot give, or no convergence.
pub fn trim(model: &Beaver, spec: &TrimSpec) -> Result<TrimPoint> {
    validate(spec)?;
    let (rho, g) = crate::model::atmosphere::density_gravity(spec.h_m);
    // Initial guess: α from the lift needed (CZα = −5.578), mid-range throttle.
    let cl_needed = crate::model::params::MASS_KG * g
        / (0.5 * rho * spec.v_mps * spec.v_mps * crate::model::params::S_M2);
    let alpha0 = ((cl_needed - 0.055) / 5.578).clamp(-0.1, 0.35);
    let mut z = SVector::<f64, 6>::from([
        alpha0,
        0.0,
        0.0,
        0.0,
        0.0,
        match spec.vertical {
            Vertical::Gamma(_) => 22.0,
            Vertical::Pz(_) => 0.0,
        },
    ]);
    let mut r = residual(model, spec, &z);
    let mut norm = r.amax();
    let mut iterations = 0;
    while norm > 1e-13 && iterations < MAX_ITER {
        iterations += 1;
        if !norm.is_finite() {
            return Err(Error::TrimNoConvergence {
                iterations,
                residual: norm,
                tolerance: TRIM_TOLERANCE,
                why: "the equations became non-finite (no steady flight near the starting guess)"
                    .into(),
            });
        }
        let Some(dz) = jacobian(model, spec, &z).lu().solve(&(-r)) else {
            return Err(Error::TrimNoConvergence {
                iterations,
                residual: norm,
                tolerance: TRIM_TOLERANCE,
                why: "singular Jacobian".into(),
            });
        };
        match backtrack(model, spec, &z, &dz, norm) {
            Some((zt, rt, nt)) => (z, r, norm) = (zt, rt, nt),
            None => break, // stagnated at round-off level (or diverging): judged below
        }
    }
    if norm.is_nan() || norm > TRIM_TOLERANCE {
        return Err(Error::TrimNoConvergence {
            iterations,
            residual: norm,
            tolerance: TRIM_TOLERANCE,
            why: format!(
                "no steady flight found for V = {} m/s, H = {} m, {:?}, turn rate {} rad/s",
                spec.v_mps, spec.h_m, spec.vertical, spec.turn_rate_radps
            ),
        });
    }
    let (x, u, gamma) = assemble(spec, &z);
    check_physical(spec, &x, &u)?;
    let warnings = warnings(spec, &u);
    Ok(TrimPoint {
        spec: *spec,
        x: State::from_vector(&x),
        u: Input::from_vector(&u),
        gamma_rad: gamma,
        residual: norm,
        iterations,
        warnings,
    })
}

/// ∂residual/∂z by central differences (steps 1e-6·max(|z_j|, 1)).
fn jacobian(model: &Beaver, spec: &TrimSpec, z: &SVector<f64, 6>) -> SMatrix<f64, 6, 6> {
    let mut jac = SMatrix::<f64, 6, 6>::zeros();
    for j in 0..6 {
        let h = 1e-6 * z[j].abs().max(1.0);
        let mut zp = *z;
        let mut zm = *z;
        zp[j] += h;
        zm[j] -= h;
        let col = (residual(model, spec, &zp) - residual(model, spec, &zm)) / (2.0 * h);
        jac.set_column(j, &col);
    }
    jac
}

/// Backtracking along the Newton step `dz`: the step halved (at most 30 times) until
/// the residual's max-norm falls below `norm`; the new (z, residual, norm), or none.
fn backtrack(
    model: &Beaver,
    spec: &TrimSpec,
    z: &SVector<f64, 6>,
    dz: &SVector<f64, 6>,
    norm: f64,
) -> Option<(SVector<f64, 6>, SVector<f64, 6>, f64)> {
    let mut lambda = 1.0;
    for _ in 0..30 {
        let zt = z + dz * lambda;
        let rt = residual(model, spec, &zt);
        let nt = rt.amax();
        if nt.is_finite() && nt < norm {
            return Some((zt, rt, nt));
        }
        lambda *= 0.5;
    }
    None
}

/// What a trim that converged should warn of: an airspeed outside the aerodynamic
/// model's validity range, control deflections beyond 20°.
fn warnings(spec: &TrimSpec, u: &Vec12) -> Vec<String> {
    let mut warnings = Vec::new();
    if spec.v_mps < V_VALID_MIN_MPS || spec.v_mps > V_VALID_MAX_MPS {
        warnings.push(format!(
            "V = {} m/s is outside the aerodynamic model's validity range {V_VALID_MIN_MPS}..{V_VALID_MAX_MPS} m/s TAS (attached flow)",
            spec.v_mps
        ));
    }
    for (name, val) in [
        ("elevator", u[iu::DE]),
        ("aileron", u[iu::DA]),
        ("rudder", u[iu::DR]),
    ] {
        if val.abs() > 0.35 {
            warnings.push(format!("{name} deflection {val:.4} rad exceeds 20 deg"));
        }
    }
    warnings
}

fn check_physical(spec: &TrimSpec, x: &Vec12, u: &Vec12) -> Result<()> {
    let pz = u[iu::PZ];
    if let Vertical::Gamma(g) = spec.vertical {
        if pz > PZ_MAX_INHG {
            return Err(Error::TrimImpossible {
                limit: TrimLimit::TakeOffRating {
                    gamma_rad: g,
                    v_mps: spec.v_mps,
                    h_m: spec.h_m,
                    rpm: spec.n_rpm,
                    needed_inhg: pz,
                    limit_inhg: PZ_MAX_INHG,
                },
            });
        }
        if pz < PZ_MIN_INHG {
            return Err(Error::TrimImpossible {
                limit: TrimLimit::ClosedThrottle {
                    gamma_rad: g,
                    v_mps: spec.v_mps,
                    needed_inhg: pz,
                    limit_inhg: PZ_MIN_INHG,
                },
            });
        }
    }
    let alpha = x[ix::ALPHA];
    let (alpha_min, alpha_max) = (-0.2, 0.35);
    if !(alpha_min..=alpha_max).contains(&alpha) {
        return Err(Error::TrimImpossible {
            limit: TrimLimit::AttachedFlow {
                alpha_rad: alpha,
                min_rad: alpha_min,
                max_rad: alpha_max,
            },
        });
    }
    let (beta_max, phi_max) = (0.35, 1.2);
    if x[ix::BETA].abs() > beta_max || x[ix::PHI].abs() > phi_max {
        return Err(Error::TrimImpossible {
            limit: TrimLimit::Attitude {
                beta_rad: x[ix::BETA],
                phi_rad: x[ix::PHI],
                beta_max_rad: beta_max,
                phi_max_rad: phi_max,
            },
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn theta_constraint_wings_level() {
        // For φ = 0 the constraint reduces to θ = α + asin(sinγ / cosβ) (docs/design/model.md §8).
        let (a, b, g) = (0.12, -0.02, 0.05);
        let th = theta_from_climb(a, b, 0.0, g);
        assert!((th - (a + (g.sin() / b.cos()).asin())).abs() < 1e-14);
    }
}
