//! The historical per-step noise judged against its own theory (issue 18).

use beaver_mc::analysis::{analyze, AnalyzeOptions, VerdictKind};
use beaver_mc::campaign::Campaign;
use beaver_mc::integrate::{Method, Settings};
use beaver_mc::sim::{simulate, FilterStart, NoiseMode, RunSpec, TurbulenceSpec};
use beaver_mc::turbulence::per_step::PerStepProcess;
use beaver_mc::turbulence::{Axis, DrydenParams};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("beaver-it-ps-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const FIXED: &str = r#"
[campaign]
name = "per-step-fixed"
seed = 7
replicates = 40
duration = 60.0
output_rate = 20.0
[campaign.psd]
nperseg = 256
channels = ["ug_mps", "vg_mps", "wg_mps"]
[turbulence]
noise = ["per-step", "per-step-scaled"]
start = ["auto", "zero"]
[integrator]
method = "rk4"
step = [0.01, 0.05]
"#;

/// Per-step cells at a fixed step get gating gust verdicts against the per-step
/// process (both noise modes, stationary and zero start) and pass on the engine's own
/// runs; the predicted intensity follows σ²·h (per-step) or σ² (scaled) to the
/// discretisation's O(h·V/L). (Checked to fail when the analysis uses the held model's stationary
/// r[0] for a zero start, and when the run starts from the held filters' stationary
/// state — the old default, the start-up test then fails.) 20 Hz and 256-sample
/// segments put 62 bins in the test band, so the coverage rule's false-alarm rate is
/// about 0.3 % a verdict (at 30 bins it is 3.6 %).
#[test]
fn theory_val_per_step_fixed_step_verdicts() {
    let c = Campaign::parse(FIXED, "fixed.toml").unwrap();
    assert_eq!(c.n_cells(), 8);
    let out = tmp("fixed");
    super::common::run_fresh(&c, &out);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    for r in a.results.iter().filter(|r| r.kind == VerdictKind::Gust) {
        let cell = &c.cells[r.cell_index as usize];
        let v = r
            .verdict
            .as_ref()
            .unwrap_or_else(|| panic!("judged: {r:?}"));
        assert!(!r.informative && r.applicable);
        assert!(
            v.pass,
            "cell {} {}: {:?}",
            r.cell_index, r.channel, v.checks
        );
        let law = if cell.noise == NoiseMode::PerStep {
            cell.step_s
        } else {
            1.0
        };
        // The law is of the stationary process (from zero the record's mean holds the
        // start-up transient too).
        assert!(
            cell.start == FilterStart::Zero
                || (r.variance_ratio_predicted / law - 1.0).abs() < 0.02 + 0.4 * cell.step_s,
            "cell {} {}: {} vs {law}",
            r.cell_index,
            r.channel,
            r.variance_ratio_predicted
        );
        assert!(
            v.checks.iter().any(|c| c.name == "startup")
                && v.checks.iter().any(|c| c.name == "coverage")
        );
    }
    assert!(a.pass);
    std::fs::remove_dir_all(out).unwrap();
}

/// A prediction with the intensity × 1.1 fails the variance test of every axis, where
/// the right one passes: 200 runs × 120 s resolve the mean square to ~1.6 % (SE), so
/// a 10 % error is z ≈ 6.
#[test]
fn theory_val_per_step_wrong_intensity_fails() {
    let text = FIXED
        .replace("replicates = 40", "replicates = 200")
        .replace("duration = 60.0", "duration = 120.0")
        .replace(
            "noise = [\"per-step\", \"per-step-scaled\"]\nstart = [\"auto\", \"zero\"]",
            "noise = \"per-step\"",
        )
        .replace("step = [0.01, 0.05]", "step = 0.01");
    let c = Campaign::parse(&text, "wrong.toml").unwrap();
    assert_eq!(c.n_cells(), 1);
    let out = tmp("wrong");
    super::common::run_fresh(&c, &out);
    let var = |opts: &AnalyzeOptions| -> Vec<beaver_mc::stats::ensemble::Check> {
        let a = analyze(&out, opts).unwrap();
        a.results
            .iter()
            .filter(|r| r.kind == VerdictKind::Gust)
            .map(|r| {
                r.verdict
                    .as_ref()
                    .unwrap()
                    .checks
                    .iter()
                    .find(|c| c.name == "variance_ratio")
                    .unwrap()
                    .clone()
            })
            .collect()
    };
    let right = var(&AnalyzeOptions::default());
    assert!(right.iter().all(|c| c.pass), "{right:?}");
    let wrong = DrydenParams::new(
        [1.1f64.sqrt(); 3],
        [150.0; 3],
        beaver_mc::turbulence::LengthConvention::Mil8785c,
    )
    .unwrap();
    let wrong = var(&AnalyzeOptions::default().theory_override(Some(wrong)));
    assert!(wrong.iter().all(|c| !c.pass), "{wrong:?}");
    std::fs::remove_dir_all(out).unwrap();
}

/// Against an independent computation: the u gust of the per-step process simulated
/// directly in this test — its own normal generator, the continuous filter integrated
/// by forward Euler in 2000 sub-steps per step — has the mean square the theory
/// (matrix exponentials and Lyapunov equations) predicts, from zero and along the
/// start-up transient, within the Monte Carlo error (|z| < 3.5).
#[test]
fn theory_val_per_step_theory_matches_an_independent_simulation() {
    let p = DrydenParams::OLOOP2;
    let (v, h, m) = (45.0, 0.02, 5usize);
    let (a, b) = (v / 150.0, (2.0 * v / 150.0f64).sqrt()); // ẋ = −a x + w, u = b x
    let ps = PerStepProcess::new(&p, Axis::U, v, h, m, false, false);
    let mut state = 0x9e3779b97f4a7c15u64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let runs = 4000;
    let samples = [1usize, 3, 10, 40];
    let mut sums = vec![(0.0f64, 0.0f64); samples.len()];
    for _ in 0..runs {
        let mut x = 0.0f64;
        for n in 1..=*samples.last().unwrap() {
            for _ in 0..m {
                let w =
                    (-2.0 * uniform().ln()).sqrt() * (2.0 * std::f64::consts::PI * uniform()).cos();
                let sub = 2000;
                let dt = h / sub as f64;
                for _ in 0..sub {
                    x += dt * (w - a * x);
                }
            }
            if let Some(i) = samples.iter().position(|&s| s == n) {
                let g2 = (b * x).powi(2);
                sums[i].0 += g2;
                sums[i].1 += g2 * g2;
            }
        }
    }
    for (i, &n) in samples.iter().enumerate() {
        let mean = sums[i].0 / runs as f64;
        let sd = ((sums[i].1 / runs as f64 - mean * mean) / runs as f64).sqrt();
        let want = ps.expected_mean_square(n, 1);
        let z = (mean - want) / sd;
        assert!(
            z.abs() < 3.5,
            "sample {n}: simulated {mean:.5e} ± {sd:.1e}, theory {want:.5e}"
        );
    }
}

/// A run's own prediction (the covariance over its steps) equals the fixed-step theory
/// of the analysis: two formulations of one law.
#[test]
fn theory_val_run_prediction_equals_fixed_step_theory() {
    for noise in [NoiseMode::PerStep, NoiseMode::PerStepScaled] {
        let spec = RunSpec {
            duration_s: 20.0,
            output_rate_hz: 10.0,
            integrator: Settings::fixed(Method::Rk4, 0.02),
            turbulence: Some(TurbulenceSpec {
                noise,
                start: FilterStart::Zero,
                ..TurbulenceSpec::oloop2()
            }),
            ..RunSpec::default()
        };
        let out = simulate(&spec).unwrap();
        assert_eq!(out.predicted_ms.len(), 201);
        for ax in Axis::ALL {
            let ps = PerStepProcess::new(
                &DrydenParams::OLOOP2,
                ax,
                45.0,
                0.02,
                5,
                noise == NoiseMode::PerStepScaled,
                false,
            );
            for n in [0usize, 1, 7, 200] {
                let (got, want) = (
                    out.predicted_ms[n][ax.index()],
                    ps.expected_mean_square(n, 1),
                );
                assert!(
                    (got - want).abs() <= 1e-9 * want.abs().max(1e-300),
                    "{noise:?} {ax:?} {n}: {got} {want}"
                );
            }
        }
    }
}

/// Adaptive per-step cells: the default start is zero (the process has no stationary
/// state), `stationary` is refused, and the verdict against the runs' own predictions
/// is informative, never gating.
#[test]
fn per_step_adaptive_cells_are_informative_and_start_at_zero() {
    let text = FIXED
        .replace(
            "noise = [\"per-step\", \"per-step-scaled\"]\nstart = [\"auto\", \"zero\"]",
            "noise = \"per-step\"",
        )
        .replace(
            "method = \"rk4\"\nstep = [0.01, 0.05]",
            "method = \"rk45\"\nmin_step = 0.01",
        )
        .replace("replicates = 40", "replicates = 8");
    let c = Campaign::parse(&text, "adaptive.toml").unwrap();
    assert_eq!(c.cells[0].start, FilterStart::Zero);
    let out = tmp("adaptive");
    super::common::run_fresh(&c, &out);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    let gusts: Vec<_> = a
        .results
        .iter()
        .filter(|r| r.kind == VerdictKind::Gust)
        .collect();
    assert_eq!(gusts.len(), 3);
    for r in gusts {
        assert!(
            r.informative && r.verdict.is_some() && r.variance_ratio_predicted > 0.0,
            "{r:?}"
        );
    }
    let refused = Campaign::parse(
        &text.replace(
            "noise = \"per-step\"",
            "noise = \"per-step\"\nstart = \"stationary\"",
        ),
        "s.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        refused.contains("turbulence.start") && refused.contains("fixed step"),
        "{refused}"
    );
    std::fs::remove_dir_all(out).unwrap();
}
