//! Hostile input (issue 17): a corpus of malformed campaign specs and flags, made from
//! the shipped campaigns, must each end with exit 0 (a valid spec) or exit 2 and one
//! line starting `error:` — never a panic (101), an abort (134), a signal, or a run past
//! the time bound. Which of the two each spec case must give is named: the cases that
//! must be accepted are listed in tests/data/hostile_accepted.txt (reviewed: a value
//! the documented ranges allow, or a deleted key with a documented default); every other
//! case must be refused, and no non-finite value may be on the list.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Each case gets this long; `--dry-run` must answer in bounded time for any spec.
const TIME_BOUND: Duration = Duration::from_secs(20);

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_beaver-mc")
}

/// Run `args` with a time bound: (exit code or -signal, stdout, stderr, elapsed).
fn run_bounded(args: &[&str]) -> (i32, String, String, Duration) {
    use std::os::unix::process::ExitStatusExt;
    let t0 = Instant::now();
    let mut child = Command::new(bin())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let o = child.wait_with_output().unwrap();
            let code = st.code().unwrap_or_else(|| -st.signal().unwrap_or(0));
            return (
                code,
                String::from_utf8_lossy(&o.stdout).into(),
                String::from_utf8_lossy(&o.stderr).into(),
                t0.elapsed(),
            );
        }
        if t0.elapsed() > TIME_BOUND {
            let _ = child.kill();
            let _ = child.wait();
            return (-9, String::new(), "timed out".into(), t0.elapsed());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The verdict on one case: a clean success or a clean refusal.
fn check(what: &str, r: (i32, String, String, Duration)) -> Option<String> {
    check_expecting(what, r, None)
}

/// The verdict on one case whose outcome is named: `Some(true)` must exit 0,
/// `Some(false)` must be refused cleanly, `None` either.
fn check_expecting(
    what: &str,
    (code, _out, err, t): (i32, String, String, Duration),
    accept: Option<bool>,
) -> Option<String> {
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    let refused =
        code == 2 && lines.len() == 1 && lines[0].starts_with("error: ") && lines[0].len() < 2000;
    match (code, accept) {
        (0, Some(false)) => Some(format!("{what}: accepted (exit 0), expected a refusal")),
        _ if refused && accept == Some(true) => {
            Some(format!("{what}: refused, expected exit 0: {}", lines[0]))
        }
        (0, _) => None,
        _ if refused => None,
        _ => Some(format!(
            "{what}: exit {code} after {:.1} s, stderr {:?}",
            t.as_secs_f64(),
            err.chars().take(400).collect::<String>()
        )),
    }
}

/// Every (table path, key) with a numeric value in `t`.
fn numeric_keys(t: &toml::Table, prefix: &str, out: &mut Vec<Vec<String>>) {
    for (k, v) in t {
        let mut path: Vec<String> = prefix
            .split('.')
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect();
        path.push(k.clone());
        match v {
            toml::Value::Table(sub) => numeric_keys(sub, &path.join("."), out),
            toml::Value::Float(_) | toml::Value::Integer(_) => out.push(path),
            toml::Value::Array(a)
                if a.iter().all(|x| x.is_float() || x.is_integer()) && !a.is_empty() =>
            {
                out.push(path)
            }
            _ => {}
        }
    }
}

fn set(t: &mut toml::Table, path: &[String], v: Option<toml::Value>) {
    let (last, head) = path.split_last().unwrap();
    let mut cur = t;
    for p in head {
        cur = cur
            .get_mut(p)
            .and_then(|x| x.as_table_mut())
            .expect("a table");
    }
    match v {
        Some(v) => {
            cur.insert(last.clone(), v);
        }
        None => {
            cur.remove(last);
        }
    }
}

/// The spec cases of one shipped campaign: each numeric key set to hostile values,
/// each key deleted or given a wrong type, an unknown key.
fn cases_of(text: &str) -> Vec<(String, String)> {
    let base: toml::Table = toml::from_str(text).unwrap();
    let mut keys = vec![];
    numeric_keys(&base, "", &mut keys);
    let mut out = vec![];
    let hostile: Vec<(&str, toml::Value)> = vec![
        ("nan", toml::Value::Float(f64::NAN)),
        ("inf", toml::Value::Float(f64::INFINITY)),
        ("-inf", toml::Value::Float(f64::NEG_INFINITY)),
        ("0", toml::Value::Integer(0)),
        ("-1", toml::Value::Integer(-1)),
        ("huge", toml::Value::Float(1e300)),
        ("tiny", toml::Value::Float(1e-300)),
        ("i64max", toml::Value::Integer(i64::MAX)),
        ("string", toml::Value::String("x".into())),
        ("table", toml::Value::Table(toml::Table::new())),
    ];
    for k in &keys {
        for (name, v) in &hostile {
            let mut t = base.clone();
            set(&mut t, k, Some(v.clone()));
            out.push((
                format!("{} = {name}", k.join(".")),
                toml::to_string(&t).unwrap(),
            ));
        }
        let mut t = base.clone();
        set(&mut t, k, None);
        out.push((
            format!("{} deleted", k.join(".")),
            toml::to_string(&t).unwrap(),
        ));
    }
    let mut t = base.clone();
    t.insert("no_such_section".into(), toml::Value::Integer(1));
    out.push(("unknown key".into(), toml::to_string(&t).unwrap()));
    out.push((
        "duplicate key".into(),
        format!("{text}\n[campaign]\nname = \"again\"\n"),
    ));
    out
}

fn write_case(dir: &Path, i: usize, text: &[u8]) -> PathBuf {
    let p = dir.join(format!("case-{i}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// The cases of the corpus that must be accepted (exit 0); every other must be refused.
const ACCEPTED: &str = include_str!("../data/hostile_accepted.txt");

/// The corpus over every shipped campaign, through `run --dry-run`. Each case's outcome
/// is named (accepted: tests/data/hostile_accepted.txt; refused: every other case), so a
/// value that is silently accepted where it must be refused fails (before, exit 0 passed
/// for every case). Defect tried: the finiteness check of src/campaign/axes.rs dropped —
/// `integrator.max_step = inf` accepted in min-step.toml and oloop2.toml: FAIL.
#[test]
fn cli_hostile_specs_never_panic_abort_or_hang() {
    let dir = std::env::temp_dir().join(format!("beaver-mc-hostile-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let campaigns = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns");
    let mut cases: Vec<(String, Vec<u8>)> = vec![];
    for e in std::fs::read_dir(campaigns).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = std::fs::read_to_string(&p).unwrap();
            let n = p.file_name().unwrap().to_string_lossy().to_string();
            for (what, spec) in cases_of(&text) {
                cases.push((format!("{n}: {what}"), spec.into_bytes()));
            }
        }
    }
    // Grids and counts that would wrap or exhaust memory, and bytes that are not text.
    let quick = std::fs::read_to_string(format!("{campaigns}/quick.toml")).unwrap();
    let many: Vec<String> = (1..=1000).map(|i| format!("{}.0", 40 + i % 10)).collect();
    let big_grid = format!(
        "[campaign]\nname = \"g\"\nreplicates = 1\nduration = 1.0\n[operating_point]\nspeed = [{0}]\naltitude = [{0}]\nrpm = [{0}]\n",
        many.join(",")
    );
    cases.push(("10^9-cell grid".into(), big_grid.into_bytes()));
    cases.push((
        "replicates wrap".into(),
        quick
            .replace("replicates = 8", "replicates = 4611686018427387905")
            .into_bytes(),
    ));
    cases.push((
        "block_size max".into(),
        quick
            .replace("block_size = 2 ", "block_size = 9223372036854775807 ")
            .into_bytes(),
    ));
    cases.push((
        "block_size 1e9".into(),
        quick
            .replace("block_size = 2 ", "block_size = 1000000000 ")
            .into_bytes(),
    ));
    cases.push((
        "duration 1e7".into(),
        quick
            .replace("duration = 20.0", "duration = 1e7")
            .into_bytes(),
    ));
    cases.push((
        "replicates 1e12".into(),
        quick
            .replace("replicates = 8", "replicates = 1000000000000")
            .into_bytes(),
    ));
    let mut bad_utf8 = quick.clone().into_bytes();
    bad_utf8.extend_from_slice(b"\n# \xff\xfe\n");
    cases.push(("non-UTF-8".into(), bad_utf8));
    cases.push((
        "deep nesting".into(),
        format!("x = {}1{}", "[".repeat(100_000), "]".repeat(100_000)).into_bytes(),
    ));
    // The named outcomes: the list of cases that must be accepted.
    let accepted_list = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/hostile_accepted.txt"
    );
    let accepted: std::collections::BTreeSet<&str> = ACCEPTED
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    for a in &accepted {
        assert!(
            !a.ends_with("= nan") && !a.ends_with("inf"),
            "{accepted_list}: a non-finite value cannot be a valid spec: {a}"
        );
        assert!(
            cases.iter().any(|(w, _)| w == a),
            "{accepted_list}: {a} is not a case of the corpus"
        );
    }
    let mut failures = vec![];
    let mut now_accepted = vec![];
    for (i, (what, text)) in cases.iter().enumerate() {
        let p = write_case(&dir, i, text);
        let r = run_bounded(&["run", "--dry-run", p.to_str().unwrap()]);
        if r.0 == 0 {
            now_accepted.push(what.as_str());
        }
        failures.extend(check_expecting(
            what,
            r,
            Some(accepted.contains(what.as_str())),
        ));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(cases.len() > 500, "{} cases", cases.len());
    if !failures.is_empty() {
        eprintln!(
            "cases accepted by this build ({}):\n{}",
            now_accepted.len(),
            now_accepted.join("\n")
        );
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// Hostile flags of `simulate` and `run`: refused in one line, or run in bounded time.
#[test]
fn cli_hostile_flags_never_panic_abort_or_hang() {
    let out = std::env::temp_dir().join(format!("beaver-mc-hostile-flags-{}", std::process::id()));
    let o = out.join("run.parquet");
    let o = o.to_str().unwrap();
    let quick = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/quick.toml");
    let qout = out.join("q");
    let qout = qout.to_str().unwrap();
    let cases: Vec<Vec<&str>> = vec![
        vec![
            "simulate",
            "--step",
            "1e-308",
            "--integrator",
            "rk4",
            "--out",
            o,
        ],
        vec!["simulate", "--output-rate", "1e23", "--out", o],
        vec!["simulate", "--duration", "1e9", "--out", o],
        vec![
            "simulate",
            "--atol",
            "1e-300",
            "--duration",
            "1",
            "--out",
            o,
        ],
        vec![
            "simulate",
            "--max-step",
            "1e-300",
            "--duration",
            "1",
            "--out",
            o,
        ],
        vec![
            "simulate",
            "--noise-dt",
            "1e-300",
            "--duration",
            "1",
            "--out",
            o,
        ],
        vec![
            "simulate",
            "--turbulence",
            "custom",
            "--length-u",
            "1e-300",
            "--duration",
            "1",
            "--out",
            o,
        ],
        vec!["simulate", "--speed", "nan", "--out", o],
        vec![
            "simulate",
            "--input",
            "elevator:block:amplitude=1,amplitude=2,start=1,duration=1",
            "--out",
            o,
        ],
        vec![
            "simulate",
            "--input",
            "elevator:block:amplitude=1,,start=1,duration=1",
            "--out",
            o,
        ],
        vec![
            "simulate",
            "--gust",
            "w:1-cos:amplitude=1,start=1,duration=3,",
            "--out",
            o,
        ],
        vec!["run", quick, "--out", qout, "--threads", "10000"],
        vec!["run", quick, "--out", qout, "--threads", "0"],
        vec!["run", quick, "--out", qout, "--shard", "3/2"],
    ];
    let mut failures = vec![];
    for c in &cases {
        let r = run_bounded(c);
        if r.0 == 0 && c[0] == "simulate" && (c.contains(&"--input") || c.contains(&"--gust")) {
            failures.push(format!("{c:?}: accepted a repeated key or a stray comma"));
        }
        failures.extend(check(&format!("{c:?}"), r));
    }
    let _ = std::fs::remove_dir_all(&out);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
