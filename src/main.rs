//! `beaver-mc`: command-line front end of the beaver-mc library.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Monte-Carlo Dryden-turbulence engine around the nonlinear FDC DHC-2 Beaver.
///
/// Units: SI and radians everywhere (V m/s, H m, angles rad, rates rad/s); engine
/// speed in RPM and manifold pressure in inch Hg, as the FDC model defines them.
#[derive(Parser)]
#[command(name = "beaver-mc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Exact steady-flight trim (ACTRIM's job): wings-level, zero-sideslip or turning.
    Trim(cli::trim::TrimArgs),
    /// Trim, linearise (A, B, C, D) and identify the classical modes (ACLIN's job).
    Linearize(cli::trim::LinArgs),
    /// One run (OLOOP1/OLOOP2): trim, integrate through Dryden turbulence and/or open-loop
    /// inputs, write a Parquet time series and print a summary.
    Simulate(Box<cli::simulate::SimArgs>),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Trim(a) => cli::trim::run_trim(a).map(|_| true),
        Command::Linearize(a) => cli::trim::run_linearize(a).map(|_| true),
        Command::Simulate(a) => cli::simulate::run_simulate(a),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        // The run itself ended early (diverged, step too small …): reported, status 1.
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {}", format!("{e:#}").replace('\n', " "));
            ExitCode::from(2)
        }
    }
}
