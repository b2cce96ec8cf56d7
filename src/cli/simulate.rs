//! `beaver-mc simulate`: one run (OLOOP1 / OLOOP2) to a Parquet time series.

use super::oppoint::OpPoint;
use anyhow::{Context, Result};
use beaver_mc::dataset::write_run;
use beaver_mc::integrate::METHODS_HELP;
use beaver_mc::sim::{simulate, RunSpec, SimSettings};
use beaver_mc::turbulence::Axis;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `simulate`.
#[derive(Debug, Args)]
#[command(after_help = METHODS_HELP)]
pub struct SimArgs {
    #[command(flatten)]
    op: OpPoint,
    /// Simulated time [s].
    #[arg(long, default_value_t = 60.0, allow_negative_numbers = true)]
    duration: f64,
    /// Integrator: euler, rk4, rk23, rk45, rk45-fehlberg, adams, gear.
    #[arg(long, default_value = "rk45")]
    integrator: String,
    /// Relative tolerance (adaptive methods).
    #[arg(long, default_value_t = 1e-7, allow_negative_numbers = true)]
    rtol: f64,
    /// Absolute tolerance (adaptive methods).
    #[arg(long, default_value_t = 1e-7, allow_negative_numbers = true)]
    atol: f64,
    /// Minimum step [s] (adaptive methods; 0 = none).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    min_step: f64,
    /// Maximum step [s].
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    max_step: f64,
    /// Fixed step [s] (required by euler/rk4; makes rk23/rk45 fixed-step).
    #[arg(long, allow_negative_numbers = true)]
    step: Option<f64>,
    /// First step [s] (adaptive methods).
    #[arg(long, allow_negative_numbers = true)]
    initial_step: Option<f64>,
    /// What to do below min_step: accept (count it, as Simulink) or fail.
    #[arg(long, default_value = "accept")]
    min_step_policy: String,
    /// Turbulence: none, oloop2 (L = 150 m, σ = 1 m/s), custom (--sigma-*, --length-*),
    /// or a MIL-F-8785C preset at the altitude: light, moderate, severe.
    #[arg(long, default_value = "oloop2")]
    turbulence: String,
    /// σu [m/s] (custom).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    sigma_u: f64,
    /// σv [m/s] (custom).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    sigma_v: f64,
    /// σw [m/s] (custom).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    sigma_w: f64,
    /// Lu [m] (custom).
    #[arg(long, default_value_t = 150.0, allow_negative_numbers = true)]
    length_u: f64,
    /// Lv [m] (custom).
    #[arg(long, default_value_t = 150.0, allow_negative_numbers = true)]
    length_v: f64,
    /// Lw [m] (custom).
    #[arg(long, default_value_t = 150.0, allow_negative_numbers = true)]
    length_w: f64,
    /// Convention of the custom lengths: mil-f-8785c or mil-hdbk-1797 (v, w halved).
    #[arg(long, default_value = "mil-f-8785c")]
    length_convention: String,
    /// Dryden filter: constant (UDRYD1), varying (UDRYD2, V(t)), discrete (exact), or
    /// another tool's form: hdbk-1797-discrete, jsbsim-tustin, forward-euler
    /// (docs/generators.md).
    #[arg(long, default_value = "constant")]
    filter: String,
    /// Noise: held (every --noise-dt, variance 1/noise_dt), per-step (N(0,1) per
    /// accepted step, historical), per-step-scaled (variance 1/h).
    #[arg(long, default_value = "held")]
    noise: String,
    /// Noise sample time [s] (held noise and the discrete filter).
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    noise_dt: f64,
    /// Spectrum: dryden, or von-karman (MIL-F-8785C, realised by an order-5 rational
    /// fit within 1.5 % of the exact spectrum for Omega L 0.01..1000; every noise mode,
    /// the constant, varying and discrete filters; docs/turbulence-von-karman.md).
    #[arg(long, default_value = "dryden")]
    spectrum: String,
    /// Rotational gusts p_g, q_g, r_g of MIL-F-8785C (the aerodynamics see p - p_g,
    /// q - q_g, r - r_g; every noise mode, the constant, varying and discrete filters;
    /// docs/rotational-gusts.md).
    #[arg(long)]
    rotational: bool,
    /// Filter initial state: auto (the stationary state of the process as made: of the
    /// held noise, or of the per-step noise at a fixed step; zero for per-step noise with
    /// adaptive steps, which has no stationary state), stationary or zero.
    #[arg(long, default_value = "auto")]
    start: String,
    /// Seed of the noise streams.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replicate index (selects the streams under the seed).
    #[arg(long, default_value_t = 0)]
    replicate: u64,
    /// Control input, repeatable: CONTROL:block|ramp:amplitude=A,start=T0,duration=T
    /// (CONTROL: elevator, aileron, rudder, flaps [rad], rpm [RPM], pz [inHg]).
    #[arg(long = "input")]
    inputs: Vec<String>,
    /// Discrete gust, repeatable: u|v|w:1-cos:amplitude=A,start=T0,duration=T [m/s, s].
    #[arg(long = "gust")]
    gusts: Vec<String>,
    /// Output rate [Hz].
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    output_rate: f64,
    /// Parquet file for the time series.
    #[arg(long, default_value = "run.parquet")]
    out: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Fix states at their initial values, comma-separated: V, alpha, beta, p, q, r,
    /// psi, theta, phi, xe, ye, H (their derivatives are zero for the whole run), e.g.
    /// beta,p,r,phi,psi,ye for longitudinal-only flight.
    #[arg(long, value_name = "STATE[,STATE...]")]
    fix: Option<String>,
    /// Start from the states and inputs of FILE (written by `beaver-mc trim --json`, or
    /// edited by hand) without trimming; not with the trim flags.
    #[arg(long, value_name = "FILE", conflicts_with_all = OP_FLAGS)]
    initial: Option<PathBuf>,
    /// Aircraft model: nonlinear, or linear (dx/dt = A dx + B du over all 12 states and
    /// 12 inputs at the trim, written as totals trim + delta; nx, ny, nz, gamma through
    /// C and D; xe and ye of a linear run are trim + delta without the steady motion
    /// along the path, not meaningful positions).
    #[arg(long, default_value = "nonlinear")]
    model: String,
    /// Close the loop with the controller of FILE (a `[controller]` table, the keys of a
    /// campaign's section): loops, actuators; refused when the closed loop is unstable
    /// at the trim.
    #[arg(long, value_name = "FILE")]
    controller: Option<PathBuf>,
}

