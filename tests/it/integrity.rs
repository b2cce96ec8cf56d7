//! Datasets that cannot be mixed or silently corrupted (issue 17): one campaign per
//! folder, one writer per block, every part checked against its marker, readers of the
//! table folders seeing committed parts only, no evidence never a pass.

use super::campaign::content;
use super::cli::beaver;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("beaver-it-integ-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const QUICK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/quick.toml");

fn run(spec: &str, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec!["run", spec, "--out", out.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    beaver(&args)
}

/// Garbage over a part, a truncated part and another block's valid part copied over
/// one are each caught: `verify` exits 1 naming the part, `analyze` and `report`
/// refuse (exit 2, one line naming it), and `--resume` redoes the damaged block, after
/// which the dataset equals one made in one go. Checked to fail when the marker's
/// checksum is not compared (the swapped part of equal size passes then).
#[test]
fn dataset_damaged_parts_are_named_refused_and_redone() {
    let d = tmp("damage");
    let fresh = d.join("fresh");
    assert_eq!(run(QUICK, &fresh, &[]).0, 0);
    let want = content(&fresh);
    type Damage = fn(&Path);
    let cases: [(&str, &str, Damage); 3] = [
        ("garbage", "psd/part-000003.parquet", |p| {
            std::fs::write(p, b"not parquet at all").unwrap()
        }),
        ("truncated", "runs/part-000005.parquet", |p| {
            let b = std::fs::read(p).unwrap();
            std::fs::write(p, &b[..b.len() / 2]).unwrap();
        }),
        ("swapped", "timeseries/part-000007.parquet", |p| {
            let other = p.with_file_name("part-000006.parquet");
            std::fs::copy(other, p).unwrap();
        }),
    ];
    for (what, part, damage) in cases {
        let ds = d.join(what);
        assert_eq!(run(QUICK, &ds, &[]).0, 0);
        damage(&ds.join(part));
        let (code, out, _) = beaver(&["verify", ds.to_str().unwrap()]);
        assert_eq!(code, 1, "{what}: {out}");
        assert!(out.contains(part), "{what}: {out}");
        for cmd in ["analyze", "report"] {
            let (code, _, err) = beaver(&[cmd, ds.to_str().unwrap()]);
            assert_eq!(code, 2, "{what} {cmd}: {err}");
            assert_eq!(err.lines().count(), 1, "{err}");
            assert!(
                err.starts_with("error: ") && err.contains(part),
                "{what} {cmd}: {err}"
            );
        }
        let (code, out, _) = run(QUICK, &ds, &["--resume"]);
        assert_eq!(code, 0);
        let _ = out;
        assert_eq!(beaver(&["verify", ds.to_str().unwrap()]).0, 0, "{what}");
        assert!(content(&ds) == want, "{what}: redone content differs");
    }
    std::fs::remove_dir_all(d).unwrap();
}

/// A block whose marker records another numerics version is refused by analyze, as by
/// resume.
#[test]
fn dataset_of_another_numerics_version_is_refused_by_analyze() {
    let d = tmp("numerics");
    let ds = d.join("ds");
    assert_eq!(run(QUICK, &ds, &[]).0, 0);
    let m = ds.join("_blocks/block-000004.json");
    let text = std::fs::read_to_string(&m).unwrap();
    let v = beaver_mc::dataset::NUMERICS_VERSION;
    std::fs::write(
        &m,
        text.replace(&format!("\"numerics\": {v}"), "\"numerics\": 1"),
    )
    .unwrap();
    let (code, _, err) = beaver(&["analyze", ds.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("numerics version 1"), "{err}");
    std::fs::remove_dir_all(d).unwrap();
}

/// Parts are written under `_staging/` and moved into the table folders only after the
/// block's marker: after a crash, the table folders hold committed parts only; a
/// resume removes what an uncommitted block left (staged part, hidden temporary file,
/// a part in place without a marker) and completes the dataset to the content of one
/// made in one go. Checked to fail when parts are written in place (the orphan check).
#[test]
fn dataset_readers_see_committed_parts_only() {
    let d = tmp("staging");
    let fresh = d.join("fresh");
    assert_eq!(run(QUICK, &fresh, &[]).0, 0);
    let ds = d.join("ds");
    let o = Command::new(env!("CARGO_BIN_EXE_beaver-mc"))
        .args([
            "run",
            QUICK,
            "--out",
            ds.to_str().unwrap(),
            "--quiet",
            "--threads",
            "1",
        ])
        .env("BEAVER_MC_TEST_ABORT_AFTER_BLOCKS", "3")
        .output()
        .unwrap();
    assert!(!o.status.success());
    let committed = beaver_mc::dataset::committed_blocks(&ds).unwrap();
    let named: std::collections::BTreeSet<String> =
        committed.values().flat_map(|m| m.parts.clone()).collect();
    assert!(!named.is_empty(), "blocks were committed before the abort");
    let mut seen = 0;
    for table in ["runs", "psd", "timeseries", "crossings"] {
        for e in std::fs::read_dir(ds.join(table)).unwrap().flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            assert!(
                named.contains(&format!("{table}/{n}")),
                "{table}/{n} is not committed"
            );
            seen += 1;
        }
    }
    // Every committed part is on disk, and nothing else: the loop saw each of them.
    assert_eq!(seen, named.len(), "files on disk vs committed parts");
    // What an interrupted block leaves: a staged part, a hidden temporary file, a part
    // in place (as written by a build before staging).
    let left = [
        "_staging/runs/part-000010.parquet",
        "psd/.part-000010.parquet.tmp-host-1-2",
        "runs/part-000010.parquet",
    ];
    for p in left {
        std::fs::create_dir_all(ds.join(p).parent().unwrap()).unwrap();
        std::fs::write(ds.join(p), b"left over").unwrap();
    }
    let (code, out, _) = beaver(&["verify", ds.to_str().unwrap()]);
    assert_eq!(code, 1, "an uncommitted part among the committed: {out}");
    assert!(out.contains("runs/part-000010.parquet"), "{out}");
    assert_eq!(run(QUICK, &ds, &["--resume"]).0, 0);
    for p in left {
        assert!(
            !ds.join(p).exists() || p == "runs/part-000010.parquet",
            "{p} left"
        );
    }
    assert_eq!(beaver(&["verify", ds.to_str().unwrap()]).0, 0);
    assert!(content(&ds) == content(&fresh));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ds.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["complete"], true);
    std::fs::remove_dir_all(d).unwrap();
}

