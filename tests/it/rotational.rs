//! Rotational gusts p_g, q_g, r_g in the engine (issue 20): simulated through their
//! filters, judged against the filters' expected Welch estimate (which the unit tests of
//! `turbulence::rotational` tie to MIL-F-8785C's Φp, Φq, Φr), a wrong σ or length caught,
//! and `rotational = false` leaving everything as it was.

use crate::common::{run_fresh, runs_table};
use beaver_mc::analysis::{analyze, AnalyzeOptions, VerdictKind};
use beaver_mc::campaign::Campaign;
use beaver_mc::dataset::parquet::f64_column;
use beaver_mc::stats::ensemble::Tolerances;
use beaver_mc::turbulence::DrydenParams;
use std::path::Path;

fn spec(turbulence: &str, replicates: u64) -> String {
    format!(
        r#"
[campaign]
name = "rot"
seed = 2026
replicates = {replicates}
duration = 120.0
output_rate = 50.0
block_size = 16
[campaign.psd]
nperseg = 512
channels = ["ug_mps", "vg_mps", "wg_mps", "pg_radps", "qg_radps", "rg_radps", "alpha_rad", "p_radps", "q_radps", "r_radps", "nz_g"]
[turbulence]
{turbulence}
[integrator]
method = "rk4"
step = 0.01
"#
    )
}

/// Row `row` of column `name` over a table's batches, as arrow data (compared as
/// logical values).
fn value(
    batches: &[arrow_array::RecordBatch],
    name: &str,
    mut row: usize,
) -> arrow_array::ArrayRef {
    for b in batches {
        if row < b.num_rows() {
            return b.column_by_name(name).unwrap().slice(row, 1);
        }
        row -= b.num_rows();
    }
    panic!("row out of range")
}

/// The rotational verdicts of `cell` judged with `wrong` parameters in the theory: each
/// of p, q, r named in `must_fail` fails.
fn assert_wrong_theory_fails(out: &Path, cell: u64, wrong: DrydenParams, must_fail: &[&str]) {
    let a = analyze(out, &AnalyzeOptions::default().theory_override(Some(wrong))).unwrap();
    for ch in must_fail {
        let r = a
            .results
            .iter()
            .find(|r| r.cell_index == cell && r.channel == *ch)
            .unwrap();
        assert!(
            !r.verdict.as_ref().unwrap().pass,
            "cell {cell} {ch}: passed with {wrong:?}"
        );
    }
}

