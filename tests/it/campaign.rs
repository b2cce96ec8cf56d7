//! Campaign runner: determinism, resume after a crash, failure isolation, spec errors.

use crate::cli::beaver;
use arrow_array::{Array, RecordBatch};
use beaver_mc::campaign::{execute, Campaign, ExecOptions, Shard};
use beaver_mc::sim::Status;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("beaver-it-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn quick() -> Campaign {
    Campaign::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/campaigns/quick.toml"
    )))
    .unwrap()
}

fn opts(out: &Path, threads: usize, shard: Shard) -> ExecOptions<'static> {
    ExecOptions::new(out)
        .threads(Some(threads))
        .shard(shard)
        .resume(true)
}

/// Every part file of a dataset, by relative path, with the wall-time column removed.
pub fn content(dir: &Path) -> Vec<(String, Vec<RecordBatch>)> {
    let mut out = vec![];
    for sub in ["runs", "psd", "timeseries"] {
        let Ok(rd) = std::fs::read_dir(dir.join(sub)) else {
            continue;
        };
        let mut names: Vec<String> = rd
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| !n.starts_with('.'))
            .collect();
        names.sort();
        for n in names {
            let (batches, _) =
                beaver_mc::dataset::parquet::read_parquet(&dir.join(sub).join(&n)).unwrap();
            let batches = batches
                .into_iter()
                .map(|b| {
                    let keep: Vec<usize> = (0..b.num_columns())
                        .filter(|&i| b.schema().field(i).name() != "wall_time_s")
                        .collect();
                    b.project(&keep).unwrap()
                })
                .collect();
            out.push((format!("{sub}/{n}"), batches));
        }
    }
    out
}

#[test]
fn campaign_is_deterministic_across_threads_and_shards() {
    let c = quick();
    let (a, b, s) = (tmp("det1"), tmp("det2"), tmp("det3"));
    let s1 = execute(&c, &opts(&a, 1, Shard::default())).unwrap();
    let s2 = execute(&c, &opts(&b, 2, Shard::default())).unwrap();
    // The workers' busy time is accounted: positive, and at most threads × wall.
    for (sum, threads) in [(&s1, 1), (&s2, 2)] {
        assert_eq!(sum.threads, threads);
        // Six cells at one operating point: one trim.
        assert_eq!((c.n_cells(), sum.trims_computed), (6, 1));
        assert!(sum.busy_s > 0.0, "{sum:?}");
        assert!(
            sum.busy_s <= threads as f64 * sum.parallel_wall_s * (1.0 + 1e-9),
            "{sum:?}"
        );
    }
    for i in 0..3 {
        execute(&c, &opts(&s, 1, Shard { index: i, count: 3 })).unwrap();
    }
    let ca = content(&a);
    // runs/, psd/ and timeseries/ (quick.toml writes a decimated time series).
    assert_eq!(ca.len(), 3 * c.n_blocks() as usize);
    assert_eq!(ca, content(&b), "1 vs 2 threads");
    assert_eq!(ca, content(&s), "1 process vs 3 shards");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["complete"], true);
    assert_eq!(m["runs_by_status"]["completed"], c.n_runs());
    assert_eq!(m["spec_sha256"].as_str().unwrap(), c.sha256);
    // Runs table: one row per run, settings as columns; PSD long format.
    let (runs, kv) =
        beaver_mc::dataset::parquet::read_parquet(&a.join("runs/part-000000.parquet")).unwrap();
    let schema = runs[0].schema();
    for col in [
        "run_index",
        "cell_index",
        "replicate",
        "integrator",
        "status",
        "steps",
        "rhs_evals",
        "ug_mps_var",
        "nz_g_max",
    ] {
        assert!(schema.field_with_name(col).is_ok(), "runs/ lacks {col}");
    }
    assert!(kv
        .iter()
        .any(|(k, v)| k == "beaver_mc.spec_sha256" && *v == c.sha256));
    for d in [a, b, s] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Common random numbers: every cell's replicate r sees the same held noise.
