//! Hostile input and hostile devices (issue 30): full devices on stdout and stderr,
//! FIFOs and devices as inputs, huge files, ranges and scales that hung the pictures,
//! clap's errors. Every case ends in bounded time and memory with the documented exit
//! status: 0 success, 1 a failed verdict or damaged dataset, 2 bad input in one line
//! `error: …`, 3 an I/O failure — never a panic (101), an abort (134) or a hang.
//!
//! `BEAVER_MC_HOSTILE_BIN` runs the corpus against another binary (how each case was
//! shown to fail before its fix).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The binary under test.
pub fn bin() -> String {
    std::env::var("BEAVER_MC_HOSTILE_BIN")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_beaver-mc").to_string())
}

/// Address space a case may use: a flood of memory aborts it instead of the machine.
const MEMORY_BOUND: u64 = 3 << 30;

/// How one case ended.
#[derive(Debug)]
pub struct Ended {
    /// Exit code, or minus the signal; -999 when it ran past its time bound.
    pub code: i32,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
    /// Seconds taken.
    pub secs: f64,
}

impl Ended {
    /// "ended with `code`", else what happened.
    pub fn expect(&self, what: &str, code: i32) -> Option<String> {
        (self.code != code).then(|| {
            format!(
                "{what}: exit {} (expected {code}) after {:.1} s, stderr {:?}",
                self.code,
                self.secs,
                self.stderr.chars().take(300).collect::<String>()
            )
        })
    }

    /// Exit 2 with one line `error: …` on stderr.
    pub fn expect_refusal(&self, what: &str) -> Option<String> {
        let lines: Vec<&str> = self
            .stderr
            .lines()
            .filter(|l| !l.trim().is_empty())
            .collect();
        let one = lines.len() == 1 && lines[0].starts_with("error: ") && lines[0].len() < 2000;
        if self.code == 2 && one {
            None
        } else {
            Some(format!(
                "{what}: exit {} after {:.1} s (expected 2 and one error line), stderr {:?}",
                self.code,
                self.secs,
                self.stderr.chars().take(300).collect::<String>()
            ))
        }
    }
}

/// Run `args` with the given stdout and stderr, bounded in time and memory.
pub fn run_io(args: &[&str], stdout: Stdio, stderr: Stdio, bound: Duration) -> Ended {
    use std::os::unix::process::{CommandExt, ExitStatusExt};
    let t0 = Instant::now();
    let mut cmd = Command::new(bin());
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr);
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: MEMORY_BOUND,
                rlim_max: MEMORY_BOUND,
            };
            libc::setrlimit(libc::RLIMIT_AS, &lim);
            Ok(())
        });
    }
    let mut child = cmd.spawn().expect("spawn");
    // Read the pipes on threads: a child writing much must not block on them.
    let take = |r: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut s = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut s);
            }
            String::from_utf8_lossy(&s).to_string()
        })
    };
    let out = take(child.stdout.take().map(|x| Box::new(x) as _));
    let err = take(child.stderr.take().map(|x| Box::new(x) as _));
    let code = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st.code().unwrap_or_else(|| -st.signal().unwrap_or(0));
        }
        if t0.elapsed() > bound {
            let _ = child.kill();
            let _ = child.wait();
            break -999;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Ended {
        code,
        stdout: out.join().unwrap(),
        stderr: err.join().unwrap(),
        secs: t0.elapsed().as_secs_f64(),
    }
}

/// Run `args` with both streams captured, 15 s at most.
pub fn run(args: &[&str]) -> Ended {
    run_io(
        args,
        Stdio::piped(),
        Stdio::piped(),
        Duration::from_secs(15),
    )
}

/// `/dev/full`, opened for writing.
pub fn dev_full() -> Stdio {
    Stdio::from(
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full"),
    )
}

