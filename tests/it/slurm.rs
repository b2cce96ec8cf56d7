//! `beaver-mc slurm` on a real single-node Slurm (started by tests/slurm/single-node.sh;
//! installed by `.ci/run` before the tests, never by `cargo test`). Where Slurm is not
//! installed or cannot start, the test prints `SKIPPED` with the reason to the test
//! output (uncaptured) and passes — unless `BEAVER_REQUIRE_SLURM=1` (set by `.ci/run`),
//! where it fails.

use crate::campaign::content;
use beaver_mc::campaign::Campaign;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const SCRIPT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/slurm/single-node.sh");
const QUICK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/quick.toml");

/// The daemons started for this test; stopped (by their pids) when dropped.
struct SlurmNode {
    state: PathBuf,
    conf: String,
}

impl SlurmNode {
    /// Start, or None (with the reason printed) where Slurm cannot run here; a panic
    /// instead where `BEAVER_REQUIRE_SLURM=1`.
    fn up() -> Option<SlurmNode> {
        let state =
            Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("slurm-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&state);
        let o = Command::new("bash")
            .arg(SCRIPT)
            .arg("up")
            .arg(&state)
            .output()
            .expect("bash");
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        match o.status.code() {
            Some(0) => {}
            Some(3) => {
                assert!(
                    std::env::var_os("BEAVER_REQUIRE_SLURM").is_none_or(|v| v != "1"),
                    "BEAVER_REQUIRE_SLURM=1 and Slurm cannot run here: {err}"
                );
                crate::common::not_exercised(
                    "slurm_job_array_equals_a_local_run",
                    &format!(
                        "SKIPPED: Slurm is not installed or cannot start here: {}",
                        err.trim()
                    ),
                );
                return None;
            }
            _ => panic!("single-node.sh up failed: {err}"),
        }
        let out = String::from_utf8_lossy(&o.stdout);
        let conf = out
            .lines()
            .find_map(|l| l.strip_prefix("SLURM_CONF="))
            .expect("SLURM_CONF line")
            .to_string();
        Some(SlurmNode { state, conf })
    }

    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn sbatch(&self, args: &[&str]) -> String {
        let o = self
            .cmd("sbatch")
            .arg("--parsable")
            .args(args)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "sbatch {args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout)
            .trim()
            .split(';')
            .next()
            .unwrap()
            .to_string()
    }

    /// Wait until none of `jobs` is in the queue any more (bounded).
    fn wait(&self, jobs: &[&str]) {
        let t0 = Instant::now();
        loop {
            let o = self
                .cmd("squeue")
                .args(["-h", "-o", "%i %T %r", "-j", &jobs.join(",")])
                .output()
                .unwrap();
            let q = String::from_utf8_lossy(&o.stdout).to_string();
            if o.status.success() && q.trim().is_empty() {
                return;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(240),
                "jobs {jobs:?} still queued after 240 s:\n{q}"
            );
            std::thread::sleep(Duration::from_millis(300));
        }
    }
}

impl Drop for SlurmNode {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(SCRIPT)
            .arg("down")
            .arg(&self.state)
            .status();
    }
}

fn local_reference(out: &Path) {
    let c = Campaign::load(Path::new(QUICK)).unwrap();
    crate::common::run_fresh(&c, out);
}

fn analyze_log(dir: &Path, job: &str) -> String {
    std::fs::read_to_string(dir.join(format!("slurm/logs/analyze-{job}.out"))).unwrap_or_default()
}

/// A 4-task array of campaigns/quick.toml plus the dependent analyze job produce the
/// same dataset as one local process; a subset of the tasks leaves a dataset that
/// analyze refuses, and re-submitting the missing task completes it.
#[test]
fn slurm_job_array_equals_a_local_run() {
    let Some(node) = SlurmNode::up() else {
        return;
    };
    let tmp = std::env::temp_dir().join(format!("beaver-it-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let (full, part, local) = (tmp.join("full"), tmp.join("part"), tmp.join("local"));
    local_reference(&local);
    let bin = env!("CARGO_BIN_EXE_beaver-mc");

    // 1. Everything submitted by `beaver-mc slurm --submit`.
    let o = node
        .cmd(bin)
        .args(["slurm", QUICK, "--out"])
        .arg(&full)
        .args([
            "--tasks",
            "4",
            "--cpus-per-task",
            "1",
            "--time",
            "00:10:00",
            "--submit",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let jobs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(full.join("slurm/jobs.json")).unwrap())
            .unwrap();
    let (array, an) = (
        jobs["array_job"].as_str().unwrap().to_string(),
        jobs["analyze_job"].as_str().unwrap().to_string(),
    );
    node.wait(&[&array, &an]);
    let logs: Vec<_> = std::fs::read_dir(full.join("slurm/logs"))
        .unwrap()
        .flatten()
        .collect();
    assert_eq!(logs.len(), 5, "4 task logs and the analyze log");
    let log = analyze_log(&full, &an);
    assert!(log.contains("overall: PASS"), "analyze log:\n{log}");
    assert!(full.join("report/index.html").exists());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(full.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(
        m["complete"], true,
        "the last writer leaves a complete manifest"
    );
    assert_eq!(
        content(&full),
        content(&local),
        "Slurm array vs one local process"
    );

    // 2. Tasks 0-2 only: analyze refuses; task 3 re-submitted alone completes the dataset.
    let o = node
        .cmd(bin)
        .args(["slurm", QUICK, "--out"])
        .arg(&part)
        .args(["--tasks", "4"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (run, anz) = (
        part.join("slurm/run.sbatch"),
        part.join("slurm/analyze.sbatch"),
    );
    let (run, anz) = (run.to_str().unwrap(), anz.to_str().unwrap());
    let first = node.sbatch(&["--array=0-2", run]);
    let an1 = node.sbatch(&[&format!("--dependency=afterany:{first}"), anz]);
    node.wait(&[&first, &an1]);
    let log = analyze_log(&part, &an1);
    assert!(
        log.contains("dataset incomplete: 18/24 blocks"),
        "analyze log:\n{log}"
    );
    let again = node.sbatch(&["--array=3", run]);
    let an2 = node.sbatch(&[&format!("--dependency=afterany:{again}"), anz]);
    node.wait(&[&again, &an2]);
    let log = analyze_log(&part, &an2);
    assert!(log.contains("overall: PASS"), "analyze log:\n{log}");
    assert_eq!(
        content(&part),
        content(&local),
        "re-submitted task vs local"
    );
    drop(node);
    std::fs::remove_dir_all(tmp).unwrap();
}