/// Two processes started at the same moment into one folder: with different campaigns
/// exactly one is let in (the other exits 2 naming the campaign the folder holds) and
/// the folder is that campaign's alone; with the same campaign both finish and every
/// run is made once. Repeated, so that the start-up race is exercised. Checked to fail
/// without the campaign claim (both accepted, mixed blocks).
#[test]
fn campaign_race_two_processes_one_folder() {
    let d = tmp("race");
    let other = d.join("other.toml");
    std::fs::write(
        &other,
        std::fs::read_to_string(QUICK)
            .unwrap()
            .replace("name = \"quick\"", "name = \"other\""),
    )
    .unwrap();
    let fresh = d.join("fresh");
    assert_eq!(run(QUICK, &fresh, &[]).0, 0);
    let want = content(&fresh);
    let fresh_other = d.join("fresh-other");
    assert_eq!(run(other.to_str().unwrap(), &fresh_other, &[]).0, 0);
    let want_other = content(&fresh_other);
    assert!(!want.is_empty() && !want_other.is_empty());
    let spawn = |spec: &str, out: &Path| {
        Command::new(env!("CARGO_BIN_EXE_beaver-mc"))
            .args([
                "run",
                spec,
                "--out",
                out.to_str().unwrap(),
                "--quiet",
                "--resume",
                "--threads",
                "1",
            ])
            .output()
            .unwrap()
    };
    for i in 0..4 {
        let ds = d.join(format!("mixed-{i}"));
        let (a, b) = std::thread::scope(|s| {
            let a = s.spawn(|| spawn(QUICK, &ds));
            let b = s.spawn(|| spawn(other.to_str().unwrap(), &ds));
            (a.join().unwrap(), b.join().unwrap())
        });
        let codes = [a.status.code(), b.status.code()];
        assert!(
            codes.contains(&Some(0)) && codes.contains(&Some(2)),
            "{codes:?}"
        );
        let loser = if a.status.code() == Some(2) { &a } else { &b };
        assert!(String::from_utf8_lossy(&loser.stderr).contains("holds campaign"));
        assert_eq!(beaver(&["verify", ds.to_str().unwrap()]).0, 0);
        // Whichever won, the folder holds its campaign's dataset alone.
        if a.status.code() == Some(0) {
            assert!(
                content(&ds) == want,
                "race {i}: the folder is quick's alone"
            );
        } else {
            assert!(
                content(&ds) == want_other,
                "race {i}: the folder is other's alone"
            );
        }
        let ds = d.join(format!("same-{i}"));
        let (a, b) = std::thread::scope(|s| {
            let a = s.spawn(|| spawn(QUICK, &ds));
            let b = s.spawn(|| spawn(QUICK, &ds));
            (a.join().unwrap(), b.join().unwrap())
        });
        // One may finish while the other still holds a block: it says so and exits 1
        // (issue 30: blocks left uncommitted are no success); the last to finish sees
        // every block committed.
        let codes = [a.status.code(), b.status.code()];
        assert!(codes.contains(&Some(0)), "{codes:?}");
        for o in [&a, &b] {
            if o.status.code() == Some(1) {
                assert!(String::from_utf8_lossy(&o.stderr).contains("not committed"));
            } else {
                assert_eq!(o.status.code(), Some(0));
            }
        }
        // A last resume completes.
        assert_eq!(run(QUICK, &ds, &["--resume"]).0, 0);
        assert!(content(&ds) == want, "race {i}: same campaign twice");
    }
    std::fs::remove_dir_all(d).unwrap();
}

