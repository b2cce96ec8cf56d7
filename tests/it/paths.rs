//! Paths no other test took (issue 37 item 6): the `simulate` flags in a successful
//! run against the library's run built field by field, the light/moderate/severe
//! presets judged against Dryden theory, and `analyze`/`report --no-verify`.

use beaver_mc::analysis::{analyze, AnalyzeOptions, VerdictKind};
use beaver_mc::campaign::Campaign;
use beaver_mc::integrate::{Method, MinStepPolicy, Settings};
use beaver_mc::sim::{
    FilterStart, FilterVariant, NoiseMode, RunBuilder, Spectrum, StartSetting, TurbulenceRequest,
};
use beaver_mc::trim::{TrimSpec, Vertical};
use beaver_mc::turbulence::{LengthConvention, Preset};
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_beaver-mc")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("beaver-it-paths-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(bin()).args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Every float column of a Parquet file, by name.
fn columns(path: &Path) -> Vec<(String, Vec<f64>)> {
    let (batches, _) = beaver_mc::dataset::parquet::read_parquet(path).unwrap();
    let schema = batches[0].schema();
    schema
        .fields()
        .iter()
        .map(|f| {
            let v = beaver_mc::dataset::parquet::f64_column(&batches, f.name()).unwrap();
            (f.name().clone(), v)
        })
        .collect()
}

