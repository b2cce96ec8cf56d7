//! `beaver-mc check-series` against records made by generators written here, not by the
//! engine: exact Dryden samples by circulant embedding of the closed-form
//! autocovariance (Davies & Harte 1987; Dietrich & Newsam 1997), and a Dryden filter in
//! cascade form driven by held noise, integrated by RK4 (docs/check-series.md). Correct
//! records pass (exit 0); records with σ × 1.1, L × 0.7 or a first-order filter for w
//! fail (exit 1); bad files are refused with one line (exit 2).

use crate::cli::beaver;
use beaver_mc::dataset::parquet::write_batches;
use beaver_mc::dataset::table::{Col, Table};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use realfft::num_complex::Complex;
use realfft::RealFftPlanner;
use std::path::{Path, PathBuf};

pub(super) const FS_HZ: f64 = 50.0;
pub(super) const V_MPS: f64 = 45.0;
pub(super) const L_M: f64 = 150.0;
pub(super) const N_SAMPLES: usize = 3000; // 60 s at 50 Hz
const N_RECORDS: usize = 40;
/// Noise hold of the ZOH generator: two holds per output sample.
const NOISE_DT_S: f64 = 0.01;
/// A hold of one output interval.
const NOISE_DT_LONG_S: f64 = 0.02;

/// The spectral form of a generated record.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Form {
    /// Dryden u: R = σ²e^(−x) (first order).
    First,
    /// Dryden v, w: R = σ²e^(−x)(1 − x/2) (second order).
    Second,
}

/// Closed-form Dryden autocovariance, x = V|τ|/L (MIL-F-8785C; docs/design/turbulence.md §1.1).
fn dryden_r(form: Form, sigma: f64, l_m: f64, tau_s: f64) -> f64 {
    let x = V_MPS * tau_s.abs() / l_m;
    match form {
        Form::First => sigma * sigma * (-x).exp(),
        Form::Second => sigma * sigma * (-x).exp() * (1.0 - 0.5 * x),
    }
}