/// `rotational = true` with `spectrum = ["dryden", "von-karman"]`, 32 replicates × 120 s
/// at OLOOP2 intensity and length (σ = 1 m/s, L = 150 m, V = 45 m/s, b = 14.63 m): every
/// gust verdict passes — p_g, q_g, r_g against the expected Welch estimate of their
/// filters driven by the held noise (ZOH, 0.01 s), the von Kármán cell's q_g and r_g also
/// with the gating `spectrum_fit` check of their filters against the standard's Φq, Φr
/// (≤ 0.0147, the fit's bound) — and the observed mean squares are within 10 % of the
/// filters' variances. σ × 1.1 in the theory fails p, q and r; L = 225 m fails p (σp² ∝
/// L^(-2/3)) and q.
///
/// Each cell's aircraft response passes against the linear theory with the rotational
/// inputs (B_rot, D_rot) and the cell's filters (the von Kármán cell's: the modal
/// filters of `stats::response::ResponseModel::von_karman`).
///
/// Defects tried (each fails this test): the q_g lag driven by ẇ_g without the 1/V
/// (63 of 64 runs leave the envelope); the response theory of the rotational cell built
/// without the rotational inputs (α: band power +0.11, first sub-band +0.24: FAIL). Not
/// caught here, by design: a wrong filter constant shared by the simulation and its
/// theory (the p gain, a lag) — the unit tests of `turbulence::rotational` tie those to
/// MIL-F-8785C's spectra.
#[test]
fn theory_val_rotational_gusts_against_their_filters() {
    let c = Campaign::parse(
        &spec(
            "rotational = true\nspectrum = [\"dryden\", \"von-karman\"]",
            32,
        ),
        "rot.toml",
    )
    .unwrap();
    let out = std::env::temp_dir().join(format!("beaver-it-rot-{}", std::process::id()));
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    let rot = ["pg_radps", "qg_radps", "rg_radps"];
    let mut judged = 0;
    for r in a.results.iter().filter(|r| r.kind == VerdictKind::Gust) {
        let v = r
            .verdict
            .as_ref()
            .unwrap_or_else(|| panic!("{}: {}", r.channel, r.note));
        eprintln!(
            "cell {} {}: {} ratio {:.3} fit {:.4} {:?}",
            r.cell_index,
            r.channel,
            if v.pass { "PASS" } else { "FAIL" },
            r.variance_ratio_observed,
            r.spectrum_fit_max_abs_log,
            v.checks
                .iter()
                .filter(|c| !c.pass)
                .map(|c| (&c.name, c.value))
                .collect::<Vec<_>>()
        );
        assert!(v.pass, "cell {} {}", r.cell_index, r.channel);
        if rot.contains(&r.channel.as_str()) {
            judged += 1;
            // The mean square against the filter's variance, within 5 of its own standard
            // errors (theory's, or the runs' spread if larger; P(|z| > 5) = 6e-7), not a
            // flat 10 %.
            let var = v
                .checks
                .iter()
                .find(|c| c.name == "variance_ratio")
                .unwrap();
            eprintln!("{} variance {:+.4} se {:.4}", r.channel, var.value, var.se);
            assert!(
                var.value.abs() < 5.0 * var.se && var.se < 0.05,
                "{} {var:?} (observed ratio {})",
                r.channel,
                r.variance_ratio_observed
            );
            let fit = v.checks.iter().find(|c| c.name == "spectrum_fit");
            if r.cell_index == 1 && r.channel != "pg_radps" {
                let f = r.spectrum_fit_max_abs_log;
                assert!(f > 0.0 && f <= 0.0147, "{f}");
                assert!(fit.is_some_and(|c| c.pass));
            } else {
                assert!(fit.is_none());
            }
        }
    }
    assert_eq!(judged, 6);
    assert!(a.pass, "{:?}", a.lacking_evidence);
    // Each cell's aircraft response against the linear theory with the rotational
    // inputs (B_rot, D_rot) and the cell's own filters: judged, and passing.
    let mut responses = 0;
    for r in a.results.iter().filter(|r| r.kind == VerdictKind::Response) {
        responses += 1;
        let v = r
            .verdict
            .as_ref()
            .unwrap_or_else(|| panic!("cell {} {}: {}", r.cell_index, r.channel, r.note));
        eprintln!(
            "cell {} response {}: {} {:?}",
            r.cell_index,
            r.channel,
            if v.pass { "PASS" } else { "FAIL" },
            v.checks
                .iter()
                .map(|c| (&c.name, c.value))
                .collect::<Vec<_>>()
        );
        assert!(v.pass, "cell {} {}", r.cell_index, r.channel);
    }
    assert_eq!(responses, 10, "2 cells × 5 response channels judged");
    let sigma_x = DrydenParams::new([1.1; 3], [150.0; 3], Default::default()).unwrap();
    let long = DrydenParams::new([1.0; 3], [225.0; 3], Default::default()).unwrap();
    for cell in [0, 1] {
        assert_wrong_theory_fails(&out, cell, sigma_x, &rot);
        assert_wrong_theory_fails(&out, cell, long, &rot[..2]);
    }
    // The time series and runs/ statistics carry the channels.
    let runs = runs_table(&out);
    let var = f64_column(&runs, "qg_radps_var").unwrap();
    assert!(var.iter().all(|v| *v > 0.0));
    assert!(runs[0].column_by_name("rotational").is_some());
    let _ = std::fs::remove_dir_all(&out);
}

