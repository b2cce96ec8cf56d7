//! theory_val_analyze_*: `analyze` accepts correct generators and rejects wrong ones.

use crate::cli::beaver;
use beaver_mc::campaign::analyze::{analyze, AnalyzeOptions};
use beaver_mc::campaign::{execute, Campaign, ExecOptions, Shard};
use beaver_mc::turbulence::DrydenParams;
use std::path::PathBuf;

fn dataset(name: &str, turbulence: &str, integrator: &str) -> PathBuf {
    let text = format!(
        r#"
[campaign]
name = "{name}"
seed = 4242
replicates = 40
duration = 200.0
output_rate = 50.0
block_size = 10
[campaign.psd]
nperseg = 1024
channels = ["ug_mps", "vg_mps", "wg_mps"]
[turbulence]
{turbulence}
[integrator]
{integrator}
"#
    );
    let c = Campaign::parse(&text, &format!("{name}.toml")).unwrap();
    let out = std::env::temp_dir().join(format!("beaver-it-an-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let opts = ExecOptions {
        out: out.clone(),
        threads: Some(2),
        shard: Shard::default(),
        stop: None,
        abort_after_blocks: None,
        observer: None,
    };
    let s = execute(&c, &opts).unwrap();
    assert_eq!(s.failed(), 0);
    out
}

fn failing_checks(out: &std::path::Path, opts: &AnalyzeOptions) -> Vec<String> {
    let a = analyze(out, opts).unwrap();
    let mut f = vec![];
    for r in &a.results {
        let v = r
            .verdict
            .as_ref()
            .unwrap_or_else(|| panic!("{}: not applicable: {}", r.channel, r.note));
        for c in &v.checks {
            println!(
                "{} {}: {:+.4} (limit {:.4}) {}",
                r.channel,
                c.name,
                c.value,
                c.limit,
                if c.pass { "pass" } else { "FAIL" }
            );
            if !c.pass {
                f.push(format!("{}:{}", r.channel, c.name));
            }
        }
    }
    assert_eq!(a.pass, f.is_empty());
    f
}

#[test]
fn theory_val_analyze_correct_generators_pass() {
    for (name, turb, integ) in [
        (
            "held-rk4",
            "preset = \"oloop2\"\nnoise_dt = 0.02",
            "method = \"rk4\"\nstep = 0.02",
        ),
        (
            "discrete",
            "preset = \"oloop2\"\nfilter = \"discrete\"\nnoise_dt = 0.02",
            "method = \"rk45\"",
        ),
    ] {
        let out = dataset(name, turb, integ);
        let f = failing_checks(&out, &AnalyzeOptions::default());
        assert!(f.is_empty(), "{name}: {f:?}");
        // The CLI agrees, writes stats/ and exits 0.
        let (code, stdout, err) = beaver(&["analyze", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{stdout}{err}");
        assert!(
            out.join("stats/verdicts.parquet").exists()
                && out.join("stats/ensemble_psd.parquet").exists()
        );
        std::fs::remove_dir_all(out).unwrap();
    }
}

/// TURBULENCE.md §5.2: σ × 1.1 fails variance and PSD level; L × 1.3 fails the PSD tests
/// with the variance unchanged; noise not scaled by 1/Δt fails everything.
#[test]
fn theory_val_analyze_wrong_generators_fail() {
    let nominal = AnalyzeOptions {
        theory_override: Some(DrydenParams::OLOOP2),
        ..Default::default()
    };
    let rk4 = "method = \"rk4\"\nstep = 0.02";
    let out = dataset(
        "sigma11",
        "preset = \"custom\"\nsigma_u = 1.1\nsigma_v = 1.1\nsigma_w = 1.1\nnoise_dt = 0.02",
        rk4,
    );
    let f = failing_checks(&out, &nominal);
    for ch in ["ug_mps", "vg_mps", "wg_mps"] {
        for check in ["variance_ratio", "log_bias", "coverage"] {
            assert!(
                f.contains(&format!("{ch}:{check}")),
                "σ×1.1 not caught by {ch}:{check}: {f:?}"
            );
        }
    }
    std::fs::remove_dir_all(out).unwrap();
    let out = dataset("length13", "preset = \"custom\"\nlength_u = 195.0\nlength_v = 195.0\nlength_w = 195.0\nnoise_dt = 0.02", rk4);
    let f = failing_checks(&out, &nominal);
    for ch in ["ug_mps", "vg_mps", "wg_mps"] {
        assert!(
            f.iter()
                .any(|x| x.starts_with(ch) && (x.contains("log_bias") || x.contains("coverage"))),
            "L×1.3 not caught on {ch}: {f:?}"
        );
    }
    std::fs::remove_dir_all(out).unwrap();
    let out = dataset(
        "unscaled",
        "preset = \"oloop2\"\nnoise = \"per-step\"\nnoise_dt = 0.02",
        rk4,
    );
    // Without forcing, per-step cells are not judged against band-limited theory …
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    assert!(a
        .results
        .iter()
        .all(|r| !r.applicable && r.note.contains("per-step")));
    // … and judged as band-limited they fail every statistic.
    let f = failing_checks(
        &out,
        &AnalyzeOptions {
            force_held_theory: true,
            ..Default::default()
        },
    );
    assert!(f.len() >= 9, "{f:?}");
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn theory_val_analyze_counts_and_excludes_failed_runs_and_refuses_partial_data() {
    let text = r#"
[campaign]
name = "an-failures"
replicates = 3
duration = 40.0
output_rate = 10.0
block_size = 2
[campaign.psd]
nperseg = 64
[integrator]
method = "rk4"
step = 0.01
[[cells]]
[[cells]]
operating_point = { speed = 200.0 }
"#;
    let dir = std::env::temp_dir().join(format!("beaver-it-an-fail-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("f.toml");
    std::fs::write(&spec, text).unwrap();
    let out = dir.join("ds");
    // Crash after one block: analyze refuses the partial dataset unless told.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_beaver-mc"))
        .args([
            "run",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "1",
            "--quiet",
        ])
        .env("BEAVER_MC_TEST_ABORT_AFTER_BLOCKS", "1")
        .output()
        .unwrap();
    assert!(!o.status.success());
    let (code, _, err) = beaver(&["analyze", out.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("incomplete") && err.contains("--allow-partial"),
        "{err}"
    );
    let (code, _, _) = beaver(&["analyze", out.to_str().unwrap(), "--allow-partial"]);
    assert!(code == 0 || code == 1);
    let (code, _, _) = beaver(&[
        "run",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]);
    assert_eq!(code, 1, "the untrimmable cell's runs fail");
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    assert_eq!(a.runs_by_status.get("trim_failed"), Some(&3));
    let cell1: Vec<_> = a.results.iter().filter(|r| r.cell_index == 1).collect();
    assert!(
        cell1
            .iter()
            .all(|r| r.n_runs == 0 && r.n_excluded == 3 && !r.applicable),
        "{cell1:?}"
    );
    let cell0: Vec<_> = a.results.iter().filter(|r| r.cell_index == 0).collect();
    assert!(cell0
        .iter()
        .all(|r| r.n_runs == 3 && r.n_excluded == 0 && r.applicable));
    std::fs::remove_dir_all(dir).unwrap();
}