/// A fresh temporary folder for case `name`.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("beaver-hostile30-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A campaign of 4 runs of 4 s in 2 blocks (a fraction of a second), `extra` appended
/// to its `[turbulence]` table.
pub fn tiny_spec(seed: u64, turbulence: &str) -> String {
    format!(
        "[campaign]\nname = \"tiny\"\nseed = {seed}\nreplicates = 4\nduration = 4.0\noutput_rate = 50.0\nwarmup = 0.0\nblock_size = 2\n\
         [campaign.psd]\nnperseg = 64\noverlap = 0.5\n[operating_point]\nspeed = 45.0\naltitude = 609.6\n\
         [turbulence]\n{turbulence}\nfilter = \"constant\"\nnoise = \"held\"\nnoise_dt = 0.01\n[integrator]\nstep = 0.01\n"
    )
}

/// The default turbulence of [`tiny_spec`].
pub const OLOOP2: &str = "preset = \"oloop2\"";

/// Write `spec` into `dir/name` and run it into `dir/out`: the dataset's path.
pub fn tiny_dataset(dir: &Path, name: &str, spec: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, spec).unwrap();
    let out = dir.join(name);
    let r = run(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(r.code, 0, "{r:?}");
    out
}

/// A FIFO at `path`.
pub fn mkfifo(path: &Path) {
    let st = Command::new("mkfifo").arg(path).status().expect("mkfifo");
    assert!(st.success());
}

