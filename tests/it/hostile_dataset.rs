//! Hostile and forged datasets (issue 30): a block of another campaign, stripped or
//! edited markers, swapped parts, stray files and links in the table folders, FIFOs
//! and devices in a dataset, outputs written into it, zombie and live claim holders,
//! termination signals and the temporary files of killed processes. A mixed or forged
//! dataset is refused (verify: exit 1; analyze, report: exit 2), never analysed.

use super::hostile_io::{mkfifo, run, run_io, temporaries, tiny_dataset, tiny_spec, tmp, OLOOP2};
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn copy_dir(from: &Path, to: &Path) {
    let st = std::process::Command::new("cp")
        .arg("-a")
        .arg(from)
        .arg(to)
        .status()
        .unwrap();
    assert!(st.success());
}

fn marker(ds: &Path, b: u64) -> serde_json::Value {
    let p = ds.join(format!("_blocks/block-{b:06}.json"));
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn set_marker(ds: &Path, name: &str, v: &serde_json::Value) {
    std::fs::write(
        ds.join("_blocks").join(name),
        serde_json::to_string_pretty(v).unwrap(),
    )
    .unwrap();
}

/// verify says damaged (1), analyze and report refuse (2) — none says intact or PASS.
fn refused(ds: &Path, what: &str) -> Vec<String> {
    let mut f = vec![];
    let v = run(&["verify", s(ds)]);
    f.extend(v.expect(&format!("{what}: verify"), 1));
    f.extend(run(&["analyze", s(ds), "--no-stats"]).expect_refusal(&format!("{what}: analyze")));
    let rep = ds.with_extension("report");
    f.extend(
        run(&["report", s(ds), "--no-stats", "--out", s(&rep)])
            .expect_refusal(&format!("{what}: report")),
    );
    f
}

fn report(failures: Vec<String>) {
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Item 8 (D1): block 1 of a seed-2 twin copied into a seed-1 dataset is refused, and
/// resume redoes it.
#[test]
fn hostile_block_of_another_campaign() {
    let dir = tmp("d1");
    let a = tiny_dataset(&dir, "a", &tiny_spec(1, OLOOP2));
    let b = tiny_dataset(&dir, "b", &tiny_spec(2, OLOOP2));
    for p in [
        "_blocks/block-000001.json",
        "runs/part-000001.parquet",
        "psd/part-000001.parquet",
    ] {
        std::fs::copy(b.join(p), a.join(p)).unwrap();
    }
    let mut failures = refused(&a, "D1");
    let r = run(&[
        "run",
        s(&dir.join("a.toml")),
        "--out",
        s(&a),
        "--resume",
        "--quiet",
    ]);
    failures.extend(r.expect("D1: run --resume", 0));
    if !r.stdout.contains("block 1 was damaged and is redone") {
        failures.push(format!("D1: resume did not redo block 1: {}", r.stdout));
    }
    failures.extend(run(&["verify", s(&a)]).expect("D1: verify after resume", 0));
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Item 9 (D2): a marker stripped of its checksums with swapped parts, and every other
/// unchecked field of a marker edited, are each refused.
#[test]
fn hostile_forged_markers() {
    let dir = tmp("d2");
    let base = tiny_dataset(&dir, "base", &tiny_spec(1, OLOOP2));
    let mut failures = vec![];
    type Forge = Box<dyn Fn(&Path)>;
    let edit = |f: fn(&mut serde_json::Value)| -> Forge {
        Box::new(move |ds: &Path| {
            let mut m = marker(ds, 0);
            f(&mut m);
            set_marker(ds, "block-000000.json", &m);
        })
    };
    let cases: Vec<(&str, Forge)> = vec![
        (
            "stripped marker, runs part 0 replaced by part 1",
            Box::new(|ds: &Path| {
                let mut m = marker(ds, 0);
                m["files"] = serde_json::json!([]);
                set_marker(ds, "block-000000.json", &m);
                std::fs::copy(
                    ds.join("runs/part-000001.parquet"),
                    ds.join("runs/part-000000.parquet"),
                )
                .unwrap();
            }),
        ),
        (
            "spec_sha256 edited",
            edit(|m| m["spec_sha256"] = "0".repeat(64).into()),
        ),
        (
            "rows 1e18",
            edit(|m| m["files"][0]["rows"] = 1_000_000_000_000_000_000u64.into()),
        ),
        ("end_run 2^64-1", edit(|m| m["end_run"] = u64::MAX.into())),
        ("first_run > end_run", edit(|m| m["first_run"] = 5.into())),
        (
            "unknown status",
            edit(|m| m["runs_by_status"] = serde_json::json!({"flying": 2})),
        ),
        (
            "duplicate file entries",
            edit(|m| {
                let f = m["files"][0].clone();
                m["files"].as_array_mut().unwrap().push(f);
            }),
        ),
        (
            "block-999999.json holding block 0",
            Box::new(|ds: &Path| {
                std::fs::copy(
                    ds.join("_blocks/block-000000.json"),
                    ds.join("_blocks/block-999999.json"),
                )
                .unwrap();
            }),
        ),
    ];
    for (i, (what, forge)) in cases.iter().enumerate() {
        let ds = dir.join(format!("c{i}"));
        copy_dir(&base, &ds);
        forge(&ds);
        failures.extend(refused(&ds, what));
    }
    // Without the integrity check, the reader still refuses swapped parts.
    let ds = dir.join("c0");
    failures.extend(
        run(&["analyze", s(&ds), "--no-stats", "--no-verify"])
            .expect_refusal("swapped parts, analyze --no-verify"),
    );
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Item 10 (D3): outputs inside the dataset's table folders are refused, and the
/// dataset stays intact.
#[test]
fn hostile_outputs_inside_the_dataset() {
    let dir = tmp("d3");
    let ds = tiny_dataset(&dir, "ds", &tiny_spec(1, OLOOP2));
    let mut failures = vec![];
    for t in ["runs", "psd", "timeseries", "_blocks"] {
        let inside = ds.join(t);
        failures.extend(
            run(&["analyze", s(&ds), "--stats-out", s(&inside)])
                .expect_refusal(&format!("analyze --stats-out DIR/{t}")),
        );
        failures.extend(
            run(&["report", s(&ds), "--out", s(&inside)])
                .expect_refusal(&format!("report --out DIR/{t}")),
        );
    }
    failures.extend(run(&["verify", s(&ds)]).expect("verify afterwards", 0));
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Item 11 (D4): stray files, folders and links in the table folders are flagged and
/// refused; the advice for a stray file is not `--resume` (which would not remove it).
#[test]
fn hostile_stray_entries_in_tables() {
    let dir = tmp("d4");
    let base = tiny_dataset(&dir, "base", &tiny_spec(1, OLOOP2));
    type Stray = Box<dyn Fn(&Path)>;
    let cases: Vec<(&str, Stray)> = vec![
        (
            "runs/sub/part-000000.parquet",
            Box::new(|ds: &Path| {
                std::fs::create_dir_all(ds.join("runs/sub")).unwrap();
                std::fs::copy(
                    ds.join("runs/part-000000.parquet"),
                    ds.join("runs/sub/part-000000.parquet"),
                )
                .unwrap();
            }),
        ),
        (
            "runs/part-000000.parquet.bak",
            Box::new(|ds: &Path| {
                std::fs::copy(
                    ds.join("runs/part-000000.parquet"),
                    ds.join("runs/part-000000.parquet.bak"),
                )
                .unwrap();
            }),
        ),
        (
            "psd/x.pq",
            Box::new(|ds: &Path| {
                std::fs::copy(ds.join("psd/part-000000.parquet"), ds.join("psd/x.pq")).unwrap();
            }),
        ),
        (
            "runs/up -> ..",
            Box::new(|ds: &Path| std::os::unix::fs::symlink("..", ds.join("runs/up")).unwrap()),
        ),
    ];
    let mut failures = vec![];
    for (i, (what, make)) in cases.iter().enumerate() {
        let ds = dir.join(format!("c{i}"));
        copy_dir(&base, &ds);
        make(&ds);
        failures.extend(refused(&ds, what));
        let v = run(&["verify", s(&ds)]);
        if v.stdout.contains("--resume") {
            failures.push(format!("{what}: verify advises --resume: {}", v.stdout));
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Item 6 (in a dataset): a FIFO as a part, manifest, marker or campaign claim is
/// refused at once — verify 1 (or 2: not readable as a dataset), analyze, report and
/// resume 2 — never read.
#[test]
fn hostile_fifos_and_devices_in_a_dataset() {
    let dir = tmp("fifo-ds");
    let base = tiny_dataset(&dir, "base", &tiny_spec(1, OLOOP2));
    let spec = dir.join("base.toml");
    let mut failures = vec![];
    for (i, p) in [
        "runs/part-000000.parquet",
        "manifest.json",
        "_blocks/block-000000.json",
        "_campaign.json",
    ]
    .iter()
    .enumerate()
    {
        let ds = dir.join(format!("c{i}"));
        copy_dir(&base, &ds);
        std::fs::remove_file(ds.join(p)).unwrap();
        mkfifo(&ds.join(p));
        let bound = Duration::from_secs(10);
        let v = run_io(&["verify", s(&ds)], Stdio::piped(), Stdio::piped(), bound);
        if v.code != 1 {
            failures.extend(v.expect(&format!("FIFO {p}: verify"), 1));
        }
        for c in [
            vec!["analyze", s(&ds), "--no-stats"],
            vec!["report", s(&ds), "--no-stats"],
            vec!["run", s(&spec), "--out", s(&ds), "--resume", "--quiet"],
        ] {
            let r = run_io(&c, Stdio::piped(), Stdio::piped(), bound);
            // A FIFO part is redone by --resume (exit 0); everything else is refused.
            if !(c[0] == "run" && i == 0 && r.code == 0) {
                failures.extend(r.expect_refusal(&format!("FIFO {p}: {c:?}")));
            }
        }
    }
    // /dev/zero as the manifest (item 7): refused in bounded memory.
    let ds = dir.join("zero");
    copy_dir(&base, &ds);
    std::fs::remove_file(ds.join("manifest.json")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", ds.join("manifest.json")).unwrap();
    failures.extend(
        run(&["analyze", s(&ds), "--no-stats"]).expect_refusal("/dev/zero manifest: analyze"),
    );
    failures.extend(run(&["verify", s(&ds)]).expect("/dev/zero manifest: verify", 1));
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// /proc/PID/stat's start time of `pid`.
fn start_ticks(pid: u32) -> u64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    rest.split(' ').nth(19).unwrap().parse().unwrap()
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap()
        .trim()
        .to_string()
}

/// Item 12 (S2): a zombie holds no claim (resume completes), and a live holder's
/// block left uncommitted is no success (exit 1, said on a line).
#[test]
fn hostile_zombie_and_live_claim_holders() {
    let dir = tmp("s2");
    let ds = tiny_dataset(&dir, "ds", &tiny_spec(1, OLOOP2));
    let spec = dir.join("ds.toml");
    let claim = |pid: u32, ticks: u64| {
        let _ = std::fs::remove_file(ds.join("_blocks/block-000001.json"));
        let c = serde_json::json!({"host": hostname(), "pid": pid, "start_ticks": ticks});
        std::fs::write(ds.join("_claims/block-000001.json"), c.to_string()).unwrap();
    };
    let mut failures = vec![];
    // A zombie: killed, not reaped (this test is its parent and does not wait yet).
    let mut child = std::process::Command::new("sleep")
        .arg("60")
        .spawn()
        .unwrap();
    let ticks = start_ticks(child.id());
    unsafe {
        libc::kill(child.id() as i32, libc::SIGKILL);
    }
    std::thread::sleep(Duration::from_millis(200));
    claim(child.id(), ticks);
    let r = run(&["run", s(&spec), "--out", s(&ds), "--resume", "--quiet"]);
    failures.extend(r.expect("zombie holder: run --resume", 0));
    let claims = std::fs::read_dir(ds.join("_claims")).unwrap().count();
    if claims != 0 || !ds.join("_blocks/block-000001.json").exists() {
        failures.push(format!(
            "zombie holder: {claims} claims left, block 1 committed: {}",
            ds.join("_blocks/block-000001.json").exists()
        ));
    }
    let _ = child.wait();
    // A live holder: this test process.
    let me = std::process::id();
    claim(me, start_ticks(me));
    let r = run(&["run", s(&spec), "--out", s(&ds), "--resume", "--quiet"]);
    failures.extend(r.expect("live holder: run --resume", 1));
    if !r.stderr.contains("not committed") {
        failures.push(format!("live holder: not said: {:?}", r.stderr));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Item 15 (and issue 37 item 6: a real SIGINT, as Ctrl-C sends): SIGINT, SIGTERM and
/// SIGHUP stop a campaign at a block boundary with exit 130 and
/// its claims released; resume removes the temporary files of a killed process.
#[test]
fn hostile_termination_signals_and_leftover_temporaries() {
    let dir = tmp("term");
    let spec = dir.join("long.toml");
    std::fs::write(
        &spec,
        tiny_spec(1, OLOOP2).replace("replicates = 4", "replicates = 400"),
    )
    .unwrap();
    let mut failures = vec![];
    for (sig, name) in [
        (libc::SIGINT, "INT"),
        (libc::SIGTERM, "TERM"),
        (libc::SIGHUP, "HUP"),
    ] {
        let out = dir.join(name);
        let mut child = std::process::Command::new(super::hostile_io::bin())
            .args(["run", s(&spec), "--out", s(&out), "--quiet"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Until the first block is committed.
        let t0 = std::time::Instant::now();
        while !out.join("_blocks/block-000000.json").exists() && t0.elapsed().as_secs() < 20 {
            std::thread::sleep(Duration::from_millis(10));
        }
        unsafe {
            libc::kill(child.id() as i32, sig);
        }
        let t1 = std::time::Instant::now();
        let code = loop {
            if let Some(st) = child.try_wait().unwrap() {
                use std::os::unix::process::ExitStatusExt;
                break st.code().unwrap_or_else(|| -st.signal().unwrap_or(0));
            }
            if t1.elapsed().as_secs() > 20 {
                let _ = child.kill();
                let _ = child.wait();
                break -999;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let claims = std::fs::read_dir(out.join("_claims")).map_or(0, |d| d.count());
        if code != 130 || claims != 0 {
            failures.push(format!("SIG{name}: exit {code}, {claims} claims left"));
        }
    }
    // Temporary files of a dead process of this host, as kill -9 leaves them.
    let out = dir.join("TERM");
    let mut dead = std::process::Command::new("true").spawn().unwrap();
    let pid = dead.id();
    dead.wait().unwrap();
    let host: String = hostname()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    for p in [
        format!("_blocks/.block-000007.json.tmp-{host}-{pid}-3"),
        format!(".manifest.json.tmp-{host}-{pid}-4"),
        format!("runs/.part-000007.parquet.tmp-{host}-{pid}-5"),
    ] {
        std::fs::write(out.join(p), "half").unwrap();
    }
    let r = run_io(
        &[
            "run",
            s(&spec),
            "--out",
            s(&out),
            "--resume",
            "--quiet",
            "--shard",
            "0/50",
        ],
        Stdio::piped(),
        Stdio::piped(),
        Duration::from_secs(30),
    );
    failures.extend(r.expect("resume after signals", 0));
    let left = temporaries(&out);
    if !left.is_empty() {
        failures.push(format!("temporaries left after resume: {left:?}"));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}