/// A block claim of a dead process is left alone by a plain run (it cannot tell) and
/// taken over by `--resume`.
#[test]
fn campaign_stale_claims_are_recovered_on_resume() {
    let d = tmp("stale");
    let ds = d.join("ds");
    std::fs::create_dir_all(ds.join("_claims")).unwrap();
    // The claim's host as the library names it (docs/dataset.md, "Claims").
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default();
    let dead =
        serde_json::json!({"host": host, "pid": std::process::id(), "start_ticks": u64::MAX});
    std::fs::write(ds.join("_claims/block-000000.json"), dead.to_string()).unwrap();
    let (code, out, err) = beaver(&[
        "run",
        QUICK,
        "--out",
        ds.to_str().unwrap(),
        "--shard",
        "0/2",
    ]);
    // A block of this shard is left uncommitted: no success (issue 30), said so.
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("being run by another live process"), "{out}");
    assert!(err.contains("not committed"), "{err}");
    assert!(!ds.join("_blocks/block-000000.json").exists());
    assert_eq!(run(QUICK, &ds, &["--resume"]).0, 0);
    assert!(ds.join("_blocks/block-000000.json").exists());
    assert_eq!(beaver(&["verify", ds.to_str().unwrap()]).0, 0);
    std::fs::remove_dir_all(d).unwrap();
}

