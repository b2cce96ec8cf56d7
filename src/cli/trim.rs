//! `beaver-mc trim` and `beaver-mc linearize`.

use super::oppoint::OpPoint;
use anyhow::Result;
use beaver_mc::fixed::{self, FixedStates, SHORT_STATE_NAMES};
use beaver_mc::linearize::{linearize, LinearModel, Mode, LAT_STATES, LONG_STATES};
use beaver_mc::model::{Beaver, INPUT_NAMES, STATE_NAMES};
use beaver_mc::trim::{trim, TrimPoint};
use clap::Args;
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `trim`.
#[derive(Debug, Args)]
pub struct TrimArgs {
    #[command(flatten)]
    op: OpPoint,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Arguments of `linearize`.
#[derive(Debug, Args)]
pub struct LinArgs {
    #[command(flatten)]
    op: OpPoint,
    /// Print one JSON object (x, u, A, B, C, D, modes) instead of the modes table.
    #[arg(long)]
    json: bool,
    /// Fix states, comma-separated (V, alpha, beta, p, q, r, psi, theta, phi, xe, ye, H):
    /// their rows and columns are removed from A, their rows from B and their columns
    /// from C (a fixed state's perturbation is zero), before the modes are computed; the
    /// decoupled blocks lose the fixed states, and a block with none left has no modes.
    #[arg(long, value_name = "STATE[,STATE...]")]
    fix: Option<String>,
    /// Close the loop with the controller of FILE (as `simulate --controller`) and
    /// print the closed loop's modes (the aircraft's 12 states and the controller's),
    /// its rightmost eigenvalue over the states the stability verdict judges, and the
    /// verdict.
    #[arg(long, value_name = "FILE", conflicts_with = "fix")]
    controller: Option<PathBuf>,
}

fn print_trim_table(t: &TrimPoint) -> Result<()> {
    let e = Beaver::fdc().evaluate(&t.x.to_vector(), &t.u.to_vector());
    outln!("Trimmed flight condition (FDC Beaver)");
    let rows: [(&str, f64, &str); 19] = [
        ("V", t.x.v_mps, "m/s"),
        ("H", t.x.h_m, "m"),
        ("alpha", t.x.alpha_rad, "rad"),
        ("beta", t.x.beta_rad, "rad"),
        ("theta", t.x.theta_rad, "rad"),
        ("phi", t.x.phi_rad, "rad"),
        ("psi", t.x.psi_rad, "rad"),
        ("p", t.x.p_radps, "rad/s"),
        ("q", t.x.q_radps, "rad/s"),
        ("r", t.x.r_radps, "rad/s"),
        ("gamma", t.gamma_rad, "rad"),
        ("de", t.u.de_rad, "rad"),
        ("da", t.u.da_rad, "rad"),
        ("dr", t.u.dr_rad, "rad"),
        ("df", t.u.df_rad, "rad"),
        ("n", t.u.n_rpm, "RPM"),
        ("pz", t.u.pz_inhg, "inHg"),
        ("P", e.power_kw, "kW"),
        ("nz", e.nz_g, "g"),
    ];
    for (name, v, unit) in rows {
        outln!("  {name:<6} {:>16.9} {unit}", v + 0.0); // + 0.0 prints -0 as 0
    }
    outln!(
        "  residual {:.3e} after {} Newton iterations",
        t.residual,
        t.iterations
    );
    Ok(())
}

/// Run `trim`.
pub fn run_trim(a: &TrimArgs) -> Result<()> {
    let t = trim(&Beaver::fdc(), &a.op.spec())?;
    for w in &t.warnings {
        errln!("warning: {w}");
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&t.to_json())?);
    } else {
        print_trim_table(&t)?;
    }
    Ok(())
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map(|x| format!("{x:.prec$}"))
        .unwrap_or_else(|| "-".into())
}

