//! `beaver-mc slurm`: a campaign as a Slurm job array plus a dependent analyze job.

use anyhow::{bail, Context, Result};
use beaver_mc::campaign::slurm::{scripts, SlurmOptions};
use beaver_mc::campaign::Campaign;
use clap::Args;
use std::path::PathBuf;
use std::process::Command;

/// Arguments of `slurm`.
#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// Campaign file (TOML).
    spec: PathBuf,
    /// Dataset folder, shared by every task (on a file system all nodes see).
    #[arg(long)]
    out: PathBuf,
    /// Array tasks (shards); at most the campaign's number of blocks.
    #[arg(long)]
    tasks: u64,
    /// Partition to submit to (default: the cluster's default partition).
    #[arg(long)]
    partition: Option<String>,
    /// Wall-time limit per task, Slurm syntax (e.g. 01:00:00, 2-00:00:00).
    #[arg(long)]
    time: Option<String>,
    /// CPUs per task = threads of each task's run.
    #[arg(long, default_value_t = 1)]
    cpus_per_task: u32,
    /// The beaver-mc executable the tasks run [default: this one].
    #[arg(long)]
    binary: Option<PathBuf>,
    /// Submit both jobs with sbatch (the analyze job depends on the whole array) and
    /// print their job ids.
    #[arg(long)]
    submit: bool,
}

/// `p` as one word of a POSIX shell: in single quotes, a quote inside as `'\''`.
fn shell_quoted(p: &std::path::Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

fn absolute(p: &std::path::Path) -> Result<PathBuf> {
    Ok(if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()?.join(p)
    })
}

fn sbatch(args: &[&str]) -> Result<String> {
    let o = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .context("running sbatch (is Slurm installed and on PATH?)")?;
    if !o.status.success() {
        bail!(
            "sbatch {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        );
    }
    // --parsable prints "jobid" or "jobid;cluster".
    let out = String::from_utf8_lossy(&o.stdout);
    let id = out.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        bail!("sbatch printed no job id: '{}'", out.trim());
    }
    Ok(id)
}

/// Run `slurm`: write DIR/slurm/{spec copy, run.sbatch, analyze.sbatch}; submit when asked.
pub fn run_slurm(a: &SlurmArgs) -> Result<u8> {
    let c = Campaign::load(&a.spec)?;
    let out = absolute(&a.out)?;
    // A folder of another campaign is refused now, not by every task later.
    c.check_out(&out)?;
    let dir = out.join("slurm");
    // A frozen copy of the spec: re-submitted tasks read exactly what the first ones did.
    let spec_copy = dir.join(
        a.spec
            .file_name()
            .map(|n| n.to_os_string())
            .unwrap_or_else(|| "campaign.toml".into()),
    );
    let binary = match &a.binary {
        Some(b) => absolute(b)?,
        None => std::env::current_exe()?.canonicalize()?,
    };
    let s = scripts(
        &c,
        &SlurmOptions {
            spec: spec_copy.clone(),
            out: out.clone(),
            tasks: a.tasks,
            partition: a.partition.clone(),
            time: a.time.clone(),
            cpus_per_task: a.cpus_per_task,
            binary,
        },
    )?;
    // Everything validated: now write (nothing is written for a bad request).
    std::fs::create_dir_all(dir.join("logs"))
        .with_context(|| format!("creating {}", dir.join("logs").display()))?;
    beaver_mc::dataset::parquet::write_atomic(&spec_copy, c.raw.as_bytes())?;
    let (run_path, an_path) = (dir.join("run.sbatch"), dir.join("analyze.sbatch"));
    beaver_mc::dataset::parquet::write_atomic(&run_path, s.run.as_bytes())?;
    beaver_mc::dataset::parquet::write_atomic(&an_path, s.analyze.as_bytes())?;
    outln!(
        "wrote {} ({} tasks) and {}",
        run_path.display(),
        a.tasks,
        an_path.display()
    );
    if !a.submit {
        outln!(
            "submit with:  jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:$jid {}",
            shell_quoted(&run_path),
            shell_quoted(&an_path)
        );
        return Ok(0);
    }
    let run_id = sbatch(&[run_path.to_str().context("non-UTF-8 path")?])?;
    let dep = format!("--dependency=afterany:{run_id}");
    let an_id = sbatch(&[&dep, an_path.to_str().context("non-UTF-8 path")?])?;
    let jobs = serde_json::json!({"array_job": run_id, "analyze_job": an_id, "tasks": a.tasks});
    beaver_mc::dataset::parquet::write_atomic(
        &dir.join("jobs.json"),
        serde_json::to_string_pretty(&jobs)?.as_bytes(),
    )?;
    outln!(
        "submitted array job {run_id} ({} tasks) and analyze job {an_id} (afterany:{run_id})",
        a.tasks
    );
    outln!(
        "watch: squeue -j {run_id},{an_id}; logs in {}",
        dir.join("logs").display()
    );
    Ok(0)
}