/// No evidence is not a pass: a dataset whose PSD channels hold no gust, and one whose
/// every run failed, give overall FAIL (exit 1) with the reason.
#[test]
fn analyze_without_evidence_is_not_a_pass() {
    let d = tmp("evidence");
    let base = "[campaign]\nname = \"ev\"\nreplicates = 2\nduration = 20.0\n[campaign.psd]\nnperseg = 256\n";
    let cases = [
        ("no-gust", format!("{base}channels = [\"V_mps\"]\n[integrator]\nmethod = \"rk4\"\nstep = 0.01\n"), "no gust verdict was judged"),
        ("all-failed", format!("{base}[integrator]\nmethod = \"rk45\"\nrtol = 1e-13\natol = 1e-15\nmin_step = 0.005\nmin_step_policy = \"fail\"\n"), "too few completed runs"),
    ];
    for (name, spec, why) in cases {
        let p = d.join(format!("{name}.toml"));
        std::fs::write(&p, spec).unwrap();
        let ds = d.join(name);
        let _ = run(p.to_str().unwrap(), &ds, &[]);
        let (code, out, err) = beaver(&["analyze", ds.to_str().unwrap()]);
        assert_eq!(code, 1, "{name}: {out}{err}");
        assert!(
            out.contains(why) && out.contains("overall: FAIL"),
            "{name}: {out}"
        );
    }
    std::fs::remove_dir_all(d).unwrap();
}

/// What a user wrote is never ignored: settings a preset or noise mode would ignore,
/// repeated channels, and an operating point that cannot be trimmed are refused before
/// anything is written (exit 2, naming the key or cell).
#[test]
fn campaign_refuses_what_it_would_ignore() {
    let d = tmp("ignored");
    let head = "[campaign]\nname = \"ig\"\nreplicates = 2\nduration = 20.0\n[campaign.psd]\nnperseg = 256\n";
    let cases = [
        ("preset", "[turbulence]\npreset = \"oloop2\"\nsigma_u = [1.0, 2.0]\n", "turbulence.sigma"),
        ("preset-one", "[turbulence]\nsigma_w = 2.0\n", "turbulence.sigma_w"),
        ("noise-dt", "[turbulence]\nnoise = \"per-step\"\nnoise_dt = [0.01, 0.02]\n[integrator]\nmethod = \"rk4\"\nstep = 0.005\n", "noise_dt"),
        ("channels", "[campaign.timeseries]\nchannels = [\"V_mps\", \"V_mps\"]\n", "listed twice"),
        ("untrimmable", "[operating_point]\naltitude = 20000.0\n", "cannot be trimmed"),
    ];
    for (name, extra, why) in cases {
        let text = if name == "channels" {
            head.replace(
                "[campaign.psd]",
                &format!(
                    "{}[campaign.psd]",
                    "timeseries = { channels = [\"V_mps\", \"V_mps\"] }\n"
                ),
            )
        } else {
            format!("{head}{extra}")
        };
        let p = d.join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        for args in [
            vec!["run", "--dry-run", p.to_str().unwrap()],
            vec![
                "run",
                p.to_str().unwrap(),
                "--out",
                d.join(name).to_str().unwrap(),
            ],
        ] {
            let (code, _, err) = beaver(&args);
            assert_eq!(code, 2, "{name}: {err}");
            assert!(
                err.starts_with("error: ") && err.contains(why),
                "{name}: {err}"
            );
        }
        assert!(
            !d.join(name).join("_blocks").exists(),
            "{name}: nothing written"
        );
    }
    std::fs::remove_dir_all(d).unwrap();
}

