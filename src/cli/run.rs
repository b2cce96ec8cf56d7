//! `beaver-mc run`: a campaign to a Parquet dataset.

use anyhow::{Context, Result};
use beaver_mc::campaign::{execute, Campaign, ExecOptions, Observer, Shard, Summary};
use beaver_mc::sim::Status;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Campaign file (TOML), e.g. campaigns/quick.toml.
    spec: PathBuf,
    /// Dataset folder (runs/, psd/, timeseries/, manifest.json).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Worker threads (default: all cores; `SLURM_CPUS_PER_TASK` when set).
    #[arg(long)]
    threads: Option<usize>,
    /// Run only the blocks of shard I of N (I from 0 to N−1), e.g. 2/8.
    #[arg(long)]
    shard: Option<String>,
    /// Continue a dataset: verify its committed blocks (a damaged one is redone), take
    /// over the claims of dead processes, run its uncommitted blocks (same spec required).
    #[arg(long)]
    resume: bool,
    /// Print the expanded cells and run count, run nothing.
    #[arg(long)]
    dry_run: bool,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
    /// When the dataset is complete, also analyse it (DIR/stats/) and write the report
    /// (DIR/report/index.html), as `beaver-mc report DIR` does.
    #[arg(long)]
    pub report: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

struct Progress {
    bar: Option<ProgressBar>,
    done: AtomicU64,
    failed: AtomicU64,
    total: u64,
    start: Instant,
    last_line: std::sync::Mutex<Instant>,
    quiet: bool,
}

impl Observer for Progress {
    fn run_done(&self, status: Status) {
        let n = self.done.fetch_add(1, Ordering::SeqCst) + 1;
        if status != Status::Completed {
            self.failed.fetch_add(1, Ordering::SeqCst);
        }
        if let Some(b) = &self.bar {
            b.inc(1);
        } else if !self.quiet {
            let mut last = self.last_line.lock().expect("lock");
            if last.elapsed().as_secs_f64() >= 5.0 || n == self.total {
                *last = Instant::now();
                let rate = n as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
                let eta = (self.total - n) as f64 / rate.max(1e-9);
                errln!(
                    "progress: {n}/{} runs, {rate:.1} runs/s, ETA {eta:.0} s, {} failed",
                    self.total,
                    self.failed.load(Ordering::SeqCst)
                );
            }
        }
    }
}

/// Most worker threads `--threads` takes (the pool is also never larger than the runs
/// to make).
const MAX_THREADS: usize = 1024;

/// Run `run`. Returns the process exit code.
pub fn run_run(a: &RunArgs) -> Result<u8> {
    let c = Campaign::load(&a.spec)?;
    if a.dry_run {
        print_dry_run(&c, a.json)?;
        return Ok(0);
    }
    let shard = shard_of(a)?;
    if let Some(n) = a.threads {
        if !(1..=MAX_THREADS).contains(&n) {
            anyhow::bail!("invalid --threads: must be in 1..={MAX_THREADS}, got {n}");
        }
    }
    // Slurm's CPU count, when set, must be one (a value that is not is refused rather
    // than silently replaced by every core of the node).
    let slurm_cpus = match std::env::var("SLURM_CPUS_PER_TASK").ok().filter(|_| a.threads.is_none()) {
        Some(s) => match s.trim().parse::<usize>() {
            Ok(n) if (1..=MAX_THREADS).contains(&n) => Some(n),
            _ => anyhow::bail!(
                "invalid SLURM_CPUS_PER_TASK={s:?}: expected a whole number of CPUs in 1..={MAX_THREADS} (or --threads N)"
            ),
        },
        None => None,
    };
    let threads = a.threads.or(slurm_cpus);
    let stop = interrupt_flag();
    let mine = c.shard_runs(shard);
    let bar = (!a.quiet && std::io::stderr().is_terminal()).then(|| {
        let b = ProgressBar::new(mine);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {per_sec}  ETA {eta}")
                .expect("template"),
        );
        b
    });
    let progress = Progress {
        bar,
        done: AtomicU64::new(0),
        failed: AtomicU64::new(0),
        total: mine,
        start: Instant::now(),
        last_line: std::sync::Mutex::new(Instant::now()),
        quiet: a.quiet,
    };
    let opts = ExecOptions::new(&a.out)
        .threads(threads)
        .shard(shard)
        .stop(Some(&stop))
        .observer(Some(&progress))
        .resume(a.resume);
    let s = execute(&c, &opts)?;
    if let Some(b) = &progress.bar {
        b.finish_and_clear();
    }
    let elapsed = progress.start.elapsed().as_secs_f64();
    print_summary(a, &c, &s, shard, elapsed)?;
    if a.report && !s.interrupted {
        report_after_run(a, &s)?;
    }
    if s.interrupted {
        errln!(
            "interrupted: {} of {} blocks committed; run again with --resume",
            s.dataset_blocks_committed,
            s.dataset_blocks_total
        );
        return Ok(130);
    }
    // Blocks of this shard still uncommitted (held by processes that look alive) are
    // not a success.
    let uncommitted = if shard.count == 1 {
        s.dataset_blocks_total - s.dataset_blocks_committed
    } else {
        s.blocks_held_elsewhere
    };
    if uncommitted > 0 {
        errln!(
            "incomplete: {uncommitted} blocks of this shard are not committed (claimed by other processes that are alive, in {}/_claims/); run again with --resume once they end",
            a.out.display()
        );
        return Ok(1);
    }
    Ok(if s.failed() > 0 { 1 } else { 0 })
}