/// `rotational = [false, true]` beside a campaign without the key: the non-rotational
/// cell's runs equal the plain campaign's bit for bit (every runs/ statistic; common
/// random numbers pair them by replicate), whose runs/ table has neither a `rotational`
/// column nor rotational statistics; the rotational cell's translational gusts are the
/// same bits (its own noise stream drives p_g), its aircraft response differs, and its
/// non-rotational twin's p_g verdict is not applicable (named). Defect tried: p_g drawn
/// from the w stream (the rotational cell's wg statistics then differ: FAIL).
#[test]
fn rotational_false_is_bit_identical_and_gusts_unchanged() {
    let channels = "channels = [\"ug_mps\", \"wg_mps\", \"q_radps\"]";
    let plain_spec = spec("", 8).replace(
        "channels = [\"ug_mps\", \"vg_mps\", \"wg_mps\", \"pg_radps\", \"qg_radps\", \"rg_radps\", \"alpha_rad\", \"p_radps\", \"q_radps\", \"r_radps\", \"nz_g\"]",
        channels,
    );
    let c0 = Campaign::parse(&plain_spec, "plain.toml").unwrap();
    let out0 = std::env::temp_dir().join(format!("beaver-it-rot0-{}", std::process::id()));
    assert_eq!(run_fresh(&c0, &out0).failed(), 0);
    let c1 = Campaign::parse(&spec("rotational = [false, true]", 8), "mixed.toml").unwrap();
    let out1 = std::env::temp_dir().join(format!("beaver-it-rot1-{}", std::process::id()));
    assert_eq!(run_fresh(&c1, &out1).failed(), 0);
    let (plain, mixed) = (runs_table(&out0), runs_table(&out1));
    assert!(plain[0].column_by_name("rotational").is_none());
    assert!(plain[0].column_by_name("pg_radps_var").is_none());
    let schema = plain[0].schema();
    let mut compared = 0;
    for f in schema.fields() {
        let name = f.name();
        if ["wall_time_s", "run_index", "cell_index"].contains(&name.as_str()) {
            continue;
        }
        for r in 0..8 {
            // Mixed: run 2r is the non-rotational cell of replicate r (equal as logical
            // values, bits of floats included: NaN only where both are null).
            let (m, p) = (value(&mixed, name, 2 * r), value(&plain, name, r));
            assert!(m.to_data() == p.to_data(), "{name} replicate {r}");
        }
        compared += 1;
    }
    assert!(compared > 150, "{compared} columns");
    for (name, same) in [
        ("ug_mps_var", true),
        ("wg_mps_max", true),
        ("q_radps_var", false),
    ] {
        let m = f64_column(&mixed, name).unwrap();
        for r in 0..8 {
            assert_eq!(m[2 * r] == m[2 * r + 1], same, "{name} replicate {r}");
        }
    }
    let a = analyze(&out1, &AnalyzeOptions::default()).unwrap();
    let pg0 = a
        .results
        .iter()
        .find(|r| r.cell_index == 0 && r.channel == "pg_radps")
        .unwrap();
    assert!(pg0.verdict.is_none() && pg0.note.contains("no rotational"));
    let _ = std::fs::remove_dir_all(&out0);
    let _ = std::fs::remove_dir_all(&out1);
}

