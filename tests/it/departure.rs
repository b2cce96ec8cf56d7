//! Linear versus nonlinear Monte Carlo (issue 19): `analyze` gates the linear cells'
//! response verdicts — the linear theory, with fixed states held, is exact there up to
//! the integrator — and measures each nonlinear cell's departure from its linear twin.

use beaver_mc::analysis::{
    analyze, linear_response_passes, response_always_gated, AnalyzeOptions, VerdictKind,
};
use beaver_mc::campaign::Campaign;
use beaver_mc::dataset::parquet::{f64_column, read_parquet};

/// `model = [nonlinear, linear]` × `fix_states = ["", longitudinal only, q]` on common
/// random numbers, 16 replicates × 60 s of OLOOP2 turbulence:
/// - the campaign passes; both linear cells' response verdicts are judged, gating, and
///   pass — with fixed states too (their theory holds β, p, r, φ at trim; the fixed
///   channels are constants, not judged) — and the gate decides (a verdict turned to
///   fail fails it);
/// - the twins are (0, 1), (2, 3) and (4, 5), and every departure statistic equals an
///   independent recomputation from the runs/ table (ln-variance ratios and mean
///   differences paired by replicate, 1e-12).
///
/// Defects tried: the fixed rows left in the response model (the q-fixed linear cell's
/// α and nz sub-bands fail; longitudinal-only fixing alone would not show it, the lateral
/// block being decoupled at a wings-level trim, nor θ fixed, the phugoid lying below
/// the Welch resolution); replicates paired off by one (the
/// recomputation check fails).
#[test]
fn theory_val_linear_cells_gated_and_nonlinear_departure() {
    let spec = r#"
        [campaign]
        name = "gate"
        replicates = 16
        duration = 60.0
        [operating_point]
        model = ["nonlinear", "linear"]
        fix_states = ["", "beta,p,r,phi,psi,ye", "q"]
        [integrator]
        method = "rk4"
        step = 0.01
    "#;
    let c = Campaign::parse(spec, "gate.toml").unwrap();
    let dir = std::env::temp_dir().join(format!("beaver-gate-{}", std::process::id()));
    assert_eq!(super::common::run_fresh(&c, &dir).failed(), 0);
    let an = analyze(&dir, &AnalyzeOptions::default()).unwrap();
    for r in &an.results {
        if let Some(v) = r.verdict.as_ref().filter(|v| !v.pass) {
            let bad: Vec<_> = v.checks.iter().filter(|c| !c.pass).collect();
            eprintln!("FAIL cell {} {}: {bad:?}", r.cell_index, r.channel);
        }
    }
    assert!(an.pass, "{:?}", an.lacking_evidence);
    check_gating(&an);
    check_departures_against_runs(&an, &dir);
    check_stats_and_report(&an, &dir);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The linear cells gate, with and without fixed states; the fixed and the cut-off
/// channels are not judged; a failed linear verdict fails the gate.
fn check_gating(an: &beaver_mc::analysis::Analysis) {
    let gated: Vec<bool> = an.cells.iter().map(response_always_gated).collect();
    assert_eq!(gated, [false, true, false, true, false, true]);
    let judged = |cell: u64| -> Vec<_> {
        an.results
            .iter()
            .filter(|r| r.cell_index == cell && r.kind == VerdictKind::Response)
            .filter(|r| r.verdict.is_some())
            .collect()
    };
    let free = judged(1);
    assert!(free.len() >= 8, "{}", free.len());
    let fixed = judged(3);
    let names: Vec<&str> = fixed.iter().map(|r| r.channel.as_str()).collect();
    assert_eq!(
        names,
        ["V_mps", "alpha_rad", "q_radps", "theta_rad", "nz_g"]
    );
    let theta = judged(5);
    // q fixed at a wings-level trim cuts θ off too (θ̇ = q cos φ − r sin φ).
    assert_eq!(theta.len(), free.len() - 2);
    assert!(theta
        .iter()
        .all(|r| r.channel != "q_radps" && r.channel != "theta_rad"));
    let cut = an
        .results
        .iter()
        .find(|r| r.cell_index == 5 && r.channel == "theta_rad")
        .unwrap();
    assert!(
        cut.verdict.is_none() && cut.note.contains("no path"),
        "{}",
        cut.note
    );
    for r in free.iter().chain(&fixed).chain(&theta) {
        let v = r.verdict.as_ref().unwrap();
        assert!(
            v.pass,
            "cell {} {}: {:?}",
            r.cell_index, r.channel, v.checks
        );
    }
    let beta = an
        .results
        .iter()
        .find(|r| r.cell_index == 3 && r.channel == "beta_rad")
        .unwrap();
    assert!(
        beta.verdict.is_none() && beta.note.contains("fixed"),
        "{}",
        beta.note
    );
    assert!(linear_response_passes(&an.cells, &an.results));
    let mut bad = an.results.clone();
    let k = bad
        .iter()
        .position(|r| r.cell_index == 3 && r.kind == VerdictKind::Response && r.verdict.is_some())
        .unwrap();
    bad[k].verdict.as_mut().unwrap().pass = false;
    assert!(!linear_response_passes(&an.cells, &bad));
}

/// The twins, and every departure statistic recomputed from the runs/ table (paired by
/// replicate, 1e-12).
fn check_departures_against_runs(an: &beaver_mc::analysis::Analysis, dir: &std::path::Path) {
    // Departures against a recomputation from runs/.
    let mut pairs: Vec<(u64, u64)> = an
        .departures
        .iter()
        .map(|d| (d.nonlinear_cell, d.linear_cell))
        .collect();
    pairs.dedup();
    assert_eq!(pairs, [(0, 1), (2, 3), (4, 5)]);
    let mut parts: Vec<_> = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    parts.sort();
    let runs: Vec<_> = parts
        .iter()
        .flat_map(|p| read_parquet(p).unwrap().0)
        .collect();
    let index: Vec<usize> = runs
        .iter()
        .flat_map(|b| {
            let c = b.column_by_name("run_index").unwrap();
            let c = c
                .as_any()
                .downcast_ref::<arrow_array::UInt64Array>()
                .unwrap();
            c.values().iter().map(|&v| v as usize).collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(index.len(), 96);
    // By run index (= replicate × 6 + cell).
    let col = |name: &str| {
        let v = f64_column(&runs, name).unwrap();
        let mut out = vec![f64::NAN; 96];
        for (k, &i) in index.iter().enumerate() {
            out[i] = v[k];
        }
        out
    };
    for d in &an.departures {
        assert!(d.paired && d.n == 16, "{d:?}");
        let (var, mean) = (
            col(&format!("{}_var", d.channel)),
            col(&format!("{}_mean", d.channel)),
        );
        let (nl, lin) = (d.nonlinear_cell as usize, d.linear_cell as usize);
        let lv: Vec<f64> = (0..16)
            .map(|r| (var[6 * r + nl] / var[6 * r + lin]).ln())
            .collect();
        let dm: Vec<f64> = (0..16)
            .map(|r| mean[6 * r + nl] - mean[6 * r + lin])
            .collect();
        let m = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        let se = |x: &[f64]| {
            let mx = m(x);
            (x.iter().map(|v| (v - mx).powi(2)).sum::<f64>() / 15.0 / 16.0).sqrt()
        };
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
        assert!(close(d.log_variance_ratio, m(&lv)), "{d:?}");
        assert!(close(d.log_variance_ratio_se, se(&lv)), "{d:?}");
        assert!(close(d.mean_difference, m(&dm)), "{d:?}");
        assert!(d.psd_log_bias.is_finite() && d.psd_max_abs_log_ratio >= d.psd_log_bias.abs());
        eprintln!(
            "departure {nl} vs {lin} {}: ln var ratio {:+.4} ± {:.4}, PSD bias {:+.4}",
            d.channel, d.log_variance_ratio, d.log_variance_ratio_se, d.psd_log_bias
        );
    }
}

/// The stats table and the report carry the departures.
fn check_stats_and_report(an: &beaver_mc::analysis::Analysis, dir: &std::path::Path) {
    // The stats table and the report carry them.
    let stats = dir.join("stats");
    beaver_mc::analysis::write_stats(&stats, an).unwrap();
    let (t, _) = read_parquet(&stats.join("departures.parquet")).unwrap();
    assert_eq!(
        t.iter().map(|b| b.num_rows()).sum::<usize>(),
        an.departures.len()
    );
    let report = dir.join("report");
    std::fs::create_dir_all(&report).unwrap();
    let files = beaver_mc::analysis::report::write_report(an, &report).unwrap();
    assert!(files
        .iter()
        .any(|f| f.ends_with("departure_cell2_vs_cell3.svg")));
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    assert!(html.contains("Nonlinear departure from the linear twin"));
}
