//! CLI contract: JSON keys, exit codes, one-line errors.

use std::process::Command;

pub fn beaver(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_beaver-mc"))
        .args(args)
        .output()
        .expect("run beaver-mc");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn cli_trim_json_has_the_contract_keys() {
    let (code, out, _) = beaver(&["trim", "--speed", "45", "--altitude", "609.6", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "x",
        "u",
        "alpha",
        "beta",
        "theta",
        "phi",
        "gamma",
        "de",
        "da",
        "dr",
        "df",
        "n",
        "pz",
        "residual",
        "iterations",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(v["x"].as_array().unwrap().len(), 12);
    assert_eq!(v["u"].as_array().unwrap().len(), 12);
    // pz of the CR4520 root: a regression value (docs/design/model.md §8, the "reference
    // root" row; no independent script for it is in the repository).
    assert!((v["pz"].as_f64().unwrap() - 22.657375).abs() < 1e-5);
    assert!(v["residual"].as_f64().unwrap() <= 1e-10);
}

#[test]
fn cli_linearize_json_has_modes_and_matrices() {
    let (code, out, _) = beaver(&["linearize", "--altitude", "1828.8", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["A"].as_array().unwrap().len(), 12);
    assert_eq!(v["B"].as_array().unwrap()[0].as_array().unwrap().len(), 12);
    let modes = v["modes"].as_array().unwrap();
    let names: Vec<&str> = modes.iter().map(|m| m["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        ["short_period", "phugoid", "dutch_roll", "roll", "spiral"]
    );
    let roll = &modes[3];
    assert!(roll["wn"].is_null() && roll["period"].is_null());
    assert!((roll["time_constant"].as_f64().unwrap() - 0.1948).abs() < 1e-4);
    let sp = &modes[0];
    assert!(sp["time_constant"].is_null());
    assert!((sp["eigenvalue"][0].as_f64().unwrap() + 2.1606).abs() < 1e-4);
}

#[test]
fn cli_bad_input_is_a_one_line_error_with_nonzero_status() {
    for args in [
        vec!["trim", "--speed", "-1"],
        vec!["trim", "--pz", "99"],
        vec!["trim", "--gamma", "0.3"],
        vec!["linearize", "--altitude", "nan"],
        vec!["trim", "--gamma", "0", "--pz", "20"],
    ] {
        let (code, out, err) = beaver(&args);
        assert_ne!(code, 0, "{args:?}");
        assert!(out.is_empty(), "{args:?} printed {out}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        // The first line is the whole error (clap may add a usage hint after it).
        let first = err.lines().next().unwrap_or_default();
        assert!(
            first.starts_with("error: ") && first.len() > 20,
            "{args:?}: {err}"
        );
    }
}

#[test]
fn cli_simulate_writes_parquet_and_reports() {
    let dir = std::env::temp_dir().join(format!("beaver-cli-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("run.parquet");
    let (code, stdout, err) = beaver(&[
        "simulate",
        "--duration",
        "5",
        "--integrator",
        "rk4",
        "--step",
        "0.01",
        "--output-rate",
        "50",
        "--input",
        "elevator:block:amplitude=-0.01,start=1,duration=1",
        "--gust",
        "w:1-cos:amplitude=1,start=1,duration=2",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["status"], "completed");
    assert_eq!(v["rows"], 251);
    assert_eq!(v["stats"]["steps"], 500);
    let (batches, kv) = beaver_mc::dataset::parquet::read_parquet(&out).unwrap();
    let t = beaver_mc::dataset::parquet::f64_column(&batches, "time_s").unwrap();
    assert_eq!(t.len(), 251);
    assert!((t[250] - 5.0).abs() < 1e-12);
    // Every channel of a run without rotational gusts, and not theirs (a run file as
    // before them, column for column).
    assert!(beaver_mc::dataset::parquet::f64_column(&batches, "pg_radps").is_none());
    for ch in beaver_mc::sim::written_channels(false) {
        assert!(
            beaver_mc::dataset::parquet::f64_column(&batches, ch).is_some(),
            "missing column {ch}"
        );
    }
    assert!(kv
        .iter()
        .any(|(k, v)| k == "beaver_mc.turbulence.convention" && v == "mil-f-8785c"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn cli_simulate_bad_flags_are_clear_errors() {
    for (args, needle) in [
        (
            vec!["simulate", "--turbulence", "custom", "--sigma-w", "-1"],
            "sigma_w",
        ),
        (
            vec!["simulate", "--turbulence", "custom", "--length-u", "0"],
            "length_u",
        ),
        (vec!["simulate", "--noise-dt", "0"], "noise_dt"),
        (vec!["simulate", "--noise-dt", "-0.01"], "noise_dt"),
        (
            vec!["simulate", "--integrator", "rk5"],
            "unknown method 'rk5'",
        ),
        (vec!["simulate", "--integrator", "rk4"], "needs a step"),
        (
            vec!["simulate", "--filter", "fancy"],
            "unknown value 'fancy'",
        ),
        (vec!["simulate", "--noise", "pink"], "unknown value 'pink'"),
        (
            vec!["simulate", "--filter", "discrete", "--noise", "per-step"],
            "needs noise 'held'",
        ),
        (
            vec!["simulate", "--input", "elevator:block:amplitude=1"],
            "duration missing",
        ),
        (vec!["simulate", "--duration", "-5"], "duration"),
    ] {
        let (code, _, err) = beaver(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        let first = err.lines().next().unwrap_or_default();
        assert!(
            first.starts_with("error: ") && first.contains(needle),
            "{args:?}: {err}"
        );
    }
}

/// `slurm` writes the two scripts (array 0..N−1, shard count pinned, dependent analyze)
/// and refuses bad requests with exit status 2 without writing anything.
#[test]
fn cli_slurm_writes_scripts_and_refuses_bad_requests() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/quick.toml");
    let out = std::env::temp_dir().join(format!("beaver-it-slurm-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = out.to_str().unwrap();
    for (args, why) in [
        (vec!["--tasks", "100"], "at most 24 tasks"),
        (vec!["--tasks", "0"], "at least 1"),
        (
            vec!["--tasks", "2", "--time", "1h"],
            "not a Slurm time limit",
        ),
        (
            vec!["--tasks", "2", "--partition", "a;b"],
            "not a partition name",
        ),
    ] {
        let mut a = vec!["slurm", spec, "--out", o];
        a.extend(args);
        let (code, _, err) = beaver(&a);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(why), "{err}");
        assert!(!out.exists(), "nothing written for a bad request");
    }
    let (code, so, err) = beaver(&[
        "slurm",
        spec,
        "--out",
        o,
        "--tasks",
        "3",
        "--cpus-per-task",
        "2",
        "--time",
        "00:30:00",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(so.contains("sbatch --dependency=afterany"), "{so}");
    let run = std::fs::read_to_string(out.join("slurm/run.sbatch")).unwrap();
    for want in [
        "#!/bin/bash",
        "#SBATCH --array=0-2",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=00:30:00",
        "--resume --quiet --shard \"$SLURM_ARRAY_TASK_ID/3\"",
    ] {
        assert!(run.contains(want), "run.sbatch lacks {want}:\n{run}");
    }
    let an = std::fs::read_to_string(out.join("slurm/analyze.sbatch")).unwrap();
    assert!(an.contains(" analyze ") && an.contains(" report "), "{an}");
    assert_eq!(
        std::fs::read_to_string(out.join("slurm/quick.toml")).unwrap(),
        std::fs::read_to_string(spec).unwrap(),
        "the frozen spec copy"
    );
    std::fs::remove_dir_all(out).unwrap();
}

/// A closed standard output ends the program quietly by SIGPIPE (status 141 in a
/// shell), never a panic: `beaver-mc trim --json | head -0`. The pipe's read end is
/// closed before the program starts, so its first write fails for certain. Checked to
/// fail without the SIGPIPE reset in main (exit 101, "failed printing to stdout").
#[cfg(unix)]
#[test]
fn cli_closed_stdout_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = Command::new(env!("CARGO_BIN_EXE_beaver-mc"))
        .args(["trim", "--json"])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        o.status.signal(),
        Some(13),
        "ended by SIGPIPE: {:?} {err}",
        o.status
    );
}
