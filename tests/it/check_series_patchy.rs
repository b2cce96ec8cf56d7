//! The headline demonstration of issue 33 (docs/results.md): "patchy" turbulence — exact
//! Dryden w samples times a slow log-normal envelope m = exp(s·z − s²), z a unit
//! Gaussian AR(1) with a 10-s time constant (three times the gust's L/V), s² =
//! ln(4.9/3)/4, so E[m²] = 1 (the variance is Dryden's) and the kurtosis is
//! 3·E[m⁴] = 3·exp(4s²) = 4.9. A test generator, not part of the product. The spectrum
//! checks cannot see it; the crossing, distribution and kurtosis checks must, each in
//! one line.

use super::check_series::{
    check_json, exact_records, failed, normal, summary, temp_dir, write_parquet, Form, W_FLAGS,
};
use crate::cli::beaver;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

/// Records: enough of them (1 000 × 60 s) for the kurtosis check's run-to-run SE to
/// resolve the envelope's heavy-tailed m⁴ (E[m⁸] = exp(24s²) ≈ 19): its SE is about 0.6
/// at 40 records, 0.08 at 1 000, against an effect of 0.63.
const RECORDS: usize = 1000;
const ENVELOPE_TAU_S: f64 = 10.0;

fn patchy(records: &[Vec<f64>], seed: u64) -> Vec<Vec<f64>> {
    let s2 = (4.9f64 / 3.0).ln() / 4.0;
    let s = s2.sqrt();
    let phi = (-1.0 / (super::check_series::FS_HZ * ENVELOPE_TAU_S)).exp();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    records
        .iter()
        .map(|r| {
            let mut z = normal(&mut rng);
            r.iter()
                .map(|x| {
                    let m = (s * z - s2).exp();
                    z = phi * z + (1.0 - phi * phi).sqrt() * normal(&mut rng);
                    x * m
                })
                .collect()
        })
        .collect()
}

/// The exact records pass all 15 checks; the patchy ones pass variance, band power and
/// log-bias (and N₀ — a positive envelope keeps every sign — and maxima) but fail
/// kurtosis, crossings (the tails at ±3 σ) and marginal (too many samples near the
/// mean), and the text output names each failure in one line (docs/results.md).
#[test]
fn theory_val_check_series_patchy_records_fail_gaussianity_not_spectrum() {
    let dir = temp_dir("patchy");
    let exact = exact_records(Form::Second, 1.0, 150.0, RECORDS, 33);
    let bad = patchy(&exact, 34);
    let (good_file, bad_file) = (dir.join("exact.parquet"), dir.join("patchy.parquet"));
    write_parquet(&good_file, &[("wg_mps", &exact)]);
    write_parquet(&bad_file, &[("wg_mps", &bad)]);
    let (code, j, err) = check_json(&good_file, &W_FLAGS);
    println!("exact: {}", summary(&j, 0));
    assert_eq!(code, 0, "{err}");
    assert!(failed(&j, 0).is_empty(), "{:?}", failed(&j, 0));
    assert_eq!(
        j["results"][0]["verdict"]["checks"]
            .as_array()
            .unwrap()
            .len(),
        15
    );
    let (code, j, _) = check_json(&bad_file, &W_FLAGS);
    println!("patchy: {}", summary(&j, 0));
    assert_eq!(code, 1);
    let f = failed(&j, 0);
    for c in ["kurtosis", "crossings", "marginal"] {
        assert!(f.iter().any(|x| x == c), "{c} did not fail: {f:?}");
    }
    for c in [
        "variance_ratio",
        "band_power",
        "log_bias",
        "n0_sampled",
        "maxima",
    ] {
        assert!(!f.iter().any(|x| x == c), "{c} failed: {f:?}");
    }
    let mut args = vec![
        "check-series",
        bad_file.to_str().unwrap(),
        "--fs",
        "50",
        "--speed",
        "45",
    ];
    args.extend_from_slice(&W_FLAGS);
    let (code, out, _) = beaver(&args);
    assert_eq!(code, 1);
    for c in ["kurtosis", "crossings", "marginal"] {
        let line = out
            .lines()
            .find(|l| l.starts_with("wg_mps") && l.split_whitespace().nth(1) == Some(c))
            .unwrap_or_else(|| panic!("no line for {c}:\n{out}"));
        assert!(line.contains("FAIL"), "{line}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