/// The flags no successful run used before, each away from its default, give the run
/// the library makes from the same values set field by field (not through the flags'
/// own mapping): the same bits in every channel.
#[test]
fn cli_simulate_flags_make_the_librarys_run_bit_for_bit() {
    let dir = tmp("flags");
    let out = dir.join("run.parquet");
    let (code, _, err) = run(&[
        "simulate",
        "--duration",
        "3",
        "--integrator",
        "rk45",
        "--rtol",
        "1e-6",
        "--atol",
        "1e-8",
        "--min-step-policy",
        "fail",
        "--initial-step",
        "0.001",
        "--max-step",
        "0.05",
        "--turbulence",
        "custom",
        "--sigma-u",
        "1.5",
        "--sigma-v",
        "0.8",
        "--sigma-w",
        "1.2",
        "--length-u",
        "180",
        "--length-v",
        "200",
        "--length-w",
        "100",
        "--start",
        "zero",
        "--seed",
        "5",
        "--replicate",
        "2",
        "--speed",
        "50",
        "--altitude",
        "900",
        "--heading",
        "0.5",
        "--flaps",
        "0.1",
        "--rpm",
        "1900",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let request = TurbulenceRequest {
        preset: Preset::Custom,
        sigma_mps: [1.5, 0.8, 1.2],
        length_m: [180.0, 200.0, 100.0],
        convention: LengthConvention::Mil8785c,
        spectrum: Spectrum::Dryden,
        filter: FilterVariant::Constant,
        noise: NoiseMode::Held,
        noise_dt_s: 0.01,
        start: StartSetting::Given(FilterStart::Zero),
        rotational: false,
    };
    let spec = RunBuilder::new()
        .trim(TrimSpec {
            v_mps: 50.0,
            h_m: 900.0,
            psi_rad: 0.5,
            df_rad: 0.1,
            n_rpm: 1900.0,
            vertical: Vertical::Gamma(0.0),
            turn_rate_radps: 0.0,
            zero_sideslip: false,
        })
        .duration_s(3.0)
        .integrator(Settings {
            method: Method::Rk45,
            step: None,
            rtol: 1e-6,
            atol: 1e-8,
            min_step: 0.0,
            max_step: 0.05,
            initial_step: Some(0.001),
            min_step_policy: MinStepPolicy::Fail,
        })
        .turbulence(request.resolve(900.0, false).unwrap())
        .seed(5)
        .replicate(2)
        .build()
        .unwrap();
    let lib = beaver_mc::simulate(&spec).unwrap();
    assert_eq!(lib.status, beaver_mc::sim::Status::Completed);
    let file = columns(&out);
    assert_eq!(file.len(), 38);
    for (name, values) in &file {
        let want = lib.channel(name).unwrap();
        let same = values.len() == want.len()
            && values
                .iter()
                .zip(want)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "channel {name} differs from the library's run");
    }
    // ψ = 0.5 and the flaps, rpm and speed reached the trim: the recorded start.
    let psi = &file.iter().find(|(n, _)| n == "psi_rad").unwrap().1;
    assert!((psi[0] - 0.5).abs() < 1e-12);
    // The filters started at zero: the gusts are zero at t = 0.
    for g in ["ug_mps", "vg_mps", "wg_mps"] {
        assert_eq!(file.iter().find(|(n, _)| n == g).unwrap().1[0], 0.0, "{g}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// A steady coordinated turn and zero-sideslip flight simulate from their trims: the
/// run holds the trimmed yaw rate (turn) and β = 0 (zero sideslip) without turbulence,
/// to the integrator's tolerance.
#[test]
fn fdc_val_turn_and_zero_sideslip_runs_hold_their_trim() {
    let dir = tmp("turn");
    for (flags, channel, want) in [
        (vec!["--turn-rate", "0.05"], "r_radps", None),
        (vec!["--zero-sideslip"], "beta_rad", Some(0.0)),
    ] {
        let out = dir.join("run.parquet");
        let mut args = vec![
            "simulate",
            "--duration",
            "5",
            "--turbulence",
            "none",
            "--integrator",
            "rk4",
            "--step",
            "0.01",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(flags.iter());
        let (code, _, err) = run(&args);
        assert_eq!(code, 0, "{flags:?}: {err}");
        let c = columns(&out);
        let x = &c.iter().find(|(n, _)| n == channel).unwrap().1;
        let start = want.unwrap_or(x[0]);
        assert!(
            want.is_some() || x[0].abs() > 1e-3,
            "{flags:?}: no yaw rate at the start"
        );
        let drift = x.iter().map(|v| (v - start).abs()).fold(0.0, f64::max);
        // rk4 at 0.01 s on a trimmed state: the residual 1e-10 and the local error
        // O(h^5) keep the state within 1e-6 over 5 s.
        assert!(drift < 1e-6, "{flags:?}: {channel} drifts by {drift:e}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// Run campaign `spec` (`cells` cells, 8 replicates each), analyse it, and require
/// every gust verdict of every cell to be judged and to pass (and, when `all_complete`,
/// every run to complete); the analysis.
fn gusts_all_pass(
    spec: &str,
    name: &str,
    cells: u64,
    all_complete: bool,
) -> beaver_mc::analysis::Analysis {
    let c = Campaign::parse(spec, &format!("{name}.toml")).unwrap();
    assert_eq!(c.n_cells(), cells);
    let out = tmp(name).join("ds");
    let summary = crate::common::run_fresh(&c, &out);
    let completed = summary
        .runs_by_status
        .get(&beaver_mc::sim::Status::Completed);
    if all_complete {
        assert_eq!(completed, Some(&(8 * cells)));
    }
    let an = analyze(&out, &AnalyzeOptions::default()).unwrap();
    let judged: Vec<_> = an
        .results
        .iter()
        .filter(|r| r.kind == VerdictKind::Gust && !r.informative)
        .filter_map(|r| r.verdict.as_ref().map(|v| (r, v)))
        .collect();
    assert_eq!(
        judged.len() as u64,
        3 * cells,
        "every gust of every cell judged"
    );
    for (r, v) in judged {
        assert!(
            v.pass,
            "cell {} {}: {:?}",
            r.cell_index,
            r.channel,
            v.failed()
        );
    }
    assert!(an.pass);
    std::fs::remove_dir_all(out.parent().unwrap()).unwrap();
    an
}

/// The MIL-F-8785C light, moderate and severe presets, simulated in one campaign and
/// judged: every gust verdict is applicable, judged and passes against the theory of the
/// cell's own σ and L, and the three intensities differ.
#[test]
fn theory_val_presets_light_moderate_severe_pass_dryden_theory() {
    let spec = r#"
        [campaign]
        name = "presets"
        replicates = 8
        duration = 60.0
        block_size = 4
        [campaign.psd]
        nperseg = 256
        channels = ["ug_mps", "vg_mps", "wg_mps"]
        [turbulence]
        preset = ["light", "moderate", "severe"]
        [integrator]
        method = "rk4"
        step = 0.01
    "#;
    // Severe turbulence may take a run out of the envelope (recorded, excluded).
    let an = gusts_all_pass(spec, "presets", 3, false);
    let sigma: Vec<f64> = an.cells.iter().map(|c| c.sigma_w_mps).collect();
    assert!(sigma[0] < sigma[1] && sigma[1] < sigma[2], "{sigma:?}");
}

/// `analyze --no-verify` and `report --no-verify` skip the integrity check: a dataset
/// whose marker records a wrong checksum (its parts intact) is refused by default (exit
/// 2) and analysed with the flag, to the intact dataset's verdicts, byte for byte.
#[test]
fn cli_no_verify_skips_the_integrity_check_only() {
    let dir = tmp("noverify");
    let spec = dir.join("tiny.toml");
    std::fs::write(
        &spec,
        super::hostile_io::tiny_spec(3, super::hostile_io::OLOOP2),
    )
    .unwrap();
    let ds = dir.join("ds");
    let d = ds.to_str().unwrap();
    assert_eq!(
        run(&["run", spec.to_str().unwrap(), "--out", d, "--quiet"]).0,
        0
    );
    let intact = run(&["analyze", d, "--json", "--no-stats"]);
    let marker = ds.join("_blocks/block-000000.json");
    let text = std::fs::read_to_string(&marker).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    let sha = m["files"][0]["sha256"].as_str().unwrap().to_string();
    let forged = format!(
        "{}{}",
        &sha[..63],
        if sha.ends_with('0') { "1" } else { "0" }
    );
    m["files"][0]["sha256"] = serde_json::Value::String(forged);
    std::fs::write(&marker, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let (code, _, err) = run(&["analyze", d, "--json", "--no-stats"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("damaged dataset"), "{err}");
    let skipped = run(&["analyze", d, "--json", "--no-stats", "--no-verify"]);
    assert_eq!(skipped.0, intact.0, "{}", skipped.2);
    assert_eq!(skipped.1, intact.1);
    assert_eq!(run(&["report", d]).0, 2);
    // `report` exits 0 once the report is written, whatever the verdicts.
    let (code, _, err) = run(&["report", d, "--no-verify"]);
    assert_eq!(code, 0, "{err}");
    assert!(ds.join("report/index.html").exists());
    std::fs::remove_dir_all(dir).unwrap();
}

/// Adams and Gear (the multistep methods) under a statistical verdict: a campaign of
/// each on held noise passes Dryden theory (gusts) like the one-step methods.
#[test]
fn theory_val_adams_and_gear_campaigns_pass_dryden_theory() {
    let spec = r#"
        [campaign]
        name = "multistep"
        replicates = 8
        duration = 60.0
        block_size = 4
        [campaign.psd]
        nperseg = 256
        channels = ["ug_mps", "vg_mps", "wg_mps"]
        [turbulence]
        preset = "oloop2"
        [integrator]
        method = ["adams", "gear"]
        rtol = 1e-7
        atol = 1e-7
    "#;
    gusts_all_pass(spec, "multistep", 2, true);
}
