//! Slurm job-array scripts for a campaign (`beaver-mc slurm`).
//!
//! No distribution code of our own: array task i of N runs
//! `beaver-mc run SPEC --out DIR --resume --shard i/N` (i from `SLURM_ARRAY_TASK_ID`, N
//! written into the script so a re-submitted subset keeps its shards) with the threads
//! from `SLURM_CPUS_PER_TASK`; blocks are committed atomically into the one shared dataset
//! folder, so a failed or pre-empted task is simply submitted again. A second job,
//! dependent on the whole array (`afterany`), runs `analyze` and `report`; `analyze`
//! refuses a dataset with uncommitted blocks, naming them, so a missing task shows there.

use super::Campaign;
/// Most CPUs per task a script asks for: the most worker threads `beaver-mc run` takes.
pub const MAX_CPUS_PER_TASK: u32 = 1024;

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// What the scripts are made of.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// The campaign file the tasks read (a frozen copy inside the dataset folder).
    pub spec: PathBuf,
    /// Dataset folder (absolute).
    pub out: PathBuf,
    /// Array tasks (shards).
    pub tasks: u64,
    /// Partition (`--partition`), if any.
    pub partition: Option<String>,
    /// Wall-time limit per task (`--time`), Slurm syntax.
    pub time: Option<String>,
    /// CPUs per task (threads of each `run`).
    pub cpus_per_task: u32,
    /// The `beaver-mc` executable the tasks run.
    pub binary: PathBuf,
}

/// The two batch scripts.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmScripts {
    /// The job array.
    pub run: String,
    /// The dependent analyze + report job.
    pub analyze: String,
}

/// Quote for a POSIX shell (single quotes; embedded ones closed, escaped, reopened).
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn path_str(p: &Path) -> Result<&str> {
    p.to_str()
        .ok_or_else(|| Error::invalid("slurm", format!("{}: path is not UTF-8", p.display())))
}

/// Validate a Slurm time limit: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS.
pub fn check_time(t: &str) -> Result<()> {
    let bad = || {
        Error::invalid(
            "--time",
            format!("'{t}' is not a Slurm time limit (minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS)"),
        )
    };
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let num = |s: &str| !s.is_empty() && s.len() <= 4 && s.bytes().all(|b| b.is_ascii_digit());
    if days.is_some_and(|d| !num(d)) {
        return Err(bad());
    }
    let parts: Vec<&str> = rest.split(':').collect();
    if parts.is_empty() || parts.len() > 3 || !parts.iter().all(|p| num(p)) {
        return Err(bad());
    }
    // Without days, two parts are MM:SS; seconds and minutes (after the first) < 60.
    if parts
        .iter()
        .skip(1)
        .any(|p| p.parse::<u32>().unwrap_or(99) >= 60)
    {
        return Err(bad());
    }
    Ok(())
}