fn print_modes(modes: &[Mode]) -> Result<()> {
    outln!(
        "  {:<13} {:>11} {:>11} {:>9} {:>8} {:>9} {:>9} {:>9} {:>9}",
        "mode",
        "Re [1/s]",
        "Im [rad/s]",
        "wn",
        "zeta",
        "P [s]",
        "tau [s]",
        "T1/2 [s]",
        "T2 [s]"
    );
    for m in modes {
        outln!(
            "  {:<13} {:>11.5} {:>11.5} {:>9} {:>8} {:>9} {:>9} {:>9} {:>9}",
            m.name,
            m.eigenvalue[0],
            m.eigenvalue[1],
            opt(m.wn, 4),
            opt(m.zeta, 4),
            opt(m.period, 3),
            opt(m.time_constant, 4),
            opt(m.t_half, 3),
            opt(m.t_double, 3)
        );
    }
    Ok(())
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// Run `linearize`.
pub fn run_linearize(a: &LinArgs) -> Result<()> {
    let model = Beaver::fdc();
    let t = trim(&model, &a.op.spec())?;
    for w in &t.warnings {
        errln!("warning: {w}");
    }
    let lin = linearize(&model, &t.x.to_vector(), &t.u.to_vector());
    if let Some(path) = &a.controller {
        return print_closed(&t, &lin, &beaver_mc::sim::read_controller(path)?, a.json);
    }
    let fixed = FixedStates::parse_list("fix", a.fix.as_deref().unwrap_or(""))?;
    if !fixed.is_empty() {
        return print_reduced(&t, &lin, fixed, a.json);
    }
    let modes = lin.modes();
    if a.json {
        let full: Vec<[f64; 2]> = lin
            .full_eigenvalues()
            .iter()
            .map(|l| [l.re, l.im])
            .collect();
        let dm = |m: &dyn Fn(usize, usize) -> f64, r: usize, c: usize| -> Vec<Vec<f64>> {
            (0..r).map(|i| (0..c).map(|j| m(i, j)).collect()).collect()
        };
        let out = json!({
            "x": t.x.to_vector().as_slice(),
            "u": t.u.to_vector().as_slice(),
            "x_names": STATE_NAMES,
            "u_names": INPUT_NAMES,
            "y_names": beaver_mc::linearize::OUTPUT_NAMES,
            "A": dm(&|i, j| lin.a[(i, j)], 12, 12),
            "B": dm(&|i, j| lin.b[(i, j)], 12, 12),
            "C": dm(&|i, j| lin.c[(i, j)], beaver_mc::linearize::N_OUTPUTS, 12),
            "D": dm(&|i, j| lin.d[(i, j)], beaver_mc::linearize::N_OUTPUTS, 12),
            "A_long": rows(&lin.a_block(&LONG_STATES)),
            "A_lat": rows(&lin.a_block(&LAT_STATES)),
            "modes": modes,
            "full_eigenvalues": full,
            "trim_residual": t.residual,
        });
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        outln!(
            "Modes at V = {} m/s, H = {} m, gamma = {:.5} rad (decoupled 4x4 blocks [V alpha q theta], [beta p r phi])",
            t.x.v_mps, t.x.h_m, t.gamma_rad
        );
        print_modes(&modes)?;
        let full = lin.full_eigenvalues();
        outln!("Full coupled 12-state eigenvalues:");
        for l in full {
            outln!("  {:>12.6} {:+12.6}j", l.re, l.im);
        }
    }
    Ok(())
}

/// `linearize --fix`: the model without the fixed states, its modes and eigenvalues.
fn print_reduced(t: &TrimPoint, lin: &LinearModel, fixed: FixedStates, json: bool) -> Result<()> {
    let r = fixed::reduce(lin, fixed);
    let modes = fixed::modes(lin, fixed);
    let eig = r.eigenvalues();
    let names: Vec<&str> = r.states.iter().map(|&i| STATE_NAMES[i]).collect();
    if json {
        let out = json!({
            "x": t.x.to_vector().as_slice(),
            "u": t.u.to_vector().as_slice(),
            "fixed": fixed.names(),
            "x_names": names,
            "u_names": INPUT_NAMES,
            "y_names": beaver_mc::linearize::OUTPUT_NAMES,
            "A": rows(&r.a),
            "B": rows(&r.b),
            "C": rows(&r.c),
            "D": rows(&r.d),
            "modes": modes,
            "full_eigenvalues": eig.iter().map(|l| [l.re, l.im]).collect::<Vec<_>>(),
            "trim_residual": t.residual,
        });
        outln!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let free: Vec<&str> = r.states.iter().map(|&i| SHORT_STATE_NAMES[i]).collect();
    outln!(
        "Modes at V = {} m/s, H = {} m, gamma = {:.5} rad with {} fixed (rows and columns removed from A; remaining states {})",
        t.x.v_mps,
        t.x.h_m,
        t.gamma_rad,
        fixed,
        free.join(" ")
    );
    print_modes(&modes)?;
    outln!("Eigenvalues of the reduced {n}x{n} A:", n = r.states.len());
    for l in eig {
        outln!("  {:>12.6} {:+12.6}j", l.re, l.im);
    }
    Ok(())
}

/// `linearize --controller`: the closed loop's modes, rightmost eigenvalue and verdict.
fn print_closed(
    t: &TrimPoint,
    lin: &LinearModel,
    c: &beaver_mc::control::ControllerSpec,
    json: bool,
) -> Result<()> {
    use beaver_mc::control::{closed::STABLE_RE_MAX, ClosedLoop, Law};
    let law = Law::new(c, &t.x.to_vector().into())?;
    let cl = ClosedLoop::new(lin, &law);
    let eig = cl.eigenvalues();
    let modes: Vec<Mode> = eig
        .iter()
        .filter(|l| l.im >= 0.0)
        .map(|l| Mode::from_eigenvalue("closed_loop", *l))
        .collect();
    let right = cl.rightmost(&law);
    let stable = right.re <= STABLE_RE_MAX;
    if json {
        let out = json!({
            "controller": law.name,
            "states": 12 + law.n,
            "eigenvalues": eig.iter().map(|l| [l.re, l.im]).collect::<Vec<_>>(),
            "modes": modes,
            "rightmost_judged": [right.re, right.im],
            "stable": stable,
        });
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        outln!(
            "Closed-loop modes at V = {} m/s, H = {} m, gamma = {:.5} rad, controller {} ({} states: 12 aircraft + {} controller)",
            t.x.v_mps, t.x.h_m, t.gamma_rad, law.name, 12 + law.n, law.n
        );
        print_modes(&modes)?;
        outln!(
            "rightmost judged eigenvalue {:.6} {:+.6}j: {}",
            right.re,
            right.im,
            if stable { "stable" } else { "UNSTABLE" }
        );
    }
    Ok(())
}
