//! `beaver-mc report`: plots and an index.html of a dataset's statistics.

use anyhow::Result;
use beaver_mc::campaign::analyze::{analyze, write_stats, AnalyzeOptions};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Dataset folder written by `beaver-mc run`.
    dir: PathBuf,
    /// Where to write the report [default: DIR/report].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Report even when some blocks are not committed yet.
    #[arg(long)]
    allow_partial: bool,
}

/// Run `report`: analyse (also refreshing DIR/stats/), then write the pictures and
/// index.html. Exit code 0 (a report is written whatever the verdicts).
pub fn run_report(a: &ReportArgs) -> Result<u8> {
    let an = analyze(
        &a.dir,
        &AnalyzeOptions {
            allow_partial: a.allow_partial,
            ..Default::default()
        },
    )?;
    write_stats(&a.dir, &an)?;
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("report"));
    let files = beaver_mc::report::write_report(&an, &out)?;
    println!(
        "wrote {} files; open {}",
        files.len(),
        out.join("index.html").display()
    );
    Ok(0)
}