/// What the rotational gusts do not support yet is a one-line error naming the key, not
/// a silently wrong run; a rotational channel asked of a campaign without them too.
#[test]
fn cli_rotational_refuses_what_it_does_not_support() {
    let bin = env!("CARGO_BIN_EXE_beaver-mc");
    for args in [
        vec!["--filter", "hdbk-1797-discrete"],
        vec!["--filter", "jsbsim-tustin"],
    ] {
        let out = std::process::Command::new(bin)
            .args(["simulate", "--rotational", "--duration", "1", "--out"])
            .arg(std::env::temp_dir().join("beaver-rot-refused.parquet"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains("rotational gusts"), "{err}");
    }
    let e = Campaign::parse(&spec("", 2), "norot.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("campaign.psd.channels") && e.contains("rotational = true"),
        "{e}"
    );
}

/// The linear model (OLOOP1-L) with the rotational gusts: its runs integrate
/// ẋ = A δx + B δu + B_rot g_rot, and its response verdicts — always gated for a linear
/// cell, the theory being exact up to the integrator — pass against the response model
/// with the same rotational inputs (32 × 120 s); the nonlinear twin's departure from it
/// stays small (|mean ln var ratio| < 0.1 on every response channel). At 16 replicates
/// the lowest sub-band of α and q of this seed's first runs reaches −0.10 (a fluctuation:
/// 256 replicates give |band power| ≤ 0.03 and worst sub-band ≥ −0.016 in the linear
/// cell with and without rotational gusts alike). Defect tried: the linear run without
/// its B_rot term (the linear cell's verdicts FAIL).
#[test]
fn theory_val_linear_model_with_rotational_gusts() {
    let c = Campaign::parse(
        &spec(
            "rotational = true\n[operating_point]\nmodel = [\"nonlinear\", \"linear\"]",
            32,
        ),
        "linrot.toml",
    )
    .unwrap();
    let out = std::env::temp_dir().join(format!("beaver-it-linrot-{}", std::process::id()));
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    let lin: Vec<_> = a
        .results
        .iter()
        .filter(|r| r.cell_index == 1 && r.kind == VerdictKind::Response)
        .collect();
    assert_eq!(lin.len(), 5);
    for r in lin {
        let v = r
            .verdict
            .as_ref()
            .unwrap_or_else(|| panic!("{}: {}", r.channel, r.note));
        assert!(v.pass, "linear cell {}: {:?}", r.channel, v.checks);
    }
    assert!(a.pass, "{:?}", a.lacking_evidence);
    assert!(!a.departures.is_empty());
    for d in &a.departures {
        // The nonlinear model departs from the linear one at second order: the response
        // power by about 2σ/V ≈ 4.4 % at σ/V = 1/45 (Tolerances::RESPONSE, 0.05), plus
        // the paired estimate's sampling error (4 SE). Measured: α +0.004, p −0.003,
        // q +0.015 (SE 0.020), r +0.037 (SE 0.009), nz +0.010.
        let bound = Tolerances::RESPONSE.variance + 4.0 * d.log_variance_ratio_se;
        assert!(
            d.log_variance_ratio.abs() < bound,
            "{}: {} > {bound}",
            d.channel,
            d.log_variance_ratio
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Φp, Φq, Φr against MIL-F-8785C §3.7.3's spatial forms evaluated by an independent
/// script (tests/data/scripts/make_rotational_golden.py; tests/data/PROVENANCE.md):
/// the temporal spectra at 10 frequencies over five decades for the Dryden and the
/// von Kármán forms (to 1e-12 relative: the same closed forms in two languages), and
/// the variances of the Dryden filters as the engine runs them (Lyapunov) against
/// scipy's quadrature of the spectra (to 1e-8 relative, quad's error being ~1e-12).
#[test]
fn scipy_val_rotational_spectra_match_mil_f_8785c() {
    use beaver_mc::turbulence::rotational::{phi_omega, state_space, variance_p, RotAxis};
    use beaver_mc::turbulence::{LengthConvention, Spectrum};
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/rotational_golden.json"
    );
    let g: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let f = |k: &str| g[k].as_f64().unwrap();
    let params = DrydenParams::new(
        [1.0, f("sigma_v"), f("sigma_w")],
        [150.0, f("length_v_m"), f("length_w_m")],
        LengthConvention::Mil8785c,
    )
    .unwrap();
    let (v, b) = (f("v_mps"), f("b_m"));
    let omegas: Vec<f64> = g["omega_radps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(omegas.len(), 10);
    let mut compared = 0;
    for (form, spectrum) in [
        ("dryden", Spectrum::Dryden),
        ("von_karman", Spectrum::VonKarman),
    ] {
        for (name, rot) in [("p", RotAxis::P), ("q", RotAxis::Q), ("r", RotAxis::R)] {
            let want = g[form][name].as_array().unwrap();
            for (w, x) in omegas.iter().zip(want) {
                let (ours, x) = (
                    phi_omega(&params, spectrum, rot, *w, v, b),
                    x.as_f64().unwrap(),
                );
                assert!(
                    ((ours - x) / x).abs() < 1e-12,
                    "{form} {name} at {w} rad/s: {ours:e} vs {x:e}"
                );
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 60);
    for (name, rot) in [("p", RotAxis::P), ("q", RotAxis::Q), ("r", RotAxis::R)] {
        let want = g["dryden"]["variance"][name].as_f64().unwrap();
        let ours = state_space(&params, Spectrum::Dryden, rot, v, b).variance();
        assert!(
            ((ours - want) / want).abs() < 1e-8,
            "{name}: {ours:e} vs {want:e}"
        );
    }
    let want_p = g["dryden"]["variance"]["p"].as_f64().unwrap();
    assert!(((variance_p(&params, b) - want_p) / want_p).abs() < 1e-8);
}