#[test]
fn campaign_common_random_numbers() {
    let c = quick();
    let n = c.n_cells(); // run index = replicate × cells + cell
    let (cell0, r0, s0) = c.run(n); // replicate 1, cell 0
    let (cell1, r1, s1) = c.run(n + 1); // replicate 1, cell 1
    assert_eq!((cell0.cell_index, cell1.cell_index, r0, r1), (0, 1, 1, 1));
    let o0 = beaver_mc::sim::simulate(&s0).unwrap();
    let o1 = beaver_mc::sim::simulate(&s1).unwrap();
    assert_eq!(
        o0.channel("noise_w").unwrap(),
        o1.channel("noise_w").unwrap()
    );
    let indep = Campaign::parse(
        &c.raw.replace(
            "block_size = 2",
            "block_size = 2\ncommon_random_numbers = false",
        ),
        "x.toml",
    )
    .unwrap();
    let (_, _, t0) = indep.run(n);
    let (_, _, t1) = indep.run(n + 1);
    assert_ne!(t0.replicate, t1.replicate);
    // Without common random numbers the two cells' noise differs: no sample of one equals
    // the other's (independent N(0, 1) draws coincide with probability 0).
    let (q0, q1) = (
        beaver_mc::sim::simulate(&t0).unwrap(),
        beaver_mc::sim::simulate(&t1).unwrap(),
    );
    let (a, b) = (
        q0.channel("noise_w").unwrap(),
        q1.channel("noise_w").unwrap(),
    );
    assert_eq!(a.len(), b.len());
    assert!(a.len() > 10, "{} samples", a.len());
    let same = a.iter().zip(b).filter(|(x, y)| x == y).count();
    assert_eq!(
        same,
        0,
        "{same} of {} noise samples equal with CRN off",
        a.len()
    );
}