/// Standard normal by Box–Muller.
pub(super) fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u = |r: &mut ChaCha8Rng| ((r.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let (u1, u2) = (u(rng), u(rng));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `m` exact records of N_SAMPLES samples of the stationary Gaussian process with the
/// Dryden autocovariance, by circulant embedding: the circulant of size M = 2(N − 1)
/// whose first row is R(0), …, R(N−1), R(N−2), …, R(1) has the real eigenvalues
/// λ_k = DFT(row); x_j = Σ_k Y_k e^(2πijk/M) with Hermitian Y_k of variance λ_k/M has
/// exactly that covariance, and its first N values are the record.
pub(super) fn exact_records(
    form: Form,
    sigma: f64,
    l_m: f64,
    m: usize,
    seed: u64,
) -> Vec<Vec<f64>> {
    exact_records_of(&|tau| dryden_r(form, sigma, l_m, tau), m, seed)
}

/// The exact von Kármán autocovariance (MIL-HDBK-1797 App. A), written here from the
/// standard, not taken from the library: ζ = V|τ|/(1.339 L), c = 2^(2/3)/Γ(1/3);
/// u: σ² c ζ^(1/3) K_{1/3}(ζ); v, w: σ² c ζ^(1/3) [K_{1/3}(ζ) − (ζ/2) K_{2/3}(ζ)].
fn von_karman_r(form: Form, sigma: f64, l_m: f64, tau_s: f64) -> f64 {
    let z = V_MPS * tau_s.abs() / (1.339 * l_m);
    if z == 0.0 {
        return sigma * sigma;
    }
    let c = 2f64.powf(2.0 / 3.0) / 2.678_938_534_707_747_6 * z.powf(1.0 / 3.0);
    let k = |nu: f64| puruspe::besselik(nu, z).1;
    sigma
        * sigma
        * c
        * match form {
            Form::First => k(1.0 / 3.0),
            Form::Second => k(1.0 / 3.0) - 0.5 * z * k(2.0 / 3.0),
        }
}

/// `m` records with the autocovariance `r` (of the lag in seconds), by circulant
/// embedding (see [`exact_records`]).
fn exact_records_of(r: &dyn Fn(f64) -> f64, m: usize, seed: u64) -> Vec<Vec<f64>> {
    let n = N_SAMPLES;
    let big_m = 2 * (n - 1);
    let mut row: Vec<f64> = (0..big_m)
        .map(|j| r(j.min(big_m - j) as f64 / FS_HZ))
        .collect();
    let mut planner = RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(big_m);
    let inv = planner.plan_fft_inverse(big_m);
    let mut lambda = fwd.make_output_vec();
    fwd.process(&mut row, &mut lambda).unwrap();
    let max = lambda.iter().map(|c| c.re).fold(0.0, f64::max);
    let lam: Vec<f64> = lambda
        .iter()
        .map(|c| {
            assert!(c.re > -1e-9 * max, "embedding not non-negative: {}", c.re);
            c.re.max(0.0)
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..m)
        .map(|_| {
            let last = lam.len() - 1;
            let mut y: Vec<Complex<f64>> = lam
                .iter()
                .enumerate()
                .map(|(k, &l)| {
                    let s = (l / big_m as f64).sqrt();
                    if k == 0 || k == last {
                        Complex::new(s * normal(&mut rng), 0.0)
                    } else {
                        let h = std::f64::consts::FRAC_1_SQRT_2;
                        Complex::new(s * h * normal(&mut rng), s * h * normal(&mut rng))
                    }
                })
                .collect();
            let mut x = inv.make_output_vec();
            inv.process(&mut y, &mut x).unwrap();
            x.truncate(n);
            x
        })
        .collect()
}

/// N_RECORDS records of the Dryden filter driven by unit-intensity white noise held for
/// `noise_dt_s` (variance 1/noise_dt), sampled every 1/FS_HZ, after a 40-s warm-up from
/// rest (12 time constants). The filter in cascade form, not the engine's companion
/// form: z₁ = n/(1 + τs), z₂ = z₁/(1 + τs), τ = L/V;
/// second order: g = σ√(L/V)(z₂ + √3τ ż₂) = σ√(L/V)(z₂ + √3(z₁ − z₂)), which is
/// H = σ√(L/V)(1 + √3τs)/(1 + τs)²; first order: g = σ√(2L/V)·z₁.
/// RK4 at noise_dt/10 within each hold (exact up to (h/τ)⁴ ≈ 1e-14).
fn zoh_records(form: Form, sigma: f64, l_m: f64, noise_dt_s: f64, seed: u64) -> Vec<Vec<f64>> {
    let tau = l_m / V_MPS;
    let mstep = (1.0 / FS_HZ / noise_dt_s).round() as usize;
    let sub = 10;
    let h = noise_dt_s / sub as f64;
    let warm = (40.0 / noise_dt_s).round() as usize;
    let f = |z: [f64; 2], w: f64| [(w - z[0]) / tau, (z[0] - z[1]) / tau];
    let out = |z: [f64; 2]| match form {
        Form::First => sigma * (2.0 * l_m / V_MPS).sqrt() * z[0],
        Form::Second => sigma * (l_m / V_MPS).sqrt() * (z[1] + 3f64.sqrt() * (z[0] - z[1])),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..N_RECORDS)
        .map(|_| {
            let mut z = [0.0; 2];
            let mut rec = Vec::with_capacity(N_SAMPLES);
            for k in 0..warm + N_SAMPLES * mstep {
                if k >= warm && (k - warm).is_multiple_of(mstep) {
                    rec.push(out(z));
                }
                let w = normal(&mut rng) / noise_dt_s.sqrt();
                for _ in 0..sub {
                    let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
                    let k1 = f(z, w);
                    let k2 = f(add(z, k1, h / 2.0), w);
                    let k3 = f(add(z, k2, h / 2.0), w);
                    let k4 = f(add(z, k3, h), w);
                    for i in 0..2 {
                        z[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                    }
                }
            }
            rec
        })
        .collect()
}

/// N_RECORDS records of the fitted von Kármán filter (poles and zeros of
/// `von_karman::FIT_POLES`/`FIT_ZEROS`; v, w with the extra pole at τ = 1 and zero at
/// τ = 1/√(8/3)) driven by white noise held for `noise_dt_s`, built here in *cascade*
/// form — a lag, then lead–lag sections (1 + s/ζ)/(1 + s/ω) = ω/ζ + (1 − ω/ζ)/(1 + s/ω)
/// — and discretised exactly by the matrix exponential of [A B; 0 0]·dt, not by the
/// library's modal partial fractions. Warm-up 60 s (the slowest pole ≈ 0.22 rad/s: e^−13).
fn vk_zoh_records(form: Form, sigma: f64, l_m: f64, noise_dt_s: f64, seed: u64) -> Vec<Vec<f64>> {
    use beaver_mc::turbulence::von_karman::{A_VK, FIT_POLES, FIT_ZEROS};
    use nalgebra::{DMatrix, DVector};
    let unit = V_MPS / (A_VK * l_m);
    let (mut poles, mut zeros) = (FIT_POLES.to_vec(), FIT_ZEROS.to_vec());
    let gain = match form {
        Form::First => sigma * (2.0 * l_m / V_MPS).sqrt(),
        Form::Second => {
            poles.insert(0, 1.0);
            zeros.insert(0, (3.0f64 / 8.0).sqrt());
            sigma * (l_m / V_MPS).sqrt()
        }
    };
    let n = poles.len();
    // States x_k; y_1 = x_1, y_k = (ω_k/ζ_{k−1}) y_{k−1} + (1 − ω_k/ζ_{k−1}) x_k, as rows
    // of a matrix over the states; ẋ_k = ω_k (y_{k−1} − x_k), y_0 = the noise.
    let (mut a, mut b) = (DMatrix::<f64>::zeros(n, n), DVector::<f64>::zeros(n));
    let mut y = DMatrix::<f64>::zeros(n, n); // row k: y_{k+1} over the states
    for k in 0..n {
        let w = poles[k] * unit;
        a[(k, k)] = -w;
        if k == 0 {
            b[0] = w;
            y[(0, 0)] = 1.0;
        } else {
            for j in 0..n {
                a[(k, j)] += w * y[(k - 1, j)];
            }
            let r = poles[k] / zeros[k - 1];
            for j in 0..n {
                y[(k, j)] = r * y[(k - 1, j)];
            }
            y[(k, k)] += 1.0 - r;
        }
    }
    let mut big = DMatrix::<f64>::zeros(n + 1, n + 1);
    big.view_mut((0, 0), (n, n)).copy_from(&(&a * noise_dt_s));
    big.view_mut((0, n), (n, 1)).copy_from(&(&b * noise_dt_s));
    let e = big.exp();
    let (phi, gam) = (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, 1)).into_owned(),
    );
    let c = y.row(n - 1).into_owned() * gain;
    let mstep = (1.0 / FS_HZ / noise_dt_s).round() as usize;
    let warm = (60.0 / noise_dt_s).round() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..N_RECORDS)
        .map(|_| {
            let mut x = DVector::<f64>::zeros(n);
            let mut rec = Vec::with_capacity(N_SAMPLES);
            for k in 0..warm + N_SAMPLES * mstep {
                if k >= warm && (k - warm).is_multiple_of(mstep) {
                    rec.push((&c * &x)[(0, 0)]);
                }
                let w = normal(&mut rng) / noise_dt_s.sqrt();
                x = &phi * &x + &gam * w;
            }
            rec
        })
        .collect()
}

pub(super) fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("beaver-mc-it-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Long form: run_index (u64) and one column per series, records one after another.
pub(super) fn write_parquet(path: &Path, cols: &[(&str, &[Vec<f64>])]) {
    let runs: Vec<u64> = cols[0]
        .1
        .iter()
        .enumerate()
        .flat_map(|(i, r)| std::iter::repeat_n(i as u64, r.len()))
        .collect();
    let mut t = Table::default();
    t.push("run_index", Col::U64(runs));
    for (name, recs) in cols {
        t.push(*name, Col::F64(recs.concat()));
    }
    let (schema, batch) = t.batch().unwrap();
    write_batches(path, schema, &[batch], &[]).unwrap();
}

/// Long-form CSV of one series (a blank field where a value is NaN).
fn write_csv(path: &Path, name: &str, recs: &[Vec<f64>]) {
    let mut s = format!("run_index,time_s,{name}\n");
    for (i, r) in recs.iter().enumerate() {
        for (k, x) in r.iter().enumerate() {
            let x = if x.is_nan() {
                String::new()
            } else {
                x.to_string()
            };
            s.push_str(&format!("{i},{},{x}\n", k as f64 / FS_HZ));
        }
    }
    std::fs::write(path, s).unwrap();
}

/// Run check-series with `--json` and `extra`, with `--fs` and `--speed` at FS_HZ and
/// V_MPS unless `extra` gives them; (status, parsed JSON or Null, stderr).
pub(super) fn check_json(file: &Path, extra: &[&str]) -> (i32, serde_json::Value, String) {
    let fs = FS_HZ.to_string();
    let v = V_MPS.to_string();
    let mut args = vec!["check-series", file.to_str().unwrap(), "--json"];
    for (flag, value) in [("--fs", &fs), ("--speed", &v)] {
        if !extra.contains(&flag) {
            args.extend_from_slice(&[flag, value]);
        }
    }
    args.extend_from_slice(extra);
    let (code, out, err) = beaver(&args);
    let j = serde_json::from_str(&out).unwrap_or(serde_json::Value::Null);
    (code, j, err)
}

/// Result `i` as one line: every check's value / limit and pass (printed by the tests
/// for the record; `cargo test -- --nocapture` shows them).
pub(super) fn summary(j: &serde_json::Value, i: usize) -> String {
    let r = &j["results"][i];
    let checks: Vec<String> = r["verdict"]["checks"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|c| {
                    let mark = if c["pass"] == true { "" } else { " FAIL" };
                    format!(
                        "{} {:.4}/{:.4}{mark}",
                        c["name"].as_str().unwrap_or("?"),
                        c["value"].as_f64().unwrap_or(f64::NAN),
                        c["limit"].as_f64().unwrap_or(f64::NAN)
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    format!("{}: {}", r["column"], checks.join(", "))
}

/// Names of the failed checks of result `i`.
pub(super) fn failed(j: &serde_json::Value, i: usize) -> Vec<String> {
    j["results"][i]["verdict"]["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["pass"] == false)
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect()
}

pub(super) const W_FLAGS: [&str; 8] = [
    "--column",
    "wg_mps",
    "--component",
    "w",
    "--length",
    "150",
    "--sigma",
    "1",
];

/// Exact von Kármán samples (circulant embedding of the Bessel-K autocovariance written
/// in this file): u and w pass `--spectrum von-karman`; judged as Dryden, or with
/// σ × 1.1, they fail. Defect tried: the library's lateral form with ζ in place of ζ/2
/// (w fails).
#[test]
fn theory_val_check_series_von_karman_exact_samples() {
    let dir = temp_dir("cs-vk");
    let u = exact_records_of(&|t| von_karman_r(Form::First, 1.0, L_M, t), N_RECORDS, 2201);
    let w = exact_records_of(
        &|t| von_karman_r(Form::Second, 1.0, L_M, t),
        N_RECORDS,
        2202,
    );
    let file = dir.join("vk.parquet");
    write_parquet(&file, &[("ug_mps", &u), ("wg_mps", &w)]);
    let args = |spectrum, sigma| uw_args(spectrum, sigma, &[]);
    let (code, j, err) = check_json(&file, &args("von-karman", "1"));
    for i in 0..2 {
        println!("von Karman: {}", summary(&j, i));
    }
    assert_eq!(code, 0, "{err}\n{j:#}");
    for (spectrum, sigma) in [("dryden", "1"), ("von-karman", "1.1")] {
        let (code, j, err) = check_json(&file, &args(spectrum, sigma));
        for i in 0..2 {
            println!("{spectrum} sigma {sigma}: {}", summary(&j, i));
            assert!(!failed(&j, i).is_empty(), "{spectrum} {sigma}: {i} passed");
        }
        assert_eq!(code, 1, "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The arguments judging columns ug_mps (u) and wg_mps (w) of a file with σ = `sigma`,
/// L = 150 m and `spectrum`, then `extra`.
fn uw_args<'a>(spectrum: &'a str, sigma: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "--column",
        "ug_mps",
        "--component",
        "u",
        "--column",
        "wg_mps",
        "--component",
        "w",
        "--sigma",
        sigma,
        "--length",
        "150",
        "--spectrum",
        spectrum,
    ];
    v.extend_from_slice(extra);
    v
}

/// Held-noise von Kármán records (the fitted filter in cascade form, exact ZOH
/// discretisation written here): u and w pass `--spectrum von-karman --sampling zoh`;
/// with σ × 1.1 they fail. Defect tried: the library's v, w filters without the pole at
/// τ = 1 and the zero at 1/√(8/3) (w fails).
#[test]
fn theory_val_check_series_von_karman_zoh_records() {
    let dir = temp_dir("cs-vk-zoh");
    let u = vk_zoh_records(Form::First, 1.0, L_M, NOISE_DT_S, 2301);
    let w = vk_zoh_records(Form::Second, 1.0, L_M, NOISE_DT_S, 2302);
    let file = dir.join("vk-zoh.parquet");
    write_parquet(&file, &[("ug_mps", &u), ("wg_mps", &w)]);
    for (sigma, want) in [("1", 0), ("1.1", 1)] {
        let zoh = ["--sampling", "zoh", "--noise-dt", "0.01"];
        let (code, j, err) = check_json(&file, &uw_args("von-karman", sigma, &zoh));
        for i in 0..2 {
            println!("von Karman zoh sigma {sigma}: {}", summary(&j, i));
            assert_eq!(failed(&j, i).is_empty(), want == 0, "{sigma} {i}");
        }
        assert_eq!(code, want, "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Exact samples (circulant embedding) pass: u and w in one file and one call, v with
/// its own σ and L, and v again read as a MIL-HDBK-1797 length (half the 8785C one).
/// The same w records claimed as MIL-F-8785C with the 1797 length fail. Also the text
/// table and `--report`.
#[test]
fn theory_val_check_series_exact_dryden_samples_pass() {
    let dir = temp_dir("cs-exact");
    let u = exact_records(Form::First, 1.0, L_M, N_RECORDS, 2101);
    let v = exact_records(Form::Second, 2.0, 300.0, N_RECORDS, 2102);
    let w = exact_records(Form::Second, 1.0, L_M, N_RECORDS, 2103);
    let file = dir.join("exact.parquet");
    write_parquet(&file, &[("ug_mps", &u), ("vg_mps", &v), ("wg_mps", &w)]);
    let (code, j, err) = check_json(
        &file,
        &[
            "--column",
            "ug_mps",
            "--component",
            "u",
            "--column",
            "vg_mps",
            "--component",
            "v",
            "--column",
            "wg_mps",
            "--component",
            "w",
            "--sigma",
            "1",
            "--sigma",
            "2",
            "--sigma",
            "1",
            "--length",
            "150",
            "--length",
            "300",
            "--length",
            "150",
        ],
    );
    for i in 0..3 {
        println!("exact: {}", summary(&j, i));
    }
    assert_eq!(code, 0, "{err}\n{j:#}");
    for i in 0..3 {
        assert!(failed(&j, i).is_empty(), "{i}: {:?}", failed(&j, i));
        assert_eq!(j["results"][i]["n_records"], N_RECORDS);
        assert_eq!(
            j["results"][i]["verdict"]["checks"]
                .as_array()
                .unwrap()
                .len(),
            15
        );
    }
    let v1797 = [
        "--column",
        "vg_mps",
        "--component",
        "v",
        "--sigma",
        "2",
        "--length",
        "150",
    ];
    let (code, j, err) = check_json(
        &file,
        &[&v1797[..], &["--length-convention", "mil-hdbk-1797"]].concat(),
    );
    println!("exact, 1797 length: {}", summary(&j, 0));
    assert_eq!(code, 0, "{err}\n{j:#}");
    assert_eq!(j["results"][0]["length_8785c_m"], 300.0);
    let (code, j, _) = check_json(&file, &v1797);
    println!("exact, 1797 length read as 8785C: {}", summary(&j, 0));
    assert_eq!(code, 1, "a 1797 length read as 8785C must fail");
    assert!(!failed(&j, 0).is_empty());
    // Text table and the report.
    let rep = dir.join("report");
    let fs = FS_HZ.to_string();
    let vs = V_MPS.to_string();
    let mut args = vec![
        "check-series",
        file.to_str().unwrap(),
        "--fs",
        &fs,
        "--speed",
        &vs,
    ];
    args.extend_from_slice(&W_FLAGS);
    args.extend_from_slice(&["--report", rep.to_str().unwrap()]);
    let (code, out, err) = beaver(&args);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("wg_mps") && out.contains("PASS") && out.contains("overall: PASS"),
        "{out}"
    );
    for f in ["psd_series.svg", "psd_series.png", "check.json"] {
        assert!(rep.join(f).metadata().unwrap().len() > 100, "{f}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The held-noise filter passes against the ZOH theory at its noise_dt (CSV input), with
/// two holds per output sample and with one. (Sampled at the hold instants, held noise
/// changes R only at O((h/τ)²) here, h/τ ≈ 0.005: the exact theory would pass these
/// records too; what the ZOH path must get right is the lag step, noise_dt × mstep.)
#[test]
fn theory_val_check_series_zoh_filter_passes() {
    let dir = temp_dir("cs-zoh");
    for (dt, seed) in [(NOISE_DT_S, 2111), (NOISE_DT_LONG_S, 2112)] {
        let w = zoh_records(Form::Second, 1.0, L_M, dt, seed);
        let file = dir.join(format!("zoh{seed}.csv"));
        write_csv(&file, "wg_mps", &w);
        let dts = dt.to_string();
        let zoh = ["--sampling", "zoh", "--noise-dt", &dts];
        let (code, j, err) = check_json(&file, &[&W_FLAGS[..], &zoh].concat());
        println!("zoh {dt} s: {}", summary(&j, 0));
        assert_eq!(code, 0, "{err}\n{j:#}");
        assert!(failed(&j, 0).is_empty());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Records of the wrong process fail, for both generators: σ × 1.1 (variance and band
/// power), L × 0.7 (the spectrum's level and shape at the same variance), and the
/// first-order (u) form used for w (the shape).
#[test]
fn theory_val_check_series_wrong_records_fail() {
    let dir = temp_dir("cs-wrong");
    let cases: [(&str, Form, f64, f64); 3] = [
        ("sigma x 1.1", Form::Second, 1.1, L_M),
        ("L x 0.7", Form::Second, 1.0, 0.7 * L_M),
        ("first-order w", Form::First, 1.0, L_M),
    ];
    for (i, (what, form, sigma, l)) in cases.into_iter().enumerate() {
        for zoh in [false, true] {
            let seed = 2120 + i as u64;
            let recs = if zoh {
                zoh_records(form, sigma, l, NOISE_DT_S, seed)
            } else {
                exact_records(form, sigma, l, N_RECORDS, seed)
            };
            let file = dir.join(format!("wrong{i}{zoh}.parquet"));
            write_parquet(&file, &[("wg_mps", &recs)]);
            let extra: Vec<&str> = if zoh {
                vec!["--sampling", "zoh", "--noise-dt", "0.01"]
            } else {
                vec![]
            };
            let (code, j, err) = check_json(&file, &[&W_FLAGS[..], &extra].concat());
            println!("{what} (zoh {zoh}): {}", summary(&j, 0));
            assert_eq!(code, 1, "{what} (zoh {zoh}) must fail: {err}\n{j:#}");
            let f = failed(&j, 0);
            if sigma != 1.0 {
                assert!(f.contains(&"variance_ratio".to_string()), "{what}: {f:?}");
            } else {
                assert!(
                    f.iter()
                        .any(|c| c.starts_with("log_bias") || c == "band_power"),
                    "{what}: {f:?}"
                );
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The bad files of `check_series_bad_input_is_refused_with_one_line`, in `dir`: a good
/// CSV and one file per defect, named after it.
fn write_bad_files(dir: &Path) {
    let mut rng = ChaCha8Rng::seed_from_u64(2130);
    let mut recs = |m: usize, n: usize| -> Vec<Vec<f64>> {
        (0..m)
            .map(|_| (0..n).map(|_| normal(&mut rng)).collect())
            .collect()
    };
    write_csv(&dir.join("good.csv"), "wg_mps", &recs(3, 600));
    let mut nan = recs(3, 600);
    nan[1][17] = f64::NAN;
    write_csv(&dir.join("nan.csv"), "wg_mps", &nan);
    write_csv(&dir.join("one.csv"), "wg_mps", &recs(1, 600));
    write_parquet(&dir.join("short.parquet"), &[("wg_mps", &recs(3, 100))]);
    let mut uneven = recs(3, 600);
    uneven[2].truncate(550);
    write_csv(&dir.join("uneven.csv"), "wg_mps", &uneven);
    std::fs::write(dir.join("text.csv"), "run_index,wg_mps\n0,1.0\n0,gusty\n").unwrap();
    let mut t = Table::default();
    t.push("run_index", Col::U64(vec![0, 1]));
    t.push("wg_mps", Col::Str(vec!["a".into(), "b".into()]));
    let (schema, batch) = t.batch().unwrap();
    write_batches(&dir.join("strings.parquet"), schema, &[batch], &[]).unwrap();
    std::fs::write(dir.join("garbage.parquet"), b"PAR1 this is not parquet").unwrap();
}

/// Bad input: exit status 2 and one line naming the problem, never a panic.
#[test]
fn check_series_bad_input_is_refused_with_one_line() {
    let dir = temp_dir("cs-bad");
    write_bad_files(&dir);
    // (file, flags after the file, text the message must hold); "W" stands for W_FLAGS.
    let cases = [
        (
            "good.csv",
            "--column gust --component w --length 150 --sigma 1",
            "no column 'gust'",
        ),
        ("good.csv", "W --run-column run", "no column 'run'"),
        ("nan.csv", "W", "run 1 sample 17"),
        ("one.csv", "W", "at least 2"),
        ("short.parquet", "W", "shorter than one Welch segment"),
        ("uneven.csv", "W", "different lengths"),
        ("text.csv", "W", "not a number"),
        ("strings.parquet", "W", "not numeric"),
        ("garbage.parquet", "W", "Parquet"),
        ("absent.csv", "W", "absent.csv"),
        ("good.csv", "W --fs 0", "fs"),
        ("good.csv", "W --fs -50", "fs"),
        ("good.csv", "W --speed 0", "speed"),
        (
            "good.csv",
            "W --sampling zoh --noise-dt 0.015",
            "whole multiple",
        ),
        ("good.csv", "W --sampling zoh", "noise-dt"),
        ("good.csv", "W --noise-dt 0.01", "zoh only"),
        (
            "good.csv",
            "W --column wg_mps",
            "one --component per --column",
        ),
        (
            "good.csv",
            "--column wg_mps --component w --length 150 --sigma 0",
            "sigma",
        ),
        (
            "good.csv",
            "--column wg_mps --component w --length -1 --sigma 1",
            "length",
        ),
        ("good.csv", "W --nperseg 8", "nperseg"),
        ("good.csv", "W --nperseg 65536", "nperseg"),
        (
            "good.csv",
            "W --length-convention mil-std",
            "length-convention",
        ),
    ];
    for (file, flags, want) in cases {
        let extra: Vec<&str> = flags
            .split_whitespace()
            .flat_map(|t| if t == "W" { W_FLAGS.to_vec() } else { vec![t] })
            .collect();
        let (code, _, err) = check_json(&dir.join(file), &extra);
        let line = err.trim();
        assert_eq!(code, 2, "{file} {flags}: {err}");
        assert!(!err.contains("panicked"), "{file} {flags}: {err}");
        assert_eq!(line.lines().count(), 1, "{file} {flags}: {err}");
        assert!(
            line.starts_with("error:") && line.contains(want),
            "{file} {flags}: want '{want}' in {err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// On the engine's own records (a campaign's time series, held noise at 0.01 s) the
/// check's statistics are those of `analyze` on the same runs, to round-off: the same
/// theory, Welch estimates and acceptance rule (start-up test aside, which needs the
/// filters' start).
#[test]
fn check_series_agrees_with_analyze_on_engine_records() {
    use beaver_mc::check_series::{check_series, CheckOptions, Sampling, SeriesSpec, Spectrum};
    use beaver_mc::turbulence::{Axis, LengthConvention};
    let dir = temp_dir("cs-engine");
    let spec = r#"
        [campaign]
        name = "cs-engine"
        replicates = 8
        duration = 30.0
        timeseries = { decimate = 1, channels = ["ug_mps", "wg_mps"] }
        [campaign.psd]
        nperseg = 256
        channels = ["ug_mps", "wg_mps"]
        [integrator]
        method = "rk4"
        step = 0.01
    "#;
    let c = beaver_mc::campaign::Campaign::parse(spec, "cs-engine.toml").unwrap();
    let out = dir.join("ds");
    assert_eq!(crate::common::run_fresh(&c, &out).failed(), 0);
    let an = beaver_mc::analysis::analyze(&out, &Default::default()).unwrap();
    let specs: Vec<SeriesSpec> = [("ug_mps", Axis::U), ("wg_mps", Axis::W)]
        .into_iter()
        .map(|(column, axis)| SeriesSpec {
            column: column.into(),
            axis,
            sigma_mps: 1.0,
            length_m: 150.0,
        })
        .collect();
    let opts = CheckOptions::new(50.0, an.results[0].v_theory_mps)
        .spectrum(Spectrum::Dryden)
        .sampling(Sampling::Zoh { noise_dt_s: 0.01 })
        .length_convention(LengthConvention::Mil8785c)
        .run_column("run_index")
        .nperseg(Some(256));
    let ts = out.join("timeseries/part-000000.parquet");
    let check = check_series(&ts, &specs, &opts).unwrap();
    for (s, col) in check.results.iter().zip(["ug_mps", "wg_mps"]) {
        let a = an.results.iter().find(|r| r.channel == col).unwrap();
        let av = a.verdict.as_ref().unwrap();
        let mut compared = 0;
        for c in &s.verdict.checks {
            let ac = av.checks.iter().find(|x| x.name == c.name).unwrap();
            let tol = 1e-9 * (1.0 + ac.value.abs());
            assert!(
                (c.value - ac.value).abs() < tol,
                "{col} {}: {} vs analyze {}",
                c.name,
                c.value,
                ac.value
            );
            assert_eq!(c.pass, ac.pass, "{col} {}", c.name);
            compared += 1;
        }
        assert_eq!(compared, 15, "{col}");
        assert_eq!(s.n_samples, c.samples_after_warmup());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