/// The operating-point flags, which `--initial` replaces (their ids are the library's
/// setting names).
const OP_FLAGS: &[&str] = beaver_mc::sim::settings::OP_KEYS;

/// The library's run settings from the flags (the same as the Python package's
/// `simulate(**settings)` makes).
pub fn settings(a: &SimArgs) -> SimSettings {
    let mut s = SimSettings::default();
    s.op = a.op.settings();
    s.duration = a.duration;
    s.integrator = a.integrator.clone();
    s.rtol = a.rtol;
    s.atol = a.atol;
    s.min_step = a.min_step;
    s.max_step = a.max_step;
    s.step = a.step;
    s.initial_step = a.initial_step;
    s.min_step_policy = a.min_step_policy.clone();
    s.turbulence = a.turbulence.clone();
    s.sigma_mps = [a.sigma_u, a.sigma_v, a.sigma_w];
    s.length_m = [a.length_u, a.length_v, a.length_w];
    s.length_convention = a.length_convention.clone();
    s.filter = a.filter.clone();
    s.noise = a.noise.clone();
    s.noise_dt = a.noise_dt;
    s.spectrum = a.spectrum.clone();
    s.rotational = a.rotational;
    s.start = a.start.clone();
    s.seed = a.seed;
    s.replicate = a.replicate;
    s.inputs = a.inputs.clone();
    s.gusts = a.gusts.clone();
    s.output_rate = a.output_rate;
    s.fix = a.fix.clone();
    s.initial = a.initial.clone();
    s.model = a.model.clone();
    s.controller = a.controller.clone();
    s
}

/// Build the library's run spec from the flags.
pub fn run_spec(a: &SimArgs) -> Result<RunSpec> {
    Ok(settings(a).run_spec()?)
}

/// Run `simulate`.
pub fn run_simulate(a: &SimArgs) -> Result<bool> {
    let spec = run_spec(a)?;
    let out = simulate(&spec)?;
    if out.status == beaver_mc::sim::Status::TrimFailed {
        // Bad input, as `beaver-mc trim` says of the same point: no file is written.
        anyhow::bail!("{}", out.message);
    }
    write_run(&a.out, &spec, &out).with_context(|| format!("writing {}", a.out.display()))?;
    let st = out.stats;
    let mut gusts = vec![];
    if let Some(t) = &spec.turbulence {
        for ax in Axis::ALL {
            let name = beaver_mc::sim::GUST_CHANNELS[ax.index()];
            let x = out.channel(name).unwrap_or(&[]);
            let ms = if x.is_empty() {
                f64::NAN
            } else {
                x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64
            };
            let s2 = t.params.sigma()[ax.index()].powi(2);
            gusts.push((name, ms, s2));
        }
    }
    if a.json {
        let g: Vec<_> = gusts.iter().map(|(n, ms, s2)| serde_json::json!({"channel": n, "mean_square": ms, "sigma_squared": s2})).collect();
        outln!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "status": out.status.name(), "message": out.message, "t_end_s": out.t_end_s,
                "stats": st, "gusts": g, "out": a.out.display().to_string(),
                "saturated_fraction": out.control.as_ref().map(|c| c.saturated_fraction),
                "rows": out.channels[0].len(),
            }))?
        );
    } else {
        outln!(
            "status      {}{}",
            out.status.name(),
            if out.message.is_empty() {
                String::new()
            } else {
                format!(" ({})", out.message)
            }
        );
        outln!("t_end       {:.4} s of {} s", out.t_end_s, spec.duration_s);
        outln!(
            "solver      {}: {} steps, {} rejected, {} rhs evaluations, {} clamped at min_step, h in [{:.3e}, {:.3e}] s",
            spec.integrator.method, st.steps, st.rejected, st.rhs_evals, st.clamped_min_step, st.h_min, st.h_max
        );
        if let Some(c) = &out.control {
            outln!(
                "controller  {} channels recorded ({}); actuators at a limit {:.4} of the time",
                c.names.len(),
                c.names.join(" "),
                c.saturated_fraction
            );
        }
        for (n, ms, s2) in &gusts {
            outln!("{n:<11} mean square {ms:.4} (m/s)^2 vs sigma^2 {s2:.4} (ratio {:.3}; one run, see `run` for ensembles)", ms / s2);
        }
        outln!(
            "wrote       {} ({} rows x {} channels)",
            a.out.display(),
            out.channels[0].len(),
            out.channels.len()
        );
    }
    Ok(out.status == beaver_mc::sim::Status::Completed)
}