fn report(failures: Vec<String>) {
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Item 1: a bode model with every state fixed is refused in one line.
#[test]
fn hostile_bode_every_state_fixed() {
    let all = "V,alpha,beta,p,q,r,psi,theta,phi,xe,ye,H";
    let cases: Vec<Vec<&str>> = vec![
        vec!["bode", "--input", "elevator", "--fix", "V,alpha,q,theta"],
        vec![
            "bode",
            "--input",
            "aileron",
            "--model",
            "lat",
            "--fix",
            "beta,p,r,phi",
        ],
        vec![
            "bode", "--input", "elevator", "--model", "full", "--fix", all,
        ],
    ];
    report(
        cases
            .iter()
            .filter_map(|c| run(c).expect_refusal(&format!("{c:?}")))
            .collect(),
    );
}

/// Item 2: standard output on a full device is an I/O failure (exit 3), never a panic;
/// `--help` there exits 0 with the text lost; a bad input with stderr full still 2.
#[test]
fn hostile_stdout_on_a_full_device() {
    let dir = tmp("stdout-full");
    let ds = tiny_dataset(&dir, "ds", &tiny_spec(1, OLOOP2));
    let ds = ds.to_str().unwrap();
    let bound = Duration::from_secs(15);
    let mut failures = vec![];
    for c in [
        vec!["trim"],
        vec!["trim", "--json"],
        vec!["linearize"],
        vec!["bode", "--input", "elevator", "--points", "5"],
        vec!["verify", ds],
        vec!["analyze", ds, "--no-stats"],
        vec!["analyze", ds, "--no-stats", "--json"],
    ] {
        let r = run_io(&c, dev_full(), Stdio::piped(), bound);
        failures.extend(r.expect(&format!("{c:?} > /dev/full"), 3));
    }
    let r = run_io(&["--help"], dev_full(), Stdio::piped(), bound);
    failures.extend(r.expect("--help > /dev/full", 0));
    let r = run_io(
        &["trim", "--speed", "nan"],
        Stdio::piped(),
        dev_full(),
        bound,
    );
    failures.extend(r.expect("bad input 2> /dev/full", 2));
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Item 3: a campaign with stderr on a full device (a Slurm log on a full disk)
/// completes and releases its claims.
#[test]
fn hostile_stderr_on_a_full_device_completes() {
    let dir = tmp("stderr-full");
    let spec = dir.join("tiny.toml");
    std::fs::write(&spec, tiny_spec(1, OLOOP2)).unwrap();
    let out = dir.join("ds");
    let r = run_io(
        &[
            "run",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        Stdio::piped(),
        dev_full(),
        Duration::from_secs(20),
    );
    let claims = std::fs::read_dir(out.join("_claims")).map_or(0, |d| d.count());
    let markers = std::fs::read_dir(out.join("_blocks")).map_or(0, |d| d.count());
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(r.code, 0, "{r:?}");
    assert_eq!((claims, markers), (0, 2));
}

/// Item 4: a picture over hundreds of decades is refused in one line (the table alone
/// is fine).
#[test]
fn hostile_bode_picture_over_huge_range() {
    let dir = tmp("bode-range");
    let mut failures = vec![];
    for ext in ["svg", "png"] {
        let p = dir.join(format!("w.{ext}"));
        let args = [
            "bode",
            "--input",
            "elevator",
            "--from",
            "1e-200",
            "--to",
            "1e200",
            "--out",
            p.to_str().unwrap(),
        ];
        failures.extend(run(&args).expect_refusal(&format!("{args:?}")));
    }
    let r = run(&[
        "bode", "--input", "elevator", "--from", "1e-200", "--to", "1e200", "--points", "5",
    ]);
    failures.extend(r.expect("table over 400 decades", 0));
    // No temporary file is left behind.
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
    if !left.is_empty() {
        failures.push(format!("left {left:?}"));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Records of an AR(1) process (the exact samples of the Dryden u filter at fs 50 Hz,
/// V 45 m/s, L 150 m) times `scale`, as CSV: 8 records of 2048 samples.
pub fn ar1_csv(scale: f64) -> String {
    let a = (-45.0f64 / 50.0 / 150.0).exp();
    let b = (1.0 - a * a).sqrt();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let mut normal = move || {
        let (u1, u2) = (uniform(), uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    };
    let mut s = String::from("run_index,u\n");
    for run in 0..8 {
        let mut x = normal();
        for _ in 0..2048 {
            s.push_str(&format!("{run},{:e}\n", x * scale));
            x = a * x + b * normal();
        }
    }
    s
}

fn check_series_args<'a>(file: &'a str, sigma: &'a str) -> Vec<&'a str> {
    vec![
        "check-series",
        file,
        "--column",
        "u",
        "--component",
        "u",
        "--fs",
        "50",
        "--speed",
        "45",
        "--length",
        "150",
        "--sigma",
        sigma,
        "--nperseg",
        "256",
    ]
}

/// Item 5: pictures of PSDs at subnormal scales end (the values that cannot be drawn on
/// a log axis are left out), for check-series and for a campaign's report.
#[test]
fn hostile_reports_at_tiny_scales_end() {
    let dir = tmp("tiny-scale");
    let mut failures = vec![];
    for (scale, sigma) in [(1e-160, "1e-160"), (1e-161, "1e-161")] {
        let f = dir.join(format!("s{sigma}.csv"));
        std::fs::write(&f, ar1_csv(scale)).unwrap();
        let rep = dir.join(format!("rep{sigma}"));
        let mut args = check_series_args(f.to_str().unwrap(), sigma);
        args.extend(["--report", rep.to_str().unwrap()]);
        let r = run_io(
            &args,
            Stdio::piped(),
            Stdio::piped(),
            Duration::from_secs(20),
        );
        if !(r.code == 0 || r.code == 1) {
            failures.extend(r.expect(&format!("check-series at {sigma} --report"), 0));
        }
    }
    let turb = "preset = \"custom\"\nsigma_u = 1e-160\nsigma_v = 1e-160\nsigma_w = 1e-160\nlength_u = 150.0\nlength_v = 150.0\nlength_w = 150.0";
    let ds = tiny_dataset(&dir, "tinysigma", &tiny_spec(1, turb));
    let r = run_io(
        &["report", ds.to_str().unwrap()],
        Stdio::piped(),
        Stdio::piped(),
        Duration::from_secs(20),
    );
    failures.extend(r.expect("report of a campaign at sigma 1e-160", 0));
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Item 13: the verdict at σ = 1e-100 equals the verdict at σ = 1 on the same records.
#[test]
fn hostile_check_series_is_scale_free() {
    let dir = tmp("scale-free");
    let mut verdicts = vec![];
    for (scale, sigma) in [(1.0, "1"), (1e-100, "1e-100")] {
        let f = dir.join(format!("s{sigma}.csv"));
        std::fs::write(&f, ar1_csv(scale)).unwrap();
        let mut args = check_series_args(f.to_str().unwrap(), sigma);
        args.push("--json");
        let r = run(&args);
        assert!(r.code == 0 || r.code == 1, "{r:?}");
        let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
        let checks: Vec<(String, bool)> = v["results"][0]["verdict"]["checks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                (
                    c["name"].as_str().unwrap().to_string(),
                    c["pass"].as_bool().unwrap(),
                )
            })
            .collect();
        verdicts.push((r.code, checks));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(verdicts[0], verdicts[1]);
}

/// Item 6: FIFOs as inputs are refused at once (exit 2), never read.
#[test]
fn hostile_fifo_inputs_refused() {
    let dir = tmp("fifo-in");
    let fifo = dir.join("ff");
    mkfifo(&fifo);
    let f = fifo.to_str().unwrap();
    let spec = dir.join("initial.toml");
    std::fs::write(
        &spec,
        tiny_spec(1, OLOOP2).replace("speed = 45.0\naltitude = 609.6\n", "initial = \"ff\"\n"),
    )
    .unwrap();
    let s = spec.to_str().unwrap();
    let mut failures = vec![];
    for c in [
        check_series_args(f, "1"),
        vec!["simulate", "--initial", f, "--duration", "1"],
        vec!["run", f, "--dry-run"],
        vec!["run", s, "--dry-run"],
    ] {
        let r = run_io(&c, Stdio::piped(), Stdio::piped(), Duration::from_secs(10));
        failures.extend(r.expect_refusal(&format!("{c:?}")));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Item 7: devices and huge files as inputs are refused in bounded memory and time.
#[test]
fn hostile_unbounded_inputs_refused() {
    let dir = tmp("unbounded");
    let big = dir.join("big.csv");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(2 << 30)
        .unwrap(); // 2 GB of NUL bytes, sparse
    let big_spec = dir.join("big.toml");
    std::fs::File::create(&big_spec)
        .unwrap()
        .set_len(2 << 30)
        .unwrap();
    let spec = dir.join("initial.toml");
    std::fs::write(
        &spec,
        tiny_spec(1, OLOOP2).replace(
            "speed = 45.0\naltitude = 609.6\n",
            "initial = \"/dev/zero\"\n",
        ),
    )
    .unwrap();
    let mut failures = vec![];
    for c in [
        check_series_args("/dev/zero", "1"),
        check_series_args(big.to_str().unwrap(), "1"),
        vec!["simulate", "--initial", "/dev/zero", "--duration", "1"],
        vec!["run", "/dev/zero", "--dry-run"],
        vec!["run", big_spec.to_str().unwrap(), "--dry-run"],
        vec!["run", spec.to_str().unwrap(), "--dry-run"],
    ] {
        let r = run_io(&c, Stdio::piped(), Stdio::piped(), Duration::from_secs(10));
        failures.extend(r.expect_refusal(&format!("{c:?}")));
        if r.stderr.contains('\0') {
            failures.push(format!("{c:?}: NUL bytes on stderr"));
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Item 16: clap's errors in one line `error: …` (exit 2), pointing to --help.
#[test]
fn hostile_clap_errors_in_one_line() {
    let cases: Vec<Vec<&str>> = vec![
        vec![
            "check-series",
            "x.csv",
            "--column",
            "u",
            "--component",
            "x",
            "--fs",
            "50",
            "--speed",
            "45",
            "--length",
            "1",
            "--sigma",
            "1",
        ],
        vec![
            "check-series",
            "x.csv",
            "--column",
            "u",
            "--component",
            "u",
            "--fs",
            "50",
            "--speed",
            "45",
            "--length",
            "1",
            "--sigma",
            "1",
            "--nperseg",
            "1e3",
        ],
        vec!["trim", "--gamma", "abc"],
        vec!["run", "x.toml", "--threads", "-1"],
        vec!["bode", "--input", "elevator", "--points", "-5"],
        vec!["run", "x.toml", "--shard", "-1/2"],
        vec!["slurm", "x.toml", "--tasks", "-3"],
        vec!["simulate", "--initial", "a.json", "--speed", "40"],
        vec!["trim", "--speed", "40", "--speed", "41"],
        vec!["bode"],
        vec!["check-series", "x.csv"],
        vec!["no-such-command"],
    ];
    let mut failures = vec![];
    for c in &cases {
        let r = run(c);
        failures.extend(r.expect_refusal(&format!("{c:?}")));
        if !r.stderr.contains("--help") {
            failures.push(format!("{c:?}: no pointer to --help: {:?}", r.stderr));
        }
    }
    report(failures);
}

/// Item 17: verify of a path that is not a dataset exits 2 (as its --help says).
#[test]
fn hostile_verify_of_not_a_dataset() {
    let dir = tmp("not-a-dataset");
    let file = dir.join("file.txt");
    std::fs::write(&file, "x").unwrap();
    let mut failures = vec![];
    for p in [
        "/nonexistent-beaver",
        dir.to_str().unwrap(),
        file.to_str().unwrap(),
        "/dev/null",
    ] {
        failures.extend(run(&["verify", p]).expect_refusal(&format!("verify {p}")));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}

/// Files under `dir` whose names hold `.tmp-` (temporaries of atomic writes).
pub fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() && !p.is_symlink() {
            out.extend(temporaries(&p));
        } else if e.file_name().to_string_lossy().contains(".tmp-") {
            out.push(p);
        }
    }
    out
}

/// Item 14: a full disk is an I/O failure (exit 3) for every writer, and no temporary
/// file is left behind. Needs a small tmpfs (mount, as root); skipped where mounting
/// is not permitted.
#[test]
fn hostile_full_disk_is_an_io_failure() {
    let dir = tmp("full-disk");
    let mnt = dir.join("mnt");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=2m", "tmpfs"])
        .arg(&mnt)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("hostile_full_disk_is_an_io_failure: skipped (cannot mount a tmpfs here)");
        std::fs::remove_dir_all(&dir).unwrap();
        return;
    }
    let ds = tiny_dataset(&dir, "ds", &tiny_spec(1, OLOOP2));
    let spec = dir.join("ds.toml");
    let csv = dir.join("s.csv");
    std::fs::write(&csv, ar1_csv(1.0)).unwrap();
    // Fill the device.
    {
        use std::io::Write;
        let mut f = std::fs::File::create(mnt.join("filler")).unwrap();
        let chunk = vec![0u8; 1 << 16];
        while f.write_all(&chunk).is_ok() {}
        let _ = f.sync_all();
    }
    let m = |name: &str| mnt.join(name).to_str().unwrap().to_string();
    let (run_out, sim_out, stats_out, rep_out, svg, cs_out) = (
        m("run"),
        m("sim.parquet"),
        m("stats"),
        m("report"),
        m("w.svg"),
        m("cs"),
    );
    let (ds, spec, csv) = (
        ds.to_str().unwrap(),
        spec.to_str().unwrap(),
        csv.to_str().unwrap(),
    );
    let mut cs = check_series_args(csv, "1");
    cs.extend(["--report", &cs_out]);
    let cases: Vec<Vec<&str>> = vec![
        vec!["run", spec, "--out", &run_out, "--quiet"],
        vec!["simulate", "--duration", "2", "--out", &sim_out],
        vec!["analyze", ds, "--stats-out", &stats_out],
        vec!["report", ds, "--out", &rep_out, "--no-stats"],
        vec![
            "bode", "--input", "elevator", "--points", "5", "--out", &svg,
        ],
        cs,
    ];
    let mut failures = vec![];
    for c in &cases {
        let r = run_io(c, Stdio::piped(), Stdio::piped(), Duration::from_secs(20));
        failures.extend(r.expect(&format!("{c:?} on a full disk"), 3));
    }
    let left = temporaries(&mnt);
    if !left.is_empty() {
        failures.push(format!("temporary files left: {left:?}"));
    }
    let _ = Command::new("umount").arg(&mnt).status();
    std::fs::remove_dir_all(&dir).unwrap();
    report(failures);
}