/// The batch scripts for campaign `c`.
pub fn scripts(c: &Campaign, o: &SlurmOptions) -> Result<SlurmScripts> {
    let n_blocks = c.n_blocks();
    check_options(o, n_blocks)?;
    let name = job_name(&c.spec.campaign.name);
    let logs = o.out.join("slurm/logs");
    let (bin, spec, out, logs) = (
        shell_quote(path_str(&o.binary)?),
        shell_quote(path_str(&o.spec)?),
        shell_quote(path_str(&o.out)?),
        path_str(&logs)?.to_string(),
    );
    if logs.contains(char::is_whitespace) {
        return Err(Error::invalid(
            "--out",
            format!("{logs}: #SBATCH --output cannot take a path with spaces"),
        ));
    }
    let mut head = String::new();
    if let Some(p) = &o.partition {
        head.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &o.time {
        head.push_str(&format!("#SBATCH --time={t}\n"));
    }
    let provenance = format!(
        "# Written by beaver-mc {} (git {}) for campaign '{}': {} runs in {n_blocks} blocks,\n# {} array tasks (shards), CPUs per task: {}.",
        env!("CARGO_PKG_VERSION"),
        env!("BEAVER_MC_GIT_COMMIT"),
        c.spec.campaign.name,
        c.n_runs(),
        o.tasks,
        o.cpus_per_task
    );
    let run = format!(
        r#"#!/bin/bash
#SBATCH --job-name=bmc-{name}
#SBATCH --array=0-{last}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task={cpus}
{head}#SBATCH --output={logs}/run-%A_%a.out
#SBATCH --open-mode=append
#SBATCH --requeue
{provenance}
# Each task runs shard $SLURM_ARRAY_TASK_ID/{tasks} with $SLURM_CPUS_PER_TASK threads (the
# shard count is written here, not taken from SLURM_ARRAY_TASK_COUNT, so that a subset
# re-submitted with --array keeps its shards). Committed blocks are never re-run, so
# re-submitting a failed or pre-empted task is safe:  sbatch --array=<ids> {script}
set -u
{bin} run {spec} --out {out} --resume --quiet --shard "$SLURM_ARRAY_TASK_ID/{tasks}"
rc=$?
# 1 = some runs did not complete: recorded with their status in runs/, not a task failure.
if [ "$rc" -eq 1 ]; then exit 0; fi
exit "$rc"
"#,
        last = o.tasks - 1,
        cpus = o.cpus_per_task,
        tasks = o.tasks,
        script = shell_quote(path_str(&o.out.join("slurm/run.sbatch"))?),
    );
    let analyze = format!(
        r#"#!/bin/bash
#SBATCH --job-name=bmc-{name}-analyze
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
{head}#SBATCH --output={logs}/analyze-%j.out
{provenance}
# Submitted with --dependency=afterany on the array: it runs when every task has ended.
# analyze refuses (exit 2) a dataset with uncommitted blocks; re-submit the failed tasks,
# then this script again. Exit status: 0 all verdicts pass, 1 some fail, 2 error.
set -u
{bin} analyze {out}
rc=$?
if [ "$rc" -ne 2 ]; then {bin} report {out} || true; fi
exit "$rc"
"#
    );
    Ok(SlurmScripts { run, analyze })
}

/// The options' own checks: tasks (1 … the campaign's `n_blocks`, the shard unit),
/// CPUs per task, the time limit's syntax, the partition's name.
fn check_options(o: &SlurmOptions, n_blocks: u64) -> Result<()> {
    if o.tasks == 0 {
        return Err(Error::invalid("--tasks", "must be at least 1"));
    }
    if o.tasks > n_blocks {
        return Err(Error::invalid(
            "--tasks",
            format!(
                "{} tasks for {n_blocks} blocks (the shard unit): at most {n_blocks} tasks have work; lower --tasks or campaign.block_size",
                o.tasks
            ),
        ));
    }
    if !(1..=MAX_CPUS_PER_TASK).contains(&o.cpus_per_task) {
        return Err(Error::invalid(
            "--cpus-per-task",
            format!(
                "must be within 1..={MAX_CPUS_PER_TASK} (the most threads a run takes), got {}",
                o.cpus_per_task
            ),
        ));
    }
    if let Some(t) = &o.time {
        check_time(t)?;
    }
    if let Some(p) = &o.partition {
        if p.is_empty()
            || !p
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || "_-.,".contains(ch))
        {
            return Err(Error::invalid(
                "--partition",
                format!("'{p}' is not a partition name (letters, digits, _ - . ,)"),
            ));
        }
    }
    Ok(())
}

/// The campaign's name as a job name: letters, digits, `-` and `_`, anything else `_`.
fn job_name(campaign: &str) -> String {
    campaign
        .chars()
        .map(|ch| {
            if ch.is_ascii_alphanumeric() || ch == '-' || ch == '_' {
                ch
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits() {
        for ok in ["30", "10:00", "01:30:00", "2-12", "2-12:30", "2-12:30:00"] {
            assert!(check_time(ok).is_ok(), "{ok}");
        }
        for bad in [
            "", "1h", "1:2:3:4", "10:75", "-5", "a-1", "1:30:61", "01:30;rm",
        ] {
            assert!(check_time(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn quoting() {
        assert_eq!(shell_quote("/a b/c"), "'/a b/c'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
    }
}
