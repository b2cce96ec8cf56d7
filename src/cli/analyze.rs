//! `beaver-mc analyze`: ensemble statistics and verdicts of a campaign dataset.

use anyhow::Result;
use beaver_mc::campaign::analyze::{analyze, write_stats, AnalyzeOptions};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// Dataset folder written by `beaver-mc run`.
    dir: PathBuf,
    /// Analyse even when some blocks are not committed yet.
    #[arg(long)]
    allow_partial: bool,
    /// Print the whole analysis as JSON.
    #[arg(long)]
    json: bool,
}

/// Run `analyze`; exit code 0 when every applicable verdict passes, 1 otherwise.
pub fn run_analyze(a: &AnalyzeArgs) -> Result<u8> {
    let an = analyze(
        &a.dir,
        &AnalyzeOptions {
            allow_partial: a.allow_partial,
            ..Default::default()
        },
    )?;
    write_stats(&a.dir, &an)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&an)?);
    } else {
        println!(
            "campaign '{}': {}/{} blocks, runs {:?} (non-completed runs are excluded and counted)",
            an.name, an.blocks[0], an.blocks[1], an.runs_by_status
        );
        println!(
            "{:>4} {:<7} {:>4} {:>4} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7}  verdict",
            "cell",
            "channel",
            "runs",
            "excl",
            "var-1",
            "mean/s",
            "bandpow",
            "logbias",
            "worstsub",
            "cover"
        );
        for r in &an.results {
            match &r.verdict {
                Some(v) => {
                    let g = |n: &str| {
                        v.checks
                            .iter()
                            .find(|c| c.name == n)
                            .map_or(f64::NAN, |c| c.value)
                    };
                    let worst = v
                        .checks
                        .iter()
                        .filter(|c| c.name.starts_with("log_bias_sub"))
                        .map(|c| c.value)
                        .fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
                    let failed: Vec<&str> = v
                        .checks
                        .iter()
                        .filter(|c| !c.pass)
                        .map(|c| c.name.as_str())
                        .collect();
                    println!(
                        "{:>4} {:<7} {:>4} {:>4} {:>+8.4} {:>+8.4} {:>+8.4} {:>+8.4} {:>+8.4} {:>7.3}  {}",
                        r.cell_index,
                        r.channel,
                        r.n_runs,
                        r.n_excluded,
                        g("variance_ratio"),
                        g("mean_over_sigma"),
                        g("band_power"),
                        g("log_bias"),
                        worst,
                        g("coverage"),
                        if v.pass { "PASS".to_string() } else { format!("FAIL ({})", failed.join(", ")) }
                    );
                }
                None => println!(
                    "{:>4} {:<7} {:>4} {:>4}  n/a: {} (mean square / sigma^2 = {:.4})",
                    r.cell_index,
                    r.channel,
                    r.n_runs,
                    r.n_excluded,
                    r.note,
                    r.variance_ratio_observed
                ),
            }
        }
        println!(
            "overall: {}  (wrote {}/stats/)",
            if an.pass { "PASS" } else { "FAIL" },
            a.dir.display()
        );
    }
    Ok(if an.pass { 0 } else { 1 })
}
