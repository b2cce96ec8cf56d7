//! `beaver-mc report`: plots and an index.html of a dataset's statistics.

use super::analyze::StatsArgs;
use anyhow::Result;
use beaver_mc::analysis::{analyze_and_report, AnalyzeOptions};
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
    #[command(flatten)]
    stats: StatsArgs,
}

/// Run `report`: analyse (also refreshing the stats tables), then write the pictures
/// and index.html. Exit code 0 (a report is written whatever the verdicts).
pub fn run_report(a: &ReportArgs) -> Result<u8> {
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("report"));
    let opts = AnalyzeOptions::default()
        .allow_partial(a.allow_partial)
        .no_verify(a.stats.no_verify);
    let stats = a.stats.stats_dir(&a.dir);
    let (_, files) = analyze_and_report(&a.dir, &opts, stats.as_deref(), &out)?;
    outln!(
        "wrote {} files; open {}",
        files.len(),
        out.join("index.html").display()
    );
    Ok(0)
}
