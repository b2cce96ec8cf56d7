//! von Kármán turbulence and the rotational gusts in the other noise modes and filters
//! (issue 20): per-step noise at a fixed step judged against the per-step process of
//! the filters as simulated, the airspeed-varying von Kármán filters, wrong intensities
//! caught.

use crate::common::{assert_sigma_x_1_1_fails, run_fresh, runs_table};
use beaver_mc::analysis::{analyze, Analysis, AnalyzeOptions, VerdictKind};
use beaver_mc::campaign::Campaign;
use beaver_mc::dataset::parquet::f64_column;

fn tmp(name: &str) -> std::path::PathBuf {
    crate::common::fresh_tmp(&format!("vkm-{name}"))
}

const PER_STEP: &str = r#"
[campaign]
name = "vk-per-step"
seed = 7
replicates = 32
duration = 60.0
output_rate = 20.0
[campaign.psd]
nperseg = 256
channels = ["ug_mps", "vg_mps", "wg_mps", "pg_radps", "qg_radps", "rg_radps"]
[turbulence]
spectrum = ["dryden", "von-karman"]
noise = ["per-step", "per-step-scaled"]
start = ["auto", "zero"]
rotational = ROT
[integrator]
method = "rk4"
step = 0.01
"#;

/// A held-noise campaign of 32 replicates × 120 s at 50 Hz (rk4 0.01 s) with every gust
/// channel a PSD channel, and the `[turbulence]` lines given.
fn held_spec(name: &str, seed: u64, turbulence: &str) -> String {
    format!(
        r#"
[campaign]
name = "{name}"
seed = {seed}
replicates = 32
duration = 120.0
output_rate = 50.0
[campaign.psd]
nperseg = 512
channels = ["ug_mps", "vg_mps", "wg_mps", "pg_radps", "qg_radps", "rg_radps"]
[turbulence]
{turbulence}
[integrator]
method = "rk4"
step = 0.01
"#
    )
}

/// Every gust verdict of `a` passes, gated, with a coverage check and a start-up test
/// (the rotational gusts' too); the von Kármán cells carry the gating `spectrum_fit` check; rotational channels
/// of cells without them are not applicable. Returns the verdicts counted.
fn assert_gust_verdicts_pass(a: &Analysis, c: &Campaign) -> usize {
    let mut n = 0;
    for r in a.results.iter().filter(|r| r.kind == VerdictKind::Gust) {
        let cell = &c.cells[r.cell_index as usize];
        let translational = r.channel.starts_with(['u', 'v', 'w']);
        if !translational && !cell.rotational {
            assert!(r.verdict.is_none() && r.note.contains("no rotational gusts"));
            continue;
        }
        let v = r
            .verdict
            .as_ref()
            .unwrap_or_else(|| panic!("cell {} {}: {}", r.cell_index, r.channel, r.note));
        let bad: Vec<_> = v.checks.iter().filter(|c| !c.pass).collect();
        assert!(v.pass, "cell {} {}: {bad:?}", r.cell_index, r.channel);
        assert!(!r.informative && r.applicable);
        assert!(v.checks.iter().any(|c| c.name == "coverage"));
        assert!(
            v.checks.iter().any(|c| c.name == "startup"),
            "{}",
            r.channel
        );
        let vk = cell.spectrum.name() == "von-karman";
        let fit = v.checks.iter().find(|c| c.name == "spectrum_fit");
        let exact = !vk || r.channel == "pg_radps";
        assert_eq!(fit.is_none(), exact, "cell {} {}", r.cell_index, r.channel);
        if let Some(f) = fit {
            assert!(f.value > 0.0 && f.value <= 0.0146, "{}", f.value);
        }
        n += 1;
    }
    n
}

