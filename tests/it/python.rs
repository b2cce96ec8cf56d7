//! Python beside Rust: the pinned packages of analysis/requirements.txt and the
//! `beaver_mc` package built from python/ (maturin, sharing this target directory) in a
//! local venv; pyarrow reads a dataset as it stands; the package's pytest suite and the
//! notebooks run in it.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A venv under the cargo target dir with analysis/requirements.txt installed (once per
/// test process; the tests using it may run in parallel).
fn venv() -> PathBuf {
    static VENV: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    VENV.get_or_init(make_venv).clone()
}

fn make_venv() -> PathBuf {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pyenv");
    let py = root.join("bin/python");
    let req = Path::new(env!("CARGO_MANIFEST_DIR")).join("analysis/requirements.txt");
    let stamp = root.join(".requirements");
    let wanted = std::fs::read_to_string(&req).unwrap();
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(wanted.as_str()) {
        let ok = Command::new("python3")
            .args(["-m", "venv", "--clear"])
            .arg(&root)
            .status()
            .expect("python3 must be installed")
            .success();
        assert!(ok, "python3 -m venv failed");
        let o = Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "-r",
            ])
            .arg(&req)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "pip install failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        std::fs::write(&stamp, wanted).unwrap();
    }
    install_package(&root, &py);
    py
}

/// Build and install the package from python/ (`pip install ./python`, the documented
/// command, without build isolation so the pinned maturin of the venv is the backend).
/// Cargo reuses this test build's artifacts: the library's features are unified with
/// the package's (Cargo.toml), so only the bindings and their own crates compile.
fn install_package(root: &Path, py: &Path) {
    let path = format!(
        "{}:{}",
        root.join("bin").display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = Command::new(py)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "--no-build-isolation",
            "--no-deps",
            "--force-reinstall",
        ])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("python"))
        .env("PATH", path)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "building the Python package failed:\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// What a Python process printed (stdout then stderr), echoed to the test's output.
fn printed(o: &std::process::Output) -> String {
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    println!("{text}");
    text
}

/// The package's own tests (python/tests: against the CLI built here, bit for bit) and
/// the doctests of its modules.
#[test]
fn python_package_tests() {
    let py = venv();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = Command::new(py)
        .args([
            "-m",
            "pytest",
            "-p",
            "no:cacheprovider",
            "-q",
            "--doctest-modules",
        ])
        .arg(root.join("python/tests"))
        .args(["--pyargs", "beaver_mc"])
        .current_dir(root.join("python/tests"))
        .env("MPLBACKEND", "Agg")
        .env("BEAVER_MC_BIN", env!("CARGO_BIN_EXE_beaver-mc"))
        .output()
        .unwrap();
    let text = printed(&o);
    assert!(o.status.success(), "python/tests failed:\n{text}");
    assert!(!text.contains("PanicException"), "{text}");
}

#[test]
fn python_pyarrow_reads_the_dataset_as_it_stands() {
    let c = beaver_mc::campaign::Campaign::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/campaigns/quick.toml"
    )))
    .unwrap();
    let out = std::env::temp_dir().join(format!("beaver-it-py-{}", std::process::id()));
    crate::common::run_fresh(&c, &out);
    // A stray temporary file (as a crash leaves) must not disturb readers.
    std::fs::write(out.join("runs/.part-000009.parquet.tmp-1"), b"partial").unwrap();
    let py = venv();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("analysis/smoke_read_dataset.py");
    let o = Command::new(py).arg(script).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    println!("{v}");
    assert_eq!(v["runs"], c.n_runs());
    assert_eq!(v["runs"], v["n_runs_manifest"]);
    assert_eq!(v["psd_rows"], v["psd_rows_expected"]);
    assert_eq!(v["run_index_unique"], true);
    assert_eq!(v["ensemble_runs"], c.spec.campaign.replicates);
    // Frequency grid k·fs/nperseg up to Nyquist; densities finite and non-negative.
    let (fs, nperseg) = (c.spec.campaign.output_rate, c.spec.campaign.psd.nperseg);
    assert!((v["df_hz"].as_f64().unwrap() - fs / nperseg as f64).abs() < 1e-12);
    assert!((v["f_max_hz"].as_f64().unwrap() - fs / 2.0).abs() < 1e-12);
    assert_eq!(v["n_bins"], nperseg / 2 + 1);
    assert_eq!(v["psd_finite_nonnegative"], true);
    std::fs::remove_dir_all(out).unwrap();
}

/// The notebooks of analysis/ run top to bottom, headless, on the output of
/// campaigns/quick.toml (`run --report`), as `pytest --nbmake` runs them; a cell that
/// raises (their own assertions included) fails the test.
#[test]
fn python_notebooks_run_headless() {
    let out = std::env::temp_dir().join(format!("beaver-it-nb-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin = env!("CARGO_BIN_EXE_beaver-mc");
    let o = Command::new(bin)
        .arg("run")
        .arg(root.join("campaigns/quick.toml"))
        .arg("--out")
        .arg(&out)
        .args(["--report", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let py = venv();
    let o = Command::new(py)
        .args(["-m", "pytest", "--nbmake", "-p", "no:cacheprovider", "-q"])
        .arg(root.join("analysis"))
        .current_dir(root)
        .env("MPLBACKEND", "Agg")
        .env("BEAVER_MC_DATASET", &out)
        .env("BEAVER_MC_BIN", bin)
        .output()
        .unwrap();
    let text = printed(&o);
    assert!(o.status.success(), "notebooks failed:\n{text}");
    assert!(text.contains("4 passed"), "{text}");
    std::fs::remove_dir_all(out).unwrap();
}
