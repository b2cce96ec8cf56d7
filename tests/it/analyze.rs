//! theory_val_analyze_*: `analyze` accepts correct generators and rejects wrong ones.

use crate::cli::beaver;
use crate::common::run_fresh;
use beaver_mc::analysis::{analyze, AnalyzeOptions};
use beaver_mc::campaign::Campaign;
use beaver_mc::sim::Status;
use beaver_mc::turbulence::DrydenParams;
use std::path::PathBuf;

fn dataset(name: &str, turbulence: &str, integrator: &str) -> PathBuf {
    dataset_sized(name, turbulence, integrator, 40, 200.0)
}

fn dataset_sized(
    name: &str,
    turbulence: &str,
    integrator: &str,
    replicates: u64,
    duration_s: f64,
) -> PathBuf {
    let text = format!(
        r#"
[campaign]
name = "{name}"
seed = 4242
replicates = {replicates}
duration = {duration_s}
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
    assert_eq!(run_fresh(&c, &out).failed(), 0);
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

/// docs/design/turbulence.md §5.2: σ × 1.1 fails variance and PSD level; L × 1.3 fails the PSD tests
/// with the variance unchanged (asserted: its variance check passes); noise not scaled by
/// 1/Δt fails every check but the mean (27 of 30: a zero-mean process cannot fail it).
#[test]
fn theory_val_analyze_wrong_generators_fail() {
    let nominal = AnalyzeOptions::default().theory_override(Some(DrydenParams::OLOOP2));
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
        // … with the variance unchanged: σ is the same, only the spectrum's shape moved.
        assert!(
            !f.contains(&format!("{ch}:variance_ratio")),
            "L×1.3 moved the variance on {ch}: {f:?}"
        );
    }
    std::fs::remove_dir_all(out).unwrap();
    let out = dataset(
        "unscaled",
        "preset = \"oloop2\"\nnoise = \"per-step\"\nnoise_dt = 0.02",
        rk4,
    );
    // Without forcing, per-step cells are judged against their own (per-step) theory,
    // not the band-limited one …
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    let gusts: Vec<_> = a
        .results
        .iter()
        .filter(|r| r.kind == beaver_mc::analysis::VerdictKind::Gust)
        .collect();
    assert_eq!(gusts.len(), 3, "u, v, w judged");
    assert!(gusts
        .iter()
        .all(|r| r.applicable && r.note.contains("per-step") && r.variance_ratio_predicted < 0.05));
    // … and judged as band-limited they fail every statistic.
    let held = AnalyzeOptions::default().force_held_theory(true);
    let f = failing_checks(&out, &held);
    // Every check of every axis fails but the mean's, which cannot: the process is
    // zero-mean whatever its intensity (σ²h instead of σ², so a mean even closer to 0).
    // Of issue 33's checks, skewness cannot either (zero for a symmetric process of any
    // intensity), and n0_sampled and maxima see the correlation ρ, not the intensity;
    // crossings, marginal and kurtosis must fail.
    let scale_free = ["mean_over_sigma", "skewness", "n0_sampled", "maxima"];
    let all: Vec<String> = analyze(&out, &held)
        .unwrap()
        .results
        .iter()
        .flat_map(|r| {
            let v = r.verdict.as_ref().unwrap();
            v.checks
                .iter()
                .filter(|c| !scale_free.contains(&c.name.as_str()))
                .map(|c| format!("{}:{}", r.channel, c.name))
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(all.len(), 36, "12 checks × 3 axes: {all:?}");
    let f: Vec<String> = f
        .into_iter()
        .filter(|x| !scale_free.iter().any(|s| x.ends_with(&format!(":{s}"))))
        .collect();
    assert_eq!(
        f, all,
        "noise not scaled must fail every check but the scale-free ones"
    );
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
[[cells]]                # no step above min_step meets these tolerances: every run fails
integrator = { method = "rk45", rtol = 1e-13, atol = 1e-15, min_step = 0.005, min_step_policy = "fail" }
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
    // With --allow-partial it is analysed: the one committed block (block_size 2) holds
    // run 0 (cell 0, completed) and run 1 (cell 1, failed), too few to judge any cell —
    // not a pass (exit 1), and said so.
    let (code, so, se) = beaver(&["analyze", out.to_str().unwrap(), "--allow-partial"]);
    assert_eq!(code, 1, "{so}{se}");
    assert!(
        so.contains("1/3 blocks")
            && so.contains("\"completed\": 1, \"step_size_too_small\": 1")
            && so.contains("not a pass: no gust verdict was judged"),
        "{so}"
    );
    let (code, _, _) = beaver(&[
        "run",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]);
    assert_eq!(code, 1, "the failing cell's runs fail");
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    assert_eq!(a.runs_by_status.get(&Status::StepSizeTooSmall), Some(&3));
    // A cell whose theory applies but whose runs all failed is no evidence: not a pass.
    assert!(!a.pass);
    assert!(
        a.lacking_evidence
            .iter()
            .any(|w| w.contains("cell 1: too few completed runs")),
        "{:?}",
        a.lacking_evidence
    );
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
    // The report shows the excluded runs and the cell without theory, and does not fail.
    let (code, so, se) = beaver(&["report", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{so}{se}");
    let html = std::fs::read_to_string(out.join("report/index.html")).unwrap();
    assert!(
        html.contains("step_size_too_small: 3")
            && html.contains("n/a: fewer than 2 completed runs")
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// docs/design/turbulence.md §2.3 / §5.2: filters started at zero (as Simulink's transfer-function
/// blocks) fail the start-up test alone (mean square ≈ 0.57σ² over the first correlation
/// time); the stationary start passes it (in `theory_val_analyze_correct_generators_pass`).
/// One run holds about one independent sample of that mean square (SE ≈ √2/√M), so 300
/// runs resolve the 43 % deficit at > 5 SE; at 100 s the whole-run variance is low by only
/// τ/(2T) ≈ 1.7 %, inside its tolerance.
#[test]
fn theory_val_analyze_zero_filter_start_fails_only_the_startup_test() {
    let out = dataset_sized(
        "zero-start",
        "preset = \"oloop2\"\nnoise_dt = 0.02\nstart = \"zero\"",
        "method = \"rk4\"\nstep = 0.02",
        300,
        100.0,
    );
    let f = failing_checks(&out, &AnalyzeOptions::default());
    assert_eq!(
        f,
        vec!["ug_mps:startup", "vg_mps:startup", "wg_mps:startup"],
        "{f:?}"
    );
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    for r in &a.results {
        let st = r
            .verdict
            .as_ref()
            .unwrap()
            .checks
            .iter()
            .find(|c| c.name == "startup");
        let v = st.unwrap().value;
        // u: 1 − (1 − e^(−2))/2 ≈ 0.57 expected; v, w similar (docs/design/turbulence.md §2).
        assert!((-0.6..-0.3).contains(&v), "{}: startup {v}", r.channel);
    }
    std::fs::remove_dir_all(out).unwrap();
}

/// The aircraft response (V α β p q r θ φ nz) matches the linear model's prediction
/// (8-state reduction + Dryden filters, ZOH noise, start-up transient) where the linear
/// model must hold — small turbulence, σ = 0.25 m/s, where the second-order terms are
/// 1/16 of their size at σ = 1 — and a wrong prediction (σ × 1.1, i.e. power × 1.21) fails.
#[test]
fn theory_val_analyze_response_matches_the_linear_model() {
    let text = r#"
[campaign]
name = "an-response"
seed = 77
replicates = 80
duration = 60.0
output_rate = 50.0
block_size = 20
[campaign.psd]
nperseg = 256
[turbulence]
preset = "custom"
sigma_u = 0.25
sigma_v = 0.25
sigma_w = 0.25
noise_dt = 0.01
[integrator]
method = "rk4"
step = 0.01
"#;
    let c = Campaign::parse(text, "an-response.toml").unwrap();
    let out = std::env::temp_dir().join(format!("beaver-it-an-resp-{}", std::process::id()));
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let gated = AnalyzeOptions::default().gate_response(true);
    let a = analyze(&out, &gated).unwrap();
    let response: Vec<_> = a
        .results
        .iter()
        .filter(|r| r.kind == beaver_mc::analysis::VerdictKind::Response)
        .collect();
    assert_eq!(response.len(), 9);
    for r in &response {
        let v = r
            .verdict
            .as_ref()
            .unwrap_or_else(|| panic!("{}: {}", r.channel, r.note));
        for c in &v.checks {
            println!(
                "{} {}: {:+.4} ± {:.4} (limit {:.4})",
                r.channel, c.name, c.value, c.se, c.limit
            );
        }
        assert!(v.pass, "{}: {:?}", r.channel, v.checks);
    }
    assert!(a.pass && a.pass_response);
    let wrong = AnalyzeOptions::default()
        .gate_response(true)
        .theory_override(Some(
            DrydenParams::new(
                [0.275; 3],
                [150.0; 3],
                beaver_mc::turbulence::LengthConvention::Mil8785c,
            )
            .unwrap(),
        ));
    let a = analyze(&out, &wrong).unwrap();
    let mut responses = 0;
    for r in a
        .results
        .iter()
        .filter(|r| r.kind == beaver_mc::analysis::VerdictKind::Response)
    {
        responses += 1;
        let v = r.verdict.as_ref().unwrap();
        let bp = v.checks.iter().find(|c| c.name == "band_power").unwrap();
        assert!(!bp.pass, "{}: σ×1.1 not caught: {bp:?}", r.channel);
        // A linear response's power scales with σ²: against σ × 1.1 the band power is
        // low by ln 1.21 exactly, but for the nonlinear model's second-order departure
        // (2σ/V = 0.011 at σ = 0.25 m/s, V = 45 m/s) and the statistic's sampling error.
        let bound = 2.0 * 0.25 / 45.0 + 4.0 * bp.se;
        eprintln!(
            "{}: band power {:+.4} vs −ln 1.21 (bound {bound:.4})",
            r.channel, bp.value
        );
        assert!(
            (bp.value + 1.21f64.ln()).abs() < bound,
            "{}: {bp:?} (bound {bound})",
            r.channel
        );
    }
    assert_eq!(responses, 9, "V α β p q r θ φ nz judged");
    assert!(!a.pass);
    std::fs::remove_dir_all(out).unwrap();
}

/// A first-order (u-form) filter used for v and w is caught by the PSD tests against the
/// second-order Dryden v/w theory, while its variance is right (docs/design/turbulence.md §5.2).
#[test]
fn theory_val_first_order_filter_for_v_and_w_fails() {
    use beaver_mc::stats::ensemble::{compare, CellSeries, Reference, Tolerances};
    use beaver_mc::turbulence::noise::{NoiseStream, Stream};
    use beaver_mc::turbulence::spectra::{sampled_autocovariance, SampledModel};
    use beaver_mc::turbulence::Axis;
    use beaver_mc::welch::{Welch, WelchConfig};
    let p = DrydenParams::OLOOP2;
    let (v, dt, n, m) = (45.0, 0.02, 10_001usize, 40u64);
    let cfg = WelchConfig::half_overlap(1024);
    let mut welch = Welch::new(cfg).unwrap();
    for axis in [Axis::V, Axis::W] {
        let (sigma, l) = (p.sigma()[axis.index()], p.length()[axis.index()]);
        // Exact samples of the first-order process σ²e^(−V|τ|/L).
        let phi = (-v * dt / l).exp();
        let q = sigma * (1.0 - phi * phi).sqrt();
        let (mut means, mut mss, mut psds) = (vec![], vec![], vec![]);
        for run in 0..m {
            let mut s = NoiseStream::new(99, run, Stream::TurbV);
            let mut x = sigma * s.next();
            let xs: Vec<f64> = (0..n)
                .map(|_| {
                    let y = x;
                    x = phi * x + q * s.next();
                    y
                })
                .collect();
            let mean = xs.iter().sum::<f64>() / n as f64;
            means.push(mean);
            mss.push(xs.iter().map(|y| y * y).sum::<f64>() / n as f64);
            psds.push(welch.psd(&xs, 1.0 / dt));
        }
        let r = sampled_autocovariance(&p, axis, v, dt, SampledModel::Exact, n);
        let expected = welch.expected(&r, 1.0 / dt).unwrap();
        let series = CellSeries {
            means: &means,
            mean_squares: &mss,
            psds: &psds,
            n_samples: n,
            segments: cfg.segments(n),
        };
        let reference = Reference {
            r: Some(&r),
            expected: &expected,
            sigma,
            startup: None,
            tol: Tolerances::GUST,
            expected_mean_square: None,
        };
        let verdict = compare(&series, &reference, &welch);
        let get = |name: &str| verdict.checks.iter().find(|c| c.name == name).unwrap();
        println!("{axis:?}: {:?}", verdict.checks);
        assert!(
            get("variance_ratio").pass,
            "{axis:?}: the variance is right"
        );
        assert!(!get("log_bias").pass && !get("coverage").pass, "{axis:?}");
        assert!(!verdict.pass);
    }
}

/// `report` writes a PSD picture per cell and channel kind, a variance picture per
/// varying factor, as valid PNG (of the stated size) and SVG, and an index.html that
/// links every picture and lists every cell × channel verdict.
#[test]
fn report_writes_pictures_and_index() {
    let out = std::env::temp_dir().join(format!("beaver-it-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/quick.toml");
    let (code, so, se) = beaver(&["run", spec, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{so}{se}");
    let (code, so, se) = beaver(&["report", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{so}{se}");
    let rep = out.join("report");
    let html = std::fs::read_to_string(rep.join("index.html")).unwrap();
    for stem in [
        "psd_cell0_gusts",
        "psd_cell0_response",
        "psd_cell1_gusts",
        "psd_cell1_response",
        "variance_vs_integrator",
        "variance_vs_noise",
        "variance_vs_step_s",
    ] {
        let png = std::fs::read(rep.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}");
        // IHDR: width, height big-endian at bytes 16..24.
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        assert_eq!(w, 1350, "{stem}");
        let svg = std::fs::read_to_string(rep.join(format!("{stem}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{stem}"
        );
        assert!(
            html.contains(&format!("src=\"{stem}.svg\"")),
            "{stem} not linked"
        );
    }
    // Ungated response verdicts say why they are informative.
    assert!(
        html.contains("Aircraft response vs linear model: PASS (informative)")
            && html.contains("second order in the turbulence"),
        "index.html lacks the informative-verdict explanation"
    );
    for ch in ["ug_mps", "vg_mps", "wg_mps", "V_mps", "alpha_rad", "nz_g"] {
        assert_eq!(
            html.matches(&format!("<td class=l>{ch}</td>")).count(),
            6,
            "{ch}: one row per cell"
        );
    }
    // No temp files are left behind.
    assert!(std::fs::read_dir(&rep).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .starts_with('.')));
    std::fs::remove_dir_all(out).unwrap();
}