/// The shard to run: `--shard`, else inside a Slurm job array the environment's (task
/// ids counted from SLURM_ARRAY_TASK_MIN, 0 for the scripts `beaver-mc slurm` writes),
/// else the whole campaign.
fn shard_of(a: &RunArgs) -> Result<Shard> {
    Ok(
        match (
            &a.shard,
            std::env::var("SLURM_ARRAY_TASK_ID"),
            std::env::var("SLURM_ARRAY_TASK_COUNT"),
        ) {
            (Some(s), _, _) => s.parse::<Shard>()?,
            (None, Ok(i), Ok(n)) => {
                let min: u64 = std::env::var("SLURM_ARRAY_TASK_MIN")
                    .ok()
                    .and_then(|m| m.parse().ok())
                    .unwrap_or(0);
                let i: u64 = i
                    .parse()
                    .with_context(|| format!("SLURM_ARRAY_TASK_ID={i} is not a task id"))?;
                format!("{}/{n}", i.saturating_sub(min)).parse::<Shard>()?
            }
            _ => Shard::default(),
        },
    )
}

/// The flag a first Ctrl-C sets (the runs in progress finish, committed blocks stay); a
/// second one leaves at once.
fn interrupt_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let _ = ctrlc::set_handler(move || {
        if s.swap(true, Ordering::SeqCst) {
            std::process::exit(130); // second Ctrl-C: leave now (committed blocks are safe)
        }
        errln!("\ninterrupt: finishing the runs in progress; committed blocks stay (run again with --resume)");
    });
    stop
}

/// `--report`: analyse and report the dataset when every block is committed (else say
/// why not: other shards are still to run).
fn report_after_run(a: &RunArgs, s: &beaver_mc::campaign::executor::Summary) -> Result<()> {
    if s.dataset_blocks_committed == s.dataset_blocks_total {
        let (an, files) = beaver_mc::analysis::analyze_and_report(
            &a.out,
            &Default::default(),
            Some(&a.out.join("stats")),
            &a.out.join("report"),
        )?;
        if !a.json {
            outln!(
                "  statistics: gusts {}, response vs linear model {} (informative); report: {} ({} files)",
                if an.pass { "PASS" } else { "FAIL" },
                if an.pass_response { "PASS" } else { "FAIL" },
                a.out.join("report/index.html").display(),
                files.len()
            );
        }
    } else if !a.json {
        outln!(
            "  report: not written, {}/{} blocks committed (the other shards are still to run)",
            s.dataset_blocks_committed,
            s.dataset_blocks_total
        );
    }
    Ok(())
}

