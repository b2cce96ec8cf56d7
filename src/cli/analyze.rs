//! `beaver-mc analyze`: ensemble statistics and verdicts of a campaign dataset.

use anyhow::Result;
use beaver_mc::analysis::{analyze, write_stats, AnalyzeOptions, VerdictKind};
use clap::Args;
use std::path::{Path, PathBuf};

/// Where the stats tables go, and whether the dataset is verified first (shared by
/// `analyze` and `report`).
#[derive(Debug, Args)]
pub struct StatsArgs {
    /// Write the stats tables (verdicts.parquet, ensemble_psd.parquet, departures.parquet) into this folder
    /// instead of DIR/stats/ (e.g. for a read-only dataset).
    #[arg(long, conflicts_with = "no_stats")]
    stats_out: Option<PathBuf>,
    /// Write no stats tables (print only).
    #[arg(long)]
    no_stats: bool,
    /// Skip the integrity check (by default every part's size and SHA-256 are checked
    /// against its block's marker and a damaged dataset is refused, exit 2).
    #[arg(long)]
    pub no_verify: bool,
}

impl StatsArgs {
    /// The folder the stats tables go to, if any.
    pub fn stats_dir(&self, dir: &Path) -> Option<PathBuf> {
        if self.no_stats {
            return None;
        }
        Some(self.stats_out.clone().unwrap_or_else(|| dir.join("stats")))
    }
}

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
    /// Let the aircraft-response verdicts (nonlinear model vs its linear prediction)
    /// decide the exit status too; by default they are reported only, because the
    /// nonlinear aircraft legitimately departs from its linearisation at second order.
    #[arg(long)]
    gate_response: bool,
    #[command(flatten)]
    stats: StatsArgs,
}

/// Run `analyze`; exit code 0 when every applicable verdict passes, 1 otherwise.
pub fn run_analyze(a: &AnalyzeArgs) -> Result<u8> {
    let stats = a.stats.stats_dir(&a.dir);
    if let Some(s) = &stats {
        beaver_mc::dataset::integrity::refuse_output_inside(&a.dir, s, "stats-out")?;
    }
    let an = analyze(
        &a.dir,
        &AnalyzeOptions::default()
            .allow_partial(a.allow_partial)
            .gate_response(a.gate_response)
            .no_verify(a.stats.no_verify),
    )?;
    if let Some(s) = &stats {
        write_stats(s, &an)?;
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&an)?);
    } else {
        print_table(&an, a.gate_response, stats.as_deref())?;
    }
    Ok(if an.pass { 0 } else { 1 })
}

/// The verdict table, the reasons a verdict lacks evidence, the overall line.
fn print_table(
    an: &beaver_mc::analysis::Analysis,
    gate_response: bool,
    stats: Option<&Path>,
) -> Result<()> {
    outln!(
        "campaign '{}': {}/{} blocks, runs {} (non-completed runs are excluded and counted)",
        an.name,
        an.blocks[0],
        an.blocks[1],
        beaver_mc::sim::status_counts_text(&an.runs_by_status)
    );
    outln!(
        "{:>4} {:<9} {:>4} {:>4} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7} {:>8}  verdict",
        "cell",
        "channel",
        "runs",
        "excl",
        "var-1",
        "mean/s",
        "bandpow",
        "logbias",
        "worstsub",
        "cover",
        "startup"
    );
    for r in &an.results {
        match &r.verdict {
            Some(v) => print_verdict_row(an, r, v, gate_response)?,
            None if r.variance_ratio_observed.is_finite() => outln!(
                "{:>4} {:<9} {:>4} {:>4}  n/a: {} (mean square / sigma^2 = {:.4})",
                r.cell_index,
                r.channel,
                r.n_runs,
                r.n_excluded,
                r.note,
                r.variance_ratio_observed
            ),
            None => outln!(
                "{:>4} {:<9} {:>4} {:>4}  n/a: {}",
                r.cell_index,
                r.channel,
                r.n_runs,
                r.n_excluded,
                r.note
            ),
        }
    }
    print_departures(an)?;
    print_ungated_linear_cells(an)?;
    for why in &an.lacking_evidence {
        outln!("not a pass: {why}");
    }
    let has_response = an
        .results
        .iter()
        .any(|r| r.kind == VerdictKind::Response && r.verdict.is_some());
    let wrote = stats.map_or("no stats tables written".into(), |s| {
        format!("wrote {}", s.display())
    });
    outln!(
        "overall: {}{}  ({wrote})",
        if an.pass { "PASS" } else { "FAIL" },
        match (has_response, an.pass_response, gate_response) {
            (false, _, _) => "",
            (true, true, _) => "; response vs linear model: PASS",
            (true, false, true) => "; response vs linear model: FAIL",
            (true, false, false) => "; response vs linear model: FAIL (informative)",
        },
    );
    Ok(())
}