/// Per-step noise (`per-step`, `per-step-scaled`) at a fixed step, stationary (auto) and
/// zero start, Dryden and von Kármán, with the rotational gusts: 32 × 60 s per cell,
/// every gust verdict (u, v, w with their start-up test; p, q, r) passes against the
/// per-step process of the filters as simulated (`PerStepProcess::from_state_space`:
/// the modal von Kármán filters, the rotational filters with the w, v filters ahead
/// of their lags), the von Kármán cells' filters within the fit's 0.0146 of the exact
/// spectrum; σ × 1.1 fails every verdict of the von Kármán cells; and the rotational
/// cells' translational gusts are those of the same campaign without them, bit for
/// bit (the p filter draws from its own stream).
///
/// Defects tried (each fails): the von Kármán cells judged against the Dryden per-step
/// process; the engine not advancing the von Kármán states to each new sample
/// (`Turb::per_step` without `advance`); the p filter's per-step sample left unscaled in
/// `per-step-scaled`; the von Kármán per-step start drawn from the held-noise stationary
/// state at noise_dt instead of the per-step process's own.
#[test]
fn theory_val_per_step_von_karman_and_rotational() {
    let c = Campaign::parse(&PER_STEP.replace("ROT", "true"), "vkps.toml").unwrap();
    assert_eq!(c.n_cells(), 8);
    let out = tmp("ps");
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    assert_eq!(assert_gust_verdicts_pass(&a, &c), 48);
    assert!(a.pass, "{:?}", a.lacking_evidence);
    let vk: Vec<u64> = c
        .cells
        .iter()
        .filter(|cl| cl.spectrum.name() == "von-karman")
        .map(|cl| cl.cell_index)
        .collect();
    assert_eq!(vk.len(), 4);
    assert_sigma_x_1_1_fails(&out, &vk, 6);
    // The translational gusts do not see the rotational ones' stream.
    let c0 = Campaign::parse(
        &PER_STEP
            .replace("ROT", "false")
            .replace("replicates = 32", "replicates = 4")
            .replace(r#", "pg_radps", "qg_radps", "rg_radps""#, ""),
        "vkps0.toml",
    )
    .unwrap();
    let out0 = tmp("ps0");
    assert_eq!(run_fresh(&c0, &out0).failed(), 0);
    let (with, without) = (runs_table(&out), runs_table(&out0));
    for ch in ["ug_mps_var", "vg_mps_var", "wg_mps_var"] {
        let (m, p) = (
            f64_column(&with, ch).unwrap(),
            f64_column(&without, ch).unwrap(),
        );
        // Run 8r + k is cell k of replicate r in both.
        for i in 0..32 {
            assert_eq!(m[i].to_bits(), p[i].to_bits(), "{ch} run {i}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&out0);
}

/// The airspeed-varying von Kármán filters (held noise, 0.01 s), with and without the
/// rotational gusts, beside the constant ones: 32 × 120 s per cell, every gust verdict
/// passes against the filters at the cell's mean airspeed, σ × 1.1 fails every verdict
/// of the varying rotational cell, and the varying cells' gusts differ from the
/// constant ones' (the coefficients follow V) while their variances stay within 2 %.
/// The closed form itself is checked against an independent integration of the
/// time-varying filter in `sim::turb::tests`; defect tried here: the varying cells run
/// with the constant filters (the difference assertion fails).
#[test]
fn theory_val_varying_von_karman_filters() {
    let spec = held_spec(
        "vk-varying",
        11,
        "spectrum = \"von-karman\"\nfilter = [\"constant\", \"varying\"]\nrotational = true",
    );
    let c = Campaign::parse(&spec, "vkvar.toml").unwrap();
    let out = tmp("var");
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    assert_eq!(assert_gust_verdicts_pass(&a, &c), 12);
    assert!(a.pass, "{:?}", a.lacking_evidence);
    let varying = c
        .cells
        .iter()
        .find(|cl| cl.filter.name() == "varying")
        .unwrap()
        .cell_index;
    assert_sigma_x_1_1_fails(&out, &[varying], 6);
    let t = runs_table(&out);
    for ch in ["ug_mps_var", "wg_mps_var"] {
        let v = f64_column(&t, ch).unwrap();
        let k = varying as usize;
        let (mut differ, mut sum_c, mut sum_v) = (0, 0.0, 0.0);
        for r in 0..32 {
            let (cst, var) = (v[2 * r + 1 - k], v[2 * r + k]);
            differ += usize::from(cst != var);
            sum_c += cst;
            sum_v += var;
        }
        assert_eq!(differ, 32, "{ch}");
        assert!(
            (sum_v / sum_c - 1.0).abs() < 0.02,
            "{ch}: {}",
            sum_v / sum_c
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// The rotational gusts with the discrete filter (Dryden and von Kármán): exact samples
/// of the augmented filters drawn jointly with the translational samples, judged against
/// the exact sampled autocovariance of those filters; 32 × 120 s per cell: every gust
/// verdict passes, σ × 1.1 fails every verdict of the rotational cells, and their
/// translational gusts are bit-identical to the cells without rotational gusts (the lags'
/// own innovations come from their own streams). The construction of the step is
/// checked against the augmented discretisation in `sim::turb::rot::tests`. Defects
/// tried here (each fails): the lag innovations independent of the translational ones
/// (G = 0); the lag without the translational states' transition (Φ_yx = 0).
#[test]
fn theory_val_discrete_filter_rotational_gusts() {
    let spec = held_spec(
        "rot-discrete",
        5,
        "spectrum = [\"dryden\", \"von-karman\"]\nfilter = \"discrete\"\nrotational = [false, true]",
    );
    let c = Campaign::parse(&spec, "rotdisc.toml").unwrap();
    assert_eq!(c.n_cells(), 4);
    let out = tmp("disc");
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    // Translational gusts in every cell, rotational ones in the two rotational cells.
    assert_eq!(assert_gust_verdicts_pass(&a, &c), 3 * 4 + 3 * 2);
    assert!(a.pass, "{:?}", a.lacking_evidence);
    let rot: Vec<u64> = c
        .cells
        .iter()
        .filter(|cl| cl.rotational)
        .map(|cl| cl.cell_index)
        .collect();
    assert_sigma_x_1_1_fails(&out, &rot, 6);
    let t = runs_table(&out);
    for ch in ["ug_mps_var", "vg_mps_var", "wg_mps_var"] {
        let v = f64_column(&t, ch).unwrap();
        for cl in &c.cells {
            let Some(twin) = c.cells.iter().find(|o| {
                o.rotational != cl.rotational && o.spectrum == cl.spectrum && !o.rotational
            }) else {
                continue;
            };
            for r in 0..32 {
                let (i, j) = (
                    4 * r + cl.cell_index as usize,
                    4 * r + twin.cell_index as usize,
                );
                assert_eq!(v[i].to_bits(), v[j].to_bits(), "{ch} run {i} vs {j}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// The rotational gusts' start-up test has the power to see their start: 400 short runs
/// (10 s, 50 Hz, held noise; Dryden and von Kármán, stationary and zero start). In the
/// stationary cells the start-up checks of p_g, q_g, r_g pass; in the zero-start cells
/// they fail (a first-order state from zero has 0.57 of its stationary mean square over
/// its window T/N_eff = 1/a, which 400 runs resolve: SE ≈ 0.07). Defect tried: the
/// rotational states started at zero while the translational ones start stationary (the
/// stationary cells' p_g start-up check fails).
#[test]
fn theory_val_rotational_startup_test_sees_the_start() {
    let spec = held_spec(
        "rot-startup",
        3,
        "spectrum = [\"dryden\", \"von-karman\"]\nrotational = true\nstart = [\"stationary\", \"zero\"]",
    )
    .replace("replicates = 32", "replicates = 400")
    .replace("duration = 120.0", "duration = 10.0")
    .replace("nperseg = 512", "nperseg = 256");
    let c = Campaign::parse(&spec, "rotstart.toml").unwrap();
    let out = tmp("start");
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    let mut seen = 0;
    for r in a.results.iter().filter(|r| r.channel.ends_with("g_radps")) {
        let cell = &c.cells[r.cell_index as usize];
        let v = r.verdict.as_ref().expect("judged");
        let st = v
            .checks
            .iter()
            .find(|c| c.name == "startup")
            .expect("start-up test");
        let stationary = cell.start.name() == "stationary";
        eprintln!(
            "cell {} {}: startup {:+.3} (limit {:.3})",
            r.cell_index, r.channel, st.value, st.limit
        );
        assert_eq!(
            st.pass, stationary,
            "cell {} {}: {st:?}",
            r.cell_index, r.channel
        );
        seen += 1;
    }
    assert_eq!(seen, 12);
    let _ = std::fs::remove_dir_all(&out);
}
