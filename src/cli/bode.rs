//! `beaver-mc bode`: the frequency response of the linear model at an operating point.

use super::oppoint::OpPoint;
use anyhow::{Context, Result};
use beaver_mc::bode::{bode, plot::write_plot, BodeModel, BodeRequest};
use beaver_mc::fixed::FixedStates;
use beaver_mc::linearize::linearize;
use beaver_mc::model::Beaver;
use beaver_mc::trim::trim;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `bode`.
#[derive(Debug, Args)]
#[command(
    after_help = "Inputs: elevator, aileron, rudder, flaps [rad], rpm [RPM], pz [inHg]; \
wind inputs uw, vw, ww [m/s] and uwdot, vwdot, wwdot [m/s^2] (one column of B each); gusts \
ug, vg, wg [m/s] (the wind velocity with its rate, B[:,uw] + jw B[:,uwdot], as turbulence \
enters). Magnitude: 20 log10 |output/input| in SI units and radians; phase in degrees, \
unwrapped along the frequency axis."
)]
pub struct BodeArgs {
    #[command(flatten)]
    op: OpPoint,
    /// Input (see below).
    #[arg(long, required_unless_present = "loop_input")]
    input: Option<String>,
    /// Close the loop with the controller of FILE (as `simulate --controller`); with
    /// `--loop`.
    #[arg(long, value_name = "FILE", requires = "loop_input")]
    controller: Option<PathBuf>,
    /// The loop transfer function L(jw) broken at this input of the controller
    /// (de_rad, da_rad, dr_rad, df_rad, n_rpm, pz_inhg), the other loops closed, with
    /// the gain and phase margins and their frequencies (1 + L = 0 is the closed
    /// loop's characteristic equation).
    #[arg(long = "loop", value_name = "INPUT", requires = "controller", conflicts_with_all = ["input", "out", "outputs", "fix"])]
    loop_input: Option<String>,
    /// Outputs, comma-separated: states of the model (default: all of them, e.g.
    /// V,alpha,q,theta) and outputs of the linear model's C and D: gamma, nx, ny, nz
    /// [g], qdyn [Pa], power [kW], dpt, mach, ground_speed, hdot [m/s].
    #[arg(long, value_name = "NAME[,NAME...]")]
    outputs: Option<String>,
    /// Model: lon (decoupled [V alpha q theta]), lat ([beta p r phi]) or full (12 states).
    #[arg(long, default_value = "lon")]
    model: String,
    /// Fix states (removed from the model, as in `linearize --fix`).
    #[arg(long, value_name = "STATE[,STATE...]")]
    fix: Option<String>,
    /// Lowest frequency [rad/s].
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    from: f64,
    /// Highest frequency [rad/s].
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    to: f64,
    /// Number of log-spaced frequencies.
    #[arg(long, default_value_t = 200)]
    points: usize,
    /// Print {"input", "model", "frequency_radps", "outputs": {NAME: {"magnitude_db",
    /// "phase_deg"}}} instead of a table.
    #[arg(long)]
    json: bool,
    /// Draw magnitude and phase against log frequency into FILE.svg or FILE.png.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

/// Run `bode`.
pub fn run_bode(a: &BodeArgs) -> Result<()> {
    if let (Some(path), Some(input)) = (&a.controller, &a.loop_input) {
        return run_loop(a, path, input);
    }
    let input = a.input.as_deref().unwrap_or_default();
    let outputs: Vec<String> = match a.outputs.as_deref() {
        None => vec![],
        Some(s) if s.split(',').any(|x| x.trim().is_empty()) => {
            anyhow::bail!("invalid outputs: empty name in '{s}'")
        }
        Some(s) => s.split(',').map(|x| x.trim().to_string()).collect(),
    };
    let req = BodeRequest::new(input)
        .model(BodeModel::from_name(&a.model)?)
        .outputs(outputs)
        .fixed(FixedStates::parse_list(
            "fix",
            a.fix.as_deref().unwrap_or(""),
        )?)
        .frequencies(a.from, a.to, a.points);
    if let Some(p) = &a.out {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !ext.eq_ignore_ascii_case("svg") && !ext.eq_ignore_ascii_case("png") {
            anyhow::bail!("invalid out: {}: expected a .svg or .png file", p.display());
        }
    }
    let model = Beaver::fdc();
    let t = trim(&model, &a.op.spec())?;
    for w in &t.warnings {
        errln!("warning: {w}");
    }
    let lin = linearize(&model, &t.x.to_vector(), &t.u.to_vector());
    let b = bode(&lin, &req)?;
    if let Some(p) = &a.out {
        write_plot(&b, p).with_context(|| format!("writing {}", p.display()))?;
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&b.to_json())?);
    } else {
        out!("{:>12}", "w [rad/s]");
        for (n, _, _) in &b.outputs {
            out!(" {:>12} {:>10}", format!("|{n}| dB"), "deg");
        }
        outln!();
        for (k, w) in b.frequency_radps.iter().enumerate() {
            out!("{w:>12.5}");
            for (_, _, r) in &b.outputs {
                out!(" {:>12.4} {:>10.3}", r.magnitude_db[k], r.phase_deg[k]);
            }
            outln!();
        }
        if let Some(p) = &a.out {
            outln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// `bode --controller FILE --loop INPUT`.
fn run_loop(a: &BodeArgs, path: &std::path::Path, input: &str) -> Result<()> {
    let c = beaver_mc::sim::read_controller(path)?;
    let model = Beaver::fdc();
    let t = trim(&model, &a.op.spec())?;
    for w in &t.warnings {
        errln!("warning: {w}");
    }
    let (x0, u0) = (t.x.to_vector(), t.u.to_vector());
    let lin = linearize(&model, &x0, &u0);
    let law = beaver_mc::control::Law::new(&c, &x0.into())?;
    let b = beaver_mc::bode::loops::loop_bode(&lin, &law, input, a.from, a.to, a.points)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&b.to_json())?);
        return Ok(());
    }
    outln!("loop {} broken at {}", b.controller, b.input);
    outln!("{:>12} {:>12} {:>10}", "w [rad/s]", "|L| dB", "deg");
    for (k, w) in b.frequency_radps.iter().enumerate() {
        outln!(
            "{w:>12.5} {:>12.4} {:>10.3}",
            b.magnitude_db[k],
            b.phase_deg[k]
        );
    }
    let m = &b.margins;
    let f = |v: Option<f64>, p: usize| v.map_or("none".to_string(), |x| format!("{x:.p$}"));
    outln!(
        "gain margin {} dB at {} rad/s; phase margin {} deg at {} rad/s",
        f(m.gain_margin_db, 3),
        f(m.phase_crossover_radps, 5),
        f(m.phase_margin_deg, 3),
        f(m.gain_crossover_radps, 5)
    );
    Ok(())
}