/// A finished dataset can be analysed without writing into it (`--stats-out`,
/// `--no-stats`); an I/O failure exits 3 naming the path once; a long name is refused.
#[test]
fn analyze_read_only_and_io_failures() {
    let d = tmp("ro");
    let ds = d.join("ds");
    assert_eq!(run(QUICK, &ds, &[]).0, 0);
    let stats = d.join("elsewhere");
    let (code, _, err) = beaver(&[
        "analyze",
        ds.to_str().unwrap(),
        "--stats-out",
        stats.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stats.join("verdicts.parquet").exists() && !ds.join("stats").exists());
    let (code, out, _) = beaver(&["analyze", ds.to_str().unwrap(), "--no-stats"]);
    assert_eq!(code, 0);
    assert!(out.contains("no stats tables written") && !ds.join("stats").exists());
    let (code, _, err) = beaver(&["run", QUICK, "--out", "/dev/null/ds"]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(err.matches("Not a directory").count(), 1, "{err}");
    let long = d.join("long.toml");
    std::fs::write(
        &long,
        std::fs::read_to_string(QUICK).unwrap().replace(
            "name = \"quick\"",
            &format!("name = \"{}\"", "x".repeat(10_000)),
        ),
    )
    .unwrap();
    let (code, _, err) = beaver(&["run", "--dry-run", long.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("campaign.name") && err.len() < 600, "{err}");
    std::fs::remove_dir_all(d).unwrap();
}

/// The library's refusals carry their facts as fields and no advice about flags (the
/// CLI adds that): a block's marker removed leaves its parts uncommitted (`Damaged`,
/// every problem listed) and the dataset incomplete (`DatasetIncomplete`, committed and
/// total); another campaign run into the folder is told what it holds
/// (`OtherCampaign`); a block of another numerics version stops a resume
/// (`NumericsMismatch`).
#[test]
fn dataset_refusals_carry_fields() {
    use beaver_mc::analysis::{analyze, AnalyzeOptions};
    use beaver_mc::campaign::{execute, Campaign, ExecOptions};
    use beaver_mc::error::{Damage, Error, ErrorKind, HeldCampaign};
    let d = tmp("fields");
    let ds = d.join("ds");
    let text = std::fs::read_to_string(QUICK).unwrap();
    let c = Campaign::parse(&text, "quick.toml").unwrap();
    super::common::run_fresh(&c, &ds);
    std::fs::remove_file(ds.join("_blocks/block-000005.json")).unwrap();
    let e = analyze(&ds, &AnalyzeOptions::default()).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Damaged);
    match &e {
        Error::Damaged {
            dir,
            problems,
            blocks,
        } => {
            assert_eq!((dir.as_str(), *blocks), (ds.to_str().unwrap(), 1));
            let parts: Vec<&str> = problems
                .iter()
                .map(|p| match p {
                    Damage::Uncommitted(part) => part.as_str(),
                    other => panic!("{other:?}"),
                })
                .collect();
            assert_eq!(
                parts,
                [
                    "crossings/part-000005.parquet",
                    "psd/part-000005.parquet",
                    "runs/part-000005.parquet",
                    "timeseries/part-000005.parquet"
                ]
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(!e.to_string().contains("--"), "{e}");
    let no_verify = AnalyzeOptions::default().no_verify(true);
    let e = analyze(&ds, &no_verify).unwrap_err();
    assert!(
        matches!(
            e,
            Error::DatasetIncomplete {
                committed: 23,
                total: 24,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(!e.to_string().contains("--"), "{e}");
    let other = Campaign::parse(
        &text.replace("name = \"quick\"", "name = \"other\""),
        "o.toml",
    )
    .unwrap();
    let mut opts = ExecOptions::new(&ds);
    opts.resume = true;
    match execute(&other, &opts).unwrap_err() {
        Error::OtherCampaign {
            held, this_sha256, ..
        } => {
            assert_eq!(
                held,
                Some(HeldCampaign {
                    name: "quick".into(),
                    spec_sha256: c.sha256.clone()
                })
            );
            assert_eq!(this_sha256, other.sha256);
        }
        e => panic!("{e:?}"),
    }
    let m = ds.join("_blocks/block-000004.json");
    let v = beaver_mc::dataset::NUMERICS_VERSION;
    let marker = std::fs::read_to_string(&m).unwrap();
    std::fs::write(
        &m,
        marker.replace(&format!("\"numerics\": {v}"), "\"numerics\": 1"),
    )
    .unwrap();
    let e = execute(&c, &opts).unwrap_err();
    assert!(
        matches!(
            e,
            Error::NumericsMismatch {
                block: Some(4),
                found: 1,
                this,
                ..
            } if this == v
        ),
        "{e:?}"
    );
    std::fs::remove_dir_all(d).unwrap();
}