fn print_dry_run(c: &Campaign, json: bool) -> Result<()> {
    // Every operating point is trimmed here as it would be before a run (an error names
    // the cell that cannot be).
    let (_, trims) = c.trims()?;
    if json {
        outln!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"name": c.spec.campaign.name, "cells": c.cells, "n_cells": c.n_cells(), "replicates": c.spec.campaign.replicates, "n_runs": c.n_runs(), "n_blocks": c.n_blocks(), "spec_sha256": c.sha256, "trims": trims})
            )?
        );
        return Ok(());
    }
    outln!(
        "campaign '{}': {} cells x {} replicates = {} runs in {} blocks of {}",
        c.spec.campaign.name,
        c.n_cells(),
        c.spec.campaign.replicates,
        c.n_runs(),
        c.n_blocks(),
        c.block_size()
    );
    outln!("trims: {trims} operating points, all trimmed");
    // Names as &str: the enums' Display writes without padding.
    let vk = c.cells.iter().any(|cell| !cell.spectrum.is_dryden());
    let spectrum = |name: &str| {
        if vk {
            format!(" {name:>10}")
        } else {
            String::new()
        }
    };
    outln!(
        "{:>5} {:>6} {:>8} {:>9} {:>18} {:>15} {:>9} {:>13} {:>9} {:>9}{}",
        "cell",
        "V",
        "H",
        "turb",
        "filter",
        "noise",
        "noise_dt",
        "method",
        "min_step",
        "step",
        spectrum("spectrum")
    );
    for cell in &c.cells {
        outln!(
            "{:>5} {:>6} {:>8} {:>9} {:>18} {:>15} {:>9} {:>13} {:>9} {:>9}{}",
            cell.cell_index,
            cell.speed_mps,
            cell.altitude_m,
            cell.turbulence.name(),
            cell.filter.name(),
            cell.noise.name(),
            cell.noise_dt_s,
            cell.integrator.name(),
            cell.min_step_s,
            cell.step_s,
            spectrum(cell.spectrum.name())
        );
    }
    Ok(())
}

/// The execution's summary: JSON, or the lines a user reads.
fn print_summary(a: &RunArgs, c: &Campaign, s: &Summary, shard: Shard, elapsed: f64) -> Result<()> {
    if a.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"summary": s, "elapsed_s": elapsed, "out": a.out})
            )?
        );
    } else {
        let ran: u64 = s.runs_by_status.values().sum();
        outln!(
            "{}: {ran} runs in {} blocks in {elapsed:.1} s ({:.1} runs/s); {} blocks already committed; shard {}/{}",
            c.spec.campaign.name,
            s.blocks_run,
            ran as f64 / elapsed.max(1e-9),
            s.blocks_skipped,
            shard.index,
            shard.count
        );
        outln!(
            "  this process: {}; trims: {} for {} cells",
            beaver_mc::sim::status_counts_text(&s.runs_by_status),
            s.trims_computed,
            c.n_cells()
        );
        if s.parallel_wall_s > 0.0 && s.blocks_run > 0 {
            outln!(
                "  workers: {} threads, busy {:.2} of {} over {:.2} s ({:.0} %)",
                s.threads,
                s.busy_s / s.parallel_wall_s,
                s.threads,
                s.parallel_wall_s,
                100.0 * s.busy_s / (s.threads as f64 * s.parallel_wall_s)
            );
        }
        outln!(
            "  dataset {}: {}/{} blocks committed, runs {}",
            a.out.display(),
            s.dataset_blocks_committed,
            s.dataset_blocks_total,
            beaver_mc::sim::status_counts_text(&s.dataset_runs_by_status)
        );
        if s.failed() > 0 {
            outln!(
                "  {} runs did not complete (status and message in runs/)",
                s.failed()
            );
        }
        for (b, why) in &s.blocks_redone {
            outln!("  block {b} was damaged and is redone: {why}");
        }
        if s.blocks_held_elsewhere > 0 {
            outln!(
                "  {} blocks of this shard are being run by another live process (their claims in _claims/)",
                s.blocks_held_elsewhere
            );
        }
    }
    Ok(())
}
