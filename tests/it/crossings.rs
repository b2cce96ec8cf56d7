//! Issue 33 in `analyze`: a small Dryden campaign (held noise through the constant
//! filters, and the exact discrete filter) whose every crossing, maxima, moment and
//! marginal verdict passes against the sampled theory, written to
//! `stats/crossings.parquet`; the same runs judged with σ × 1.1 in the theory fail them.

use beaver_mc::analysis::{analyze, write_stats, AnalyzeOptions, VerdictKind};
use beaver_mc::turbulence::DrydenParams;

const SPEC: &str = r#"
[campaign]
name = "crossings"
seed = 33
replicates = 128
duration = 60.0
output_rate = 50.0
block_size = 64
[campaign.psd]
nperseg = 512
channels = ["ug_mps", "vg_mps", "wg_mps"]
[turbulence]
preset = "oloop2"
noise = "held"
noise_dt = 0.02
[integrator]
method = "rk4"
step = 0.02
[[cells]]
turbulence = { filter = ["constant", "discrete"] }
"#;

const NEW_CHECKS: [&str; 6] = [
    "crossings",
    "marginal",
    "n0_sampled",
    "maxima",
    "skewness",
    "kurtosis",
];

/// Every gust channel of both cells has the six checks, all passing; `crossings.parquet`
/// holds a row per level and bin. Defect: σ × 1.1 in the theory fails crossings,
/// marginal and kurtosis on every channel.
#[test]
fn theory_val_dryden_campaign_crossing_verdicts_pass() {
    let dir = std::env::temp_dir().join(format!("beaver-mc-it-crossings-{}", std::process::id()));
    let c = beaver_mc::campaign::Campaign::parse(SPEC, "crossings.toml").unwrap();
    assert_eq!(crate::common::run_fresh(&c, &dir).failed(), 0);
    let a = analyze(&dir, &AnalyzeOptions::default()).unwrap();
    let gusts: Vec<_> = a
        .results
        .iter()
        .filter(|r| r.kind == VerdictKind::Gust)
        .collect();
    assert_eq!(gusts.len(), 6);
    for r in &gusts {
        let v = r.verdict.as_ref().unwrap();
        let cv = r.crossings.as_ref().expect("crossing verdict");
        for name in NEW_CHECKS {
            let k = v.checks.iter().find(|k| k.name == name).unwrap();
            println!(
                "cell {} {} {name}: {:+.4} (SE {:.4}, limit {:.4})",
                r.cell_index, r.channel, k.value, k.se, k.limit
            );
            assert!(k.pass, "cell {} {}: {k:?}", r.cell_index, r.channel);
        }
        assert!(
            cv.levels.iter().filter(|l| l.judged).count() >= 15,
            "{}",
            r.channel
        );
        assert!(v.pass);
    }
    assert!(a.pass);
    let stats = dir.join("stats-test");
    std::fs::create_dir_all(&stats).unwrap();
    write_stats(&stats, &a).unwrap();
    let (batches, _) =
        beaver_mc::dataset::parquet::read_parquet(&stats.join("crossings.parquet")).unwrap();
    let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
    assert_eq!(rows, 6 * (17 + 18));
    let wrong = AnalyzeOptions::default().theory_override(Some(
        DrydenParams::new([1.1; 3], [150.0; 3], Default::default()).unwrap(),
    ));
    let a = analyze(&dir, &wrong).unwrap();
    for r in a.results.iter().filter(|r| r.kind == VerdictKind::Gust) {
        let failed = r.verdict.as_ref().unwrap().failed();
        for name in ["crossings", "marginal", "kurtosis"] {
            assert!(
                failed.contains(&name),
                "cell {} {}: {name} passed ({failed:?})",
                r.cell_index,
                r.channel
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