#[test]
fn campaign_killed_midway_resumes_to_the_same_dataset() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/quick.toml");
    let (full, cut) = (tmp("full"), tmp("cut"));
    let (code, _, err) = beaver(&[
        "run",
        spec,
        "--out",
        full.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_beaver-mc"))
        .args([
            "run",
            spec,
            "--out",
            cut.to_str().unwrap(),
            "--threads",
            "1",
            "--quiet",
        ])
        .env("BEAVER_MC_TEST_ABORT_AFTER_BLOCKS", "2")
        .output()
        .unwrap();
    assert!(
        !o.status.success(),
        "the test hook should have aborted the run"
    );
    let committed = beaver_mc::dataset::committed_blocks(&cut).unwrap();
    assert_eq!(committed.len(), 2, "two blocks committed before the crash");
    // Without --resume the folder is refused; with it only the missing blocks run.
    let (code, _, err) = beaver(&["run", spec, "--out", cut.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 2);
    assert!(err.contains("--resume"), "{err}");
    let (code, out, err) = beaver(&[
        "run",
        spec,
        "--out",
        cut.to_str().unwrap(),
        "--resume",
        "--quiet",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let n_blocks = beaver_mc::campaign::Campaign::load(std::path::Path::new(spec))
        .unwrap()
        .n_blocks();
    assert_eq!(v["summary"]["blocks_run"], n_blocks - 2);
    assert_eq!(v["summary"]["blocks_skipped"], 2);
    assert_eq!(content(&full), content(&cut));
    // Running once more changes nothing.
    let (code, out, _) = beaver(&[
        "run",
        spec,
        "--out",
        cut.to_str().unwrap(),
        "--resume",
        "--quiet",
        "--json",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["summary"]["blocks_run"], 0);
    assert_eq!(content(&full), content(&cut));
    for d in [full, cut] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// The AVX-compiled model, stages and noise (taken when the CPU has AVX) and the portable
/// SSE2 code (what a CPU without AVX runs; forced by `BEAVER_MC_NO_AVX`) give the same
/// dataset bit for bit: single runs, SIMD lanes, fixed and adaptive steps, held and
/// per-step noise. On a CPU without AVX both runs take the portable path: the test then
/// says, in the test output, that the AVX path was not exercised.
#[test]
fn campaign_is_the_same_on_the_avx_and_the_portable_path() {
    if let Some(why) = avx_not_exercised() {
        crate::common::not_exercised(
            "campaign_is_the_same_on_the_avx_and_the_portable_path",
            &format!("NOT EXERCISED: {why}"),
        );
    }
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/quick.toml");
    let (avx, portable) = (tmp("avx"), tmp("portable"));
    for (dir, no_avx) in [(&avx, false), (&portable, true)] {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_beaver-mc"));
        cmd.args(["run", spec, "--out", dir.to_str().unwrap(), "--quiet"]);
        if no_avx {
            cmd.env("BEAVER_MC_NO_AVX", "1");
        } else {
            cmd.env_remove("BEAVER_MC_NO_AVX");
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (a, p) = (content(&avx), content(&portable));
    assert!(a.len() >= 3, "runs, psd and time-series parts expected");
    assert_eq!(a, p);
    for d in [avx, portable] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Why the run-time AVX dispatch of `numerics::lanes` cannot take both paths in this build
/// on this CPU, if it cannot.
fn avx_not_exercised() -> Option<&'static str> {
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
    {
        (!std::arch::is_x86_feature_detected!("avx"))
            .then_some("this CPU has no AVX, both runs take the portable path")
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        Some("this build assumes AVX (target-cpu), it has no portable path to compare")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Some("not x86-64: there is no AVX path")
    }
}

/// A folder holding blocks made by a build whose runs give other numbers (an older
/// numerics version; its markers lack the field) is refused on resume instead of being
/// completed into a dataset that mixes two versions.
#[test]
fn campaign_resume_refuses_blocks_of_another_numerics_version() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/quick.toml");
    let out = tmp("numerics");
    let dir = out.to_str().unwrap();
    let (code, _, err) = beaver(&["run", spec, "--out", dir, "--shard", "0/4", "--quiet"]);
    assert_eq!(code, 0, "{err}");
    let markers = beaver_mc::dataset::committed_blocks(&out).unwrap();
    let (&b, m) = markers.iter().next().unwrap();
    assert_eq!(m.numerics, beaver_mc::dataset::NUMERICS_VERSION);
    let path = out.join("_blocks").join(format!("block-{b:06}.json"));
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("numerics");
    std::fs::write(&path, v.to_string()).unwrap();
    let (code, _, err) = beaver(&["run", spec, "--out", dir, "--resume", "--quiet"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("numerics version 1"), "{err}");
    assert!(err.contains(&format!("block {b}")), "{err}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn campaign_isolates_failed_runs() {
    let text = r#"
[campaign]
name = "failures"
replicates = 2
duration = 40.0
output_rate = 2.0
block_size = 3
[campaign.psd]
nperseg = 32
[integrator]
method = "rk4"
step = 0.01
[[cells]]
[[cells]]                                    # tolerances no step above min_step meets
integrator = { method = "rk45", rtol = 1e-13, atol = 1e-15, min_step = 0.005, min_step_policy = "fail" }
[[cells]]
integrator = { method = "euler", step = 0.5 } # forward Euler unstable on the roll mode
turbulence = { preset = "none" }             # (held noise would cut the step to noise_dt)
[[cells]]
operating_point = { speed = 50.0 }           # a second operating point
"#;
    let c = Campaign::parse(text, "failures.toml").unwrap();
    assert_eq!(c.n_cells(), 4);
    let out = tmp("fail");
    let s = execute(&c, &opts(&out, 2, Shard::default())).unwrap();
    assert_eq!(s.runs_by_status.get(&Status::Completed), Some(&4));
    assert_eq!(s.runs_by_status.get(&Status::StepSizeTooSmall), Some(&2));
    // Trims once per operating point: cells 0, 1 and 2 share theirs, cell 3 has its own.
    assert_eq!(s.trims_computed, 2);
    let bad: u64 = s
        .runs_by_status
        .iter()
        .filter(|(k, _)| matches!(k, Status::EnvelopeExceeded | Status::Diverged))
        .map(|(_, v)| v)
        .sum();
    assert_eq!(bad, 2, "{:?}", s.runs_by_status);
    assert_eq!(s.failed(), 4);
    let mut statuses = vec![];
    for b in 0..c.n_blocks() {
        let (batches, _) = beaver_mc::dataset::parquet::read_parquet(
            &out.join(format!("runs/part-{b:06}.parquet")),
        )
        .unwrap();
        for batch in batches {
            let st = batch
                .column_by_name("status")
                .unwrap()
                .as_any()
                .downcast_ref::<arrow_array::StringArray>()
                .unwrap()
                .clone();
            let msg = batch
                .column_by_name("message")
                .unwrap()
                .as_any()
                .downcast_ref::<arrow_array::StringArray>()
                .unwrap()
                .clone();
            for i in 0..st.len() {
                statuses.push((st.value(i).to_string(), msg.value(i).to_string()));
            }
        }
    }
    assert_eq!(statuses.len(), 8);
    assert!(
        statuses
            .iter()
            .any(|(s, m)| s == "step_size_too_small" && m.contains("min_step")),
        "{statuses:?}"
    );
    assert!(
        statuses
            .iter()
            .any(|(s, m)| s != "completed" && s != "step_size_too_small" && m.contains("at t =")),
        "{statuses:?}"
    );
    // The CLI says so in its exit status.
    let spec = out.join("failures.toml");
    std::fs::write(&spec, text).unwrap();
    let (code, stdout, _) = beaver(&[
        "run",
        spec.to_str().unwrap(),
        "--out",
        out.join("again").to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 1);
    assert!(stdout.contains("4 runs did not complete"), "{stdout}");
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn campaign_malformed_specs_are_clear_errors() {
    let base =
        "[campaign]\nname = \"x\"\nreplicates = 1\nduration = 10.0\n[campaign.psd]\nnperseg = 64\n";
    let cases = [
        (
            format!("{base}[turbulence]\nsigm_u = 1.0\n"),
            "unknown field `sigm_u`",
        ),
        (
            format!("{base}[turbulence]\nsigma_u = [1.0, 2.0, -1.0]\npreset = \"custom\"\n"),
            "turbulence.sigma_u[2]: must be >= 0, got -1",
        ),
        (
            format!("{base}[operating_point]\nspeed = []\n"),
            "operating_point.speed: empty list",
        ),
        (
            format!("{base}[integrator]\nmethod = \"rk4\"\nstep = -0.01\n"),
            "integrator.step: must be > 0, got -0.01",
        ),
        (
            format!("{base}[integrator]\nrtol = \"tight\"\n"),
            "invalid type: string \"tight\", expected f64",
        ),
        (
            format!("{base}[integrator]\nmethod = [\"rk45\", \"rk5\"]\n"),
            "integrator.method[1]: unknown method 'rk5'",
        ),
        (
            format!("{base}[turbulence]\nfilter = \"fancy\"\n"),
            "turbulence.filter: unknown value 'fancy'",
        ),
        (
            "[campaign]\nname = \"x\"\nduration = 10.0\n".to_string(),
            "missing field `replicates`",
        ),
        (
            format!("{base}[[cells]]\nturbulence = {{ noise_dtt = 0.1 }}\n"),
            "cells[0].turbulence",
        ),
        (
            format!("{base}[turbulence]\nfilter = \"discrete\"\nnoise = \"per-step\"\n"),
            "needs noise 'held'",
        ),
        (
            base.replace("nperseg = 64", "nperseg = 4096"),
            "campaign.psd.nperseg",
        ),
        (
            format!("{base}[integrator]\nmethod = \"rk4\"\nstep = 0.015\n"),
            "integrator.step: fixed step 0.015 s exceeds the held-noise sample time 0.01 s",
        ),
    ];
    for (text, needle) in cases {
        let e = Campaign::parse(&text, "bad.toml")
            .expect_err(needle)
            .to_string();
        assert!(
            e.starts_with("bad.toml: ") && e.contains(needle),
            "expected '{needle}' in: {e}"
        );
    }
    // And through the CLI: exit status 2, one clear line.
    let d = tmp("badspec");
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("bad.toml");
    std::fs::write(
        &f,
        format!("{base}[integrator]\nmethod = \"rk4\"\nstep = -1.0\n"),
    )
    .unwrap();
    let (code, _, err) = beaver(&["run", f.to_str().unwrap(), "--dry-run"]);
    assert_eq!(code, 2);
    assert!(
        err.starts_with("error: ") && err.contains("integrator.step"),
        "{err}"
    );
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn campaign_dry_run_lists_cells() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/min-step.toml");
    let (code, out, _) = beaver(&["run", spec, "--dry-run", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["n_cells"], 10);
    assert_eq!(v["n_runs"], 500);
    // Last key varies fastest: min_step cycles within each noise mode.
    assert_eq!(v["cells"][0]["noise"], "per-step");
    assert_eq!(v["cells"][1]["min_step_s"], 0.01);
    assert_eq!(v["cells"][5]["noise"], "held");
}

/// The text of `--dry-run` is a table: the header and every cell row of the shipped
/// campaigns with the longest names (generators, von Kármán) have the same width, each
/// column right-aligned (the enums' names padded; a `Display` that ignores the width
/// misaligned them, the defect this catches).
#[test]
fn campaign_dry_run_table_is_aligned() {
    for name in ["generators", "von-karman", "quick"] {
        let spec = format!("{}/campaigns/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let (code, out, err) = beaver(&["run", &spec, "--dry-run"]);
        assert_eq!(code, 0, "{err}");
        let rows: Vec<&str> = out.lines().skip(2).collect();
        assert!(
            rows.len() > 2 && rows[0].trim_start().starts_with("cell"),
            "{out}"
        );
        assert!(
            rows.iter()
                .all(|r| r.chars().count() == rows[0].chars().count()),
            "{name}:\n{out}"
        );
    }
}

/// Every campaign file shipped in campaigns/ parses, expands and validates.
#[test]
fn campaign_files_shipped_are_valid() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns"));
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "toml") {
            let c = Campaign::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert!(c.n_runs() > 0, "{}", p.display());
            n += 1;
        }
    }
    assert!(n >= 7, "{n} campaign files");
}

/// `campaign.warmup > 0`: the runs table's statistics and the PSD rows are those of the
/// samples after the warm-up — ⌈warmup · rate⌉ = ⌈50.5⌉ = 51 skipped at 10 Hz — as the
/// test recomputes them from the run itself (`simulate` of the campaign's own spec for
/// that run: the population variance, as docs/dataset.md defines `_var`, and Welch of
/// the remaining samples); `analyze` then judges the dataset on 250 samples per run.
/// Defect tried: the warm-up rounded down (50 samples) in `Campaign::warmup_samples` —
/// variances differ: FAIL. Not checked here: the start-up window's offset in the
/// reference (a stationary start makes it the stationary level either way).
#[test]
fn oracle_val_warmup_skips_its_samples_in_rows_and_psd() {
    use beaver_mc::dataset::parquet::{f64_column, read_parquet};
    let text = r#"
[campaign]
name = "warm"
seed = 5
replicates = 4
duration = 30.0
output_rate = 10.0
warmup = 5.05
block_size = 2
[campaign.psd]
nperseg = 64
channels = ["ug_mps", "wg_mps"]
[turbulence]
noise_dt = 0.02
[integrator]
method = "rk4"
step = 0.02
"#;
    let c = Campaign::parse(text, "warm.toml").unwrap();
    assert_eq!(c.warmup_samples(), 51);
    let out = tmp("warmup");
    crate::common::run_fresh(&c, &out);
    let runs = crate::common::runs_table(&out);
    let idx: Vec<u64> = runs
        .iter()
        .flat_map(|b| {
            let a = b
                .column_by_name("run_index")
                .unwrap()
                .as_any()
                .downcast_ref::<arrow_array::UInt64Array>()
                .unwrap()
                .clone();
            a.values().to_vec()
        })
        .collect();
    let var = f64_column(&runs, "ug_mps_var").unwrap();
    assert_eq!(idx.len(), 4);
    let mut psd_parts: Vec<_> = std::fs::read_dir(out.join("psd"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    psd_parts.sort();
    let psd: Vec<RecordBatch> = psd_parts
        .iter()
        .flat_map(|p| read_parquet(p).unwrap().0)
        .collect();
    let (pv, pch): (Vec<f64>, Vec<String>) = {
        let v = f64_column(&psd, "psd").unwrap();
        let ch = psd
            .iter()
            .flat_map(|b| {
                let a = b
                    .column_by_name("channel")
                    .unwrap()
                    .as_any()
                    .downcast_ref::<arrow_array::StringArray>()
                    .unwrap()
                    .clone();
                (0..a.len())
                    .map(|i| a.value(i).to_string())
                    .collect::<Vec<_>>()
            })
            .collect();
        (v, ch)
    };
    let mut welch = beaver_mc::welch::Welch::new(c.welch_config()).unwrap();
    let mut offset = 0;
    for (k, &ri) in idx.iter().enumerate() {
        let (_, _, spec) = c.run(ri);
        let o = beaver_mc::sim::simulate(&spec).unwrap();
        let x = &o.channel("ug_mps").unwrap()[51..];
        assert_eq!(x.len(), 250, "30 s at 10 Hz, 301 samples, 51 skipped");
        let n = x.len() as f64;
        let m = x.iter().sum::<f64>() / n;
        let want = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n;
        assert!(
            (var[k] - want).abs() <= 1e-12 * want,
            "run {ri}: ug_mps_var {} vs {want} after the warm-up",
            var[k]
        );
        for ch in ["ug_mps", "wg_mps"] {
            let want = welch.psd(&o.channel(ch).unwrap()[51..], 10.0);
            let got: Vec<f64> = pv[offset..offset + want.len()].to_vec();
            assert!(pch[offset..offset + want.len()].iter().all(|c| c == ch));
            assert_eq!(got, want, "run {ri} {ch}: PSD after the warm-up");
            offset += want.len();
        }
    }
    assert_eq!(offset, pv.len());
    let a = beaver_mc::analysis::analyze(&out, &Default::default()).unwrap();
    let judged = a.results.iter().filter(|r| r.verdict.is_some()).count();
    assert!(judged >= 2, "{judged} verdicts");
    std::fs::remove_dir_all(out).unwrap();
}
