//! von Kármán turbulence in the engine (issue 20): runs through the rational shaping
//! filters judged against the filters' own expected Welch estimate, the fit's distance
//! from the exact spectrum reported, wrong intensities caught, Dryden untouched.

use crate::common::{assert_sigma_x_1_1_fails, run_fresh};
use beaver_mc::analysis::{analyze, AnalyzeOptions, VerdictKind};
use beaver_mc::campaign::Campaign;

fn spec(spectrum: &str, replicates: u64) -> String {
    spec_with(spectrum, replicates, "constant")
}

fn spec_with(spectrum: &str, replicates: u64, filter: &str) -> String {
    format!(
        r#"
[campaign]
name = "vk"
seed = 2020
replicates = {replicates}
duration = 120.0
output_rate = 50.0
block_size = 16
[campaign.psd]
nperseg = 512
channels = ["ug_mps", "vg_mps", "wg_mps", "q_radps"]
[turbulence]
spectrum = {spectrum}
filter = "{filter}"
[integrator]
method = "rk4"
step = 0.01
"#
    )
}

/// `spectrum = ["dryden", "von-karman"]`, 32 replicates × 120 s of OLOOP2 intensity and
/// length (L = 150 m, V = 45 m/s): every gust verdict of both cells passes, the von
/// Kármán cell's against its filters' expected Welch estimate (ZOH noise, 0.01 s) with
/// the fit's distance from the exact spectrum reported (≤ 0.0146, the fit's bound), its
/// response verdicts present (informative for the nonlinear model; the linear model's
/// are judged in `theory_val_linear_model_through_von_karman_filters`), and σ × 1.1 in the theory caught on every
/// axis. The runs/ table has a `spectrum` column here, none in a Dryden-only campaign,
/// and the Dryden cell's gust statistics equal those of the Dryden-only campaign bit for
/// bit (common random numbers; `spectrum = dryden` changes nothing).
///
/// Defects tried: the von Kármán cell judged against the Dryden reference (u log-bias
/// +1.16: FAIL); the v, w filters without their (1 + √(8/3)τ)/(1 + τ) factor — the
/// statistics against the filters pass (simulation and theory share them), but the
/// verdicts' `spectrum_fit` check (0.99 > 0.10) fails them: why the filters' distance
/// from the exact spectrum is judged, not only reported. Not caught: the stationary start drawn from the
/// continuous covariance instead of the ZOH one (the difference lives in modes that
/// decay within a few milliseconds, below what a start-up window of L/V can see).
#[test]
fn theory_val_von_karman_campaign_against_its_filters() {
    let c = Campaign::parse(&spec(r#"["dryden", "von-karman"]"#, 32), "vk.toml").unwrap();
    let out = std::env::temp_dir().join(format!("beaver-it-vk-{}", std::process::id()));
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    let mut gusts = 0;
    for r in a.results.iter().filter(|r| r.kind == VerdictKind::Gust) {
        gusts += 1;
        let v = r
            .verdict
            .as_ref()
            .unwrap_or_else(|| panic!("{}: {}", r.channel, r.note));
        let bad: Vec<_> = v.checks.iter().filter(|c| !c.pass).collect();
        eprintln!(
            "cell {} {}: {} (fit {:.4}) {:?}",
            r.cell_index,
            r.channel,
            if v.pass { "PASS" } else { "FAIL" },
            r.spectrum_fit_max_abs_log,
            bad
        );
        assert!(v.pass, "cell {} {}", r.cell_index, r.channel);
        let fit = r.spectrum_fit_max_abs_log;
        let judged = v.checks.iter().find(|c| c.name == "spectrum_fit");
        if r.cell_index == 1 {
            assert!(fit > 0.0 && fit <= 0.0146, "{fit}");
            assert!(judged.is_some_and(|c| c.pass && c.value == fit));
        } else {
            assert!(fit.is_nan() && judged.is_none());
        }
    }
    assert_eq!(gusts, 6, "2 cells × 3 gust channels judged");
    assert!(a.pass, "{:?}", a.lacking_evidence);
    let q = a
        .results
        .iter()
        .find(|r| r.cell_index == 1 && r.channel == "q_radps")
        .unwrap();
    assert!(q.verdict.is_some(), "{}", q.note);
    assert_sigma_x_1_1_fails(&out, &[1], 3);
    // Columns, and Dryden unchanged.
    use beaver_mc::dataset::parquet::f64_column;
    let read = crate::common::runs_table;
    let mixed = read(&out);
    assert!(mixed[0].column_by_name("spectrum").is_some());
    let c0 = Campaign::parse(&spec(r#""dryden""#, 32), "vk0.toml").unwrap();
    let out0 = std::env::temp_dir().join(format!("beaver-it-vk0-{}", std::process::id()));
    assert_eq!(run_fresh(&c0, &out0).failed(), 0);
    let plain = read(&out0);
    assert!(plain[0].column_by_name("spectrum").is_none());
    for ch in ["ug_mps_var", "wg_mps_var", "q_radps_max"] {
        let (m, p) = (
            f64_column(&mixed, ch).unwrap(),
            f64_column(&plain, ch).unwrap(),
        );
        // Mixed: run 2r is the Dryden cell of replicate r.
        for r in 0..32 {
            assert_eq!(m[2 * r].to_bits(), p[r].to_bits(), "{ch} replicate {r}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&out0);
}

/// The discrete filter with von Kármán: exact samples of the continuous process (the
/// modal filters discretised in closed form, Van Loan's integral for a diagonal
/// system), judged against the exact sampled autocovariance of the filters: 32 × 120 s
/// pass on every axis, σ × 1.1 fails on every axis. Defects tried: the filters
/// discretised over twice noise_dt (FAIL). Not caught: the per-sample noise covariance
/// of the held-noise (ZOH) form instead of the exact one — at L = 150 m, V = 45 m/s and
/// 0.01 s the two sampled processes differ by less than 32 runs resolve.
#[test]
fn theory_val_von_karman_discrete_filter() {
    let c = Campaign::parse(&spec_with(r#""von-karman""#, 32, "discrete"), "vkd.toml").unwrap();
    let out = std::env::temp_dir().join(format!("beaver-it-vkd-{}", std::process::id()));
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    assert!(a.pass, "{:?}", a.lacking_evidence);
    let gusts: Vec<_> = a
        .results
        .iter()
        .filter(|r| r.kind == VerdictKind::Gust)
        .collect();
    assert_eq!(gusts.len(), 3);
    for r in &gusts {
        let v = r.verdict.as_ref().unwrap();
        eprintln!(
            "discrete {}: {:?}",
            r.channel,
            v.checks
                .iter()
                .map(|c| (c.name.as_str(), c.value))
                .collect::<Vec<_>>()
        );
        assert!(
            v.pass && r.spectrum_fit_max_abs_log <= 0.0146,
            "{}",
            r.channel
        );
    }
    assert_sigma_x_1_1_fails(&out, &[0], 3);
    let _ = std::fs::remove_dir_all(&out);
}

/// What the von Kármán spectrum has no counterpart for — another tool's discrete Dryden
/// form — and an unknown spectrum are one-line errors naming the key (not a silently
/// wrong run). (Per-step noise and the varying filter are supported:
/// `von_karman_modes`.)
#[test]
fn cli_von_karman_refuses_what_it_does_not_support() {
    use crate::cli::beaver;
    let (code, _, err) = beaver(&[
        "simulate",
        "--spectrum",
        "von-karman",
        "--filter",
        "hdbk-1797-discrete",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("turbulence.filter") && err.contains("von K"),
        "{err}"
    );
    let (code, _, err) = beaver(&["simulate", "--spectrum", "kolmogorov"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("dryden, von-karman"), "{err}");
}

/// `preset = "cs25-design"`: the FAR/CS-25 design envelope resolves to U_σref of the
/// rule's table at the cell's altitude (27.43 m/s at sea level, 90 ft/s; 79 ft/s =
/// 24.08 m/s from 24 000 ft) on every axis with L = 2 500 ft = 762 m, for the von Kármán
/// spectrum only (a Dryden cell is refused naming `turbulence.preset`); `simulate` takes
/// it too. Defect tried: the Dryden spectrum accepted (the refusal assertion fails).
#[test]
fn cs25_design_preset_resolves_the_rule_table() {
    let spec = |spectrum: &str, altitude: f64| {
        format!(
            r#"
[campaign]
name = "cs25"
replicates = 1
duration = 10.0
[campaign.psd]
nperseg = 256
[operating_point]
altitude = {altitude}
[turbulence]
preset = "cs25-design"
spectrum = "{spectrum}"
"#
        )
    };
    let c = Campaign::parse(&spec("von-karman", 0.0), "cs25.toml").unwrap();
    let cell = &c.cells[0];
    assert!((cell.sigma_w_mps - 27.432).abs() < 1e-9 && (cell.sigma_u_mps - 27.432).abs() < 1e-9);
    assert!((cell.length_v_m - 762.0).abs() < 1e-9);
    let high = Campaign::parse(&spec("von-karman", 9000.0), "cs25.toml").unwrap();
    assert!((high.cells[0].sigma_v_mps - 79.0 * 0.3048).abs() < 1e-9);
    let e = Campaign::parse(&spec("dryden", 0.0), "cs25.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("turbulence.preset") && e.contains("von K"),
        "{e}"
    );
    let bin = env!("CARGO_BIN_EXE_beaver-mc");
    let out = std::process::Command::new(bin)
        .args([
            "simulate",
            "--turbulence",
            "cs25-design",
            "--duration",
            "1",
            "--out",
        ])
        .arg(std::env::temp_dir().join("beaver-cs25.parquet"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

/// The linear model (OLOOP1-L) flown through the von Kármán filters (held noise at
/// 0.01 s, OLOOP2 σ = 1 m/s, L = 150 m, V = 45 m/s), without and with the rotational
/// gusts, 32 × 120 s per cell: every response verdict of both cells (V, α, β, p, q, r,
/// θ, φ, nz — always gated for a linear cell) passes against the 28-state response model
/// of `stats::response` (the modal filters with their gust-rate feed-through, the
/// engine's ZOH stationary start), as do the gusts. The theory is exact up to the
/// integrator (rk4 at 0.01 s over the filters' closed-form gusts), so the tolerances are
/// the statistical ones of `Tolerances::RESPONSE`, nothing widened.
///
/// Measured (seed 2021): log-bias of α +0.019, nz +0.020 (SE 0.005) in both cells; the
/// Dryden twin of the same campaign (`spectrum = ["von-karman", "dryden"]`, common random
/// numbers) gives α +0.014, nz +0.015, and at rk4 0.0025 s the von Kármán cell gives
/// α +0.015, nz +0.016 (Dryden unchanged): the integrator's share at 0.01 s is ≈ 0.004
/// (the filters' fast modes, ω up to 1 684 V/(aL) ≈ 380 rad/s, forcing rk4 within a step),
/// the rest this seed's shared fluctuation — far inside the 0.05 floor.
///
/// Defects tried: the noise feed-through Σ c_i ω_i of ġ dropped (V log-bias +0.65,
/// band power −0.97: FAIL); the Dryden response model for the von Kármán cell (V
/// log-bias +1.17: FAIL). Not caught: the filters started from the continuous
/// stationary covariance instead of the ZOH one (every figure unchanged to 4 digits:
/// the difference lives in modes that decay within milliseconds);
/// `stats::response::tests_von_karman` catches it.
#[test]
fn theory_val_linear_model_through_von_karman_filters() {
    let toml = r#"
[campaign]
name = "vklin"
seed = 2021
replicates = 32
duration = 120.0
output_rate = 50.0
block_size = 16
[campaign.psd]
nperseg = 512
channels = ["ug_mps", "vg_mps", "wg_mps", "V_mps", "alpha_rad", "beta_rad", "p_radps", "q_radps", "r_radps", "theta_rad", "phi_rad", "nz_g"]
[operating_point]
model = "linear"
[turbulence]
spectrum = "von-karman"
rotational = [false, true]
[integrator]
method = "rk4"
step = 0.01
"#;
    let c = Campaign::parse(toml, "vklin.toml").unwrap();
    let out = std::env::temp_dir().join(format!("beaver-it-vklin-{}", std::process::id()));
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    for cell in [0, 1] {
        let resp: Vec<_> = a
            .results
            .iter()
            .filter(|r| r.cell_index == cell && r.kind == VerdictKind::Response)
            .collect();
        assert_eq!(resp.len(), 9, "cell {cell}");
        for r in resp {
            let v = r
                .verdict
                .as_ref()
                .unwrap_or_else(|| panic!("cell {cell} {}: {}", r.channel, r.note));
            let show: Vec<_> = v
                .checks
                .iter()
                .filter(|c| c.name == "band_power" || c.name == "log_bias" || !c.pass)
                .map(|c| format!("{} {:.4} (limit {:.4})", c.name, c.value, c.limit))
                .collect();
            eprintln!(
                "cell {cell} {}: {} {show:?}",
                r.channel,
                if v.pass { "PASS" } else { "FAIL" }
            );
            assert!(v.pass, "cell {cell} {}: {:?}", r.channel, v.checks);
        }
    }
    assert!(a.pass, "{:?}", a.lacking_evidence);
    let _ = std::fs::remove_dir_all(&out);
}