/// One judged channel's row: its statistics, verdict and what qualifies it.
fn print_verdict_row(
    an: &beaver_mc::analysis::Analysis,
    r: &beaver_mc::analysis::ChannelResult,
    v: &beaver_mc::stats::ensemble::CellVerdict,
    gate_response: bool,
) -> Result<()> {
    let g = |n: &str| v.value(n);
    let worst = v.worst_sub_band().map_or(f64::NAN, |c| c.value);
    let num = |x: f64| {
        if x.is_finite() {
            format!("{x:+.4}")
        } else {
            "-".into()
        }
    };
    let verdict = if v.pass {
        "PASS".to_string()
    } else {
        format!("FAIL ({})", v.failed().join(", "))
    };
    let gated = an
        .cells
        .get(r.cell_index as usize)
        .is_some_and(beaver_mc::analysis::response_always_gated);
    let info = if r.kind == VerdictKind::Response && !gate_response && !gated {
        " [response: informative]".to_string()
    } else if r.variance_ratio_predicted.is_finite() {
        format!(
            " [effective sigma^2 ratio {:.4}, predicted {:.4}{}]",
            r.variance_ratio_observed,
            r.variance_ratio_predicted,
            if r.informative {
                "; informative: variable steps"
            } else {
                ""
            }
        )
    } else if r.spectrum_fit_max_abs_log.is_finite() {
        format!(
            " [von Karman: filters' max |ln| vs the exact spectrum {:.4}]",
            r.spectrum_fit_max_abs_log
        )
    } else {
        String::new()
    };
    outln!(
        "{:>4} {:<9} {:>4} {:>4} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7.3} {:>8}  {}{}",
        r.cell_index,
        r.channel,
        r.n_runs,
        r.n_excluded,
        num(g("variance_ratio")),
        num(g("mean_over_sigma")),
        num(g("band_power")),
        num(g("log_bias")),
        num(worst),
        g("coverage"),
        num(g("startup")),
        verdict,
        info
    );
    Ok(())
}

/// A linear cell's response verdicts gate; say so where it has none to gate with.
fn print_ungated_linear_cells(an: &beaver_mc::analysis::Analysis) -> Result<()> {
    for c in an
        .cells
        .iter()
        .filter(|c| beaver_mc::analysis::response_always_gated(c))
    {
        let resp: Vec<_> = an
            .results
            .iter()
            .filter(|r| r.cell_index == c.cell_index && r.kind == VerdictKind::Response)
            .collect();
        if !resp.is_empty() && resp.iter().all(|r| r.verdict.is_none()) {
            outln!(
                "note: linear cell {}: no response verdict judged ({}), nothing of it gates",
                c.cell_index,
                resp[0].note
            );
        }
    }
    Ok(())
}

/// Each nonlinear cell's departure from its linear twin (informative).
fn print_departures(an: &beaver_mc::analysis::Analysis) -> Result<()> {
    let Some(first) = an.departures.first() else {
        return Ok(());
    };
    outln!(
        "nonlinear departure from the linear twin ({}; informative):",
        if first.paired {
            "replicates paired on common random numbers"
        } else {
            "independent cells"
        }
    );
    outln!(
        "{:>4} {:>4} {:<9} {:>5} {:>16} {:>9} {:>22} {:>9} {:>9} {:>8}",
        "nl",
        "lin",
        "channel",
        "n",
        "ln var ratio",
        "var ratio",
        "mean nl-lin",
        "psd bias",
        "psd max",
        "at Hz"
    );
    for d in &an.departures {
        outln!(
            "{:>4} {:>4} {:<9} {:>5} {:>+8.4} ± {:<6.4} {:>9.4} {:>+11.3e} ± {:<8.2e} {:>+9.4} {:>9.4} {:>8.3}{}",
            d.nonlinear_cell,
            d.linear_cell,
            d.channel,
            d.n,
            d.log_variance_ratio,
            d.log_variance_ratio_se,
            d.log_variance_ratio.exp(),
            d.mean_difference,
            d.mean_difference_se,
            d.psd_log_bias,
            d.psd_max_abs_log_ratio,
            d.psd_max_at_hz,
            if d.significant { "  significant (99 %)" } else { "" }
        );
    }
    Ok(())
}
