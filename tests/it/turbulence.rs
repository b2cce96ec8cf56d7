//! theory_val_*: realised turbulence against Dryden theory (docs/design/turbulence.md §3).
//!
//! Every check is a statistical test at a family-wise α = 1 % (Bonferroni over the
//! checks of one test), with standard errors from the correlated-record formula and the
//! between-run spread, and the expected Welch estimate of the *sampled* process as the
//! reference (leakage and aliasing included). The seeds are fixed, so each test is
//! deterministic; the tolerances are what a correct generator passes with 99 %
//! probability, not tuned values.

use beaver_mc::integrate::{Method, Settings};
use beaver_mc::linearize::linearize;
use beaver_mc::sim::{
    simulate, FilterStart, FilterVariant, NoiseMode, RunOutput, RunSpec, TurbulenceSpec,
};
use beaver_mc::stats::distribution::{
    chi2_over_nu_quantile, mean_square_variance, normal_quantile,
};
use beaver_mc::turbulence::spectra::{autocovariance, sampled_autocovariance, SampledModel};
use beaver_mc::turbulence::{Axis, DrydenParams};
use beaver_mc::welch::{Welch, WelchConfig};

const GUSTS: [&str; 3] = ["ug_mps", "vg_mps", "wg_mps"];

fn ensemble(spec: &RunSpec, m: u64) -> Vec<RunOutput> {
    (0..m)
        .map(|r| {
            let out = simulate(&RunSpec {
                replicate: r,
                ..spec.clone()
            })
            .unwrap();
            assert_eq!(out.status.name(), "completed", "{}", out.message);
            out
        })
        .collect()
}

/// Per-run mean square of channel `name` after the first `skip` samples.
fn mean_squares(runs: &[RunOutput], name: &str, skip: usize) -> Vec<f64> {
    runs.iter()
        .map(|o| {
            let x = &o.channel(name).unwrap()[skip..];
            x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64
        })
        .collect()
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (m, s)
}

/// z for a two-sided family-wise α = 1 % over `checks` tests.
fn z_family(checks: usize) -> f64 {
    normal_quantile(1.0 - 0.01 / (2.0 * checks as f64))
}

struct Verdict {
    failures: Vec<String>,
    checks: usize,
}

/// Variance, PSD (coverage and log-bias) and autocorrelation of the three gust channels.
/// `varying`: theory at the ensemble-mean airspeed; otherwise at the design (trim) airspeed.
fn check_against_theory(
    runs: &[RunOutput],
    p: &DrydenParams,
    model: SampledModel,
    fs: f64,
    skip: usize,
    varying: bool,
) -> Verdict {
    let ts = 1.0 / fs;
    let m = runs.len();
    let v_mean = if varying {
        runs.iter()
            .map(|r| mean_sd(&r.channel("V_mps").unwrap()[skip..]).0)
            .sum::<f64>()
            / m as f64
    } else {
        runs[0].trim.as_ref().unwrap().x.v_mps
    };
    let nperseg = 2048;
    let mut welch = Welch::new(WelchConfig::half_overlap(nperseg)).unwrap();
    let lags: Vec<usize> = (0..=10).map(|j| j * (fs as usize) / 2).collect(); // 0 … 5 s
                                                                              // Checks: per axis 1 variance + 1 log-bias + lags; coverage is a separate criterion.
    let checks = 3 * (2 + lags.len());
    let z = z_family(checks);
    let mut failures = vec![];
    for ax in Axis::ALL {
        let name = GUSTS[ax.index()];
        let n = runs[0].channel(name).unwrap().len() - skip;
        let r = sampled_autocovariance(p, ax, v_mean, ts, model, nperseg.max(n));
        let c = AxisCheck {
            runs,
            name,
            skip,
            n,
            z,
            r: &r,
        };
        c.variance(&mut failures);
        c.psd(&mut welch, fs, &mut failures);
        let exact = (model == SampledModel::Exact).then_some((p, ax, v_mean));
        c.autocovariance(&lags, ts, exact, &mut failures);
    }
    Verdict { failures, checks }
}

/// One gust channel's checks against its sampled autocovariance `r` (n samples a run
/// after `skip`, family-wise z).
struct AxisCheck<'a> {
    runs: &'a [RunOutput],
    name: &'a str,
    skip: usize,
    n: usize,
    z: f64,
    r: &'a [f64],
}

impl AxisCheck<'_> {
    /// Check 1, the variance: the ensemble mean of the per-run mean square against R[0].
    fn variance(&self, failures: &mut Vec<String>) {
        let (runs, name, skip, n, z, r) = (self.runs, self.name, self.skip, self.n, self.z, self.r);
        let m = runs.len();
        let ms = mean_squares(runs, name, skip);
        let (ms_mean, ms_sd) = mean_sd(&ms);
        let se = (mean_square_variance(r, n) / m as f64)
            .sqrt()
            .max(ms_sd / (m as f64).sqrt());
        let dev = ms_mean - r[0];
        println!(
            "{name}: variance ratio {:.4} (R0 {:.4}, SE {:.4}, z {:.2})",
            ms_mean / r[0],
            r[0],
            se,
            dev / se
        );
        if dev.abs() > z * se {
            failures.push(format!(
                "{name}: variance {ms_mean:.4} vs {:.4} (z = {:.2})",
                r[0],
                dev / se
            ));
        }
    }

    /// Check 2, the PSD: the ensemble-mean Welch estimate against the expected one over
    /// the band 3·df … fs/4 (coverage of the per-bin 99 % band, log-spectral bias).
    fn psd(&self, welch: &mut Welch, fs: f64, failures: &mut Vec<String>) {
        let (runs, name, skip, n, z, r) = (self.runs, self.name, self.skip, self.n, self.z, self.r);
        let m = runs.len();
        let nperseg = welch.config().nperseg;
        let expected = welch.expected(r, fs).unwrap();
        let k = welch.config().segments(n);
        let nu = m as f64 * welch.edof(k);
        let (lo, hi) = (
            chi2_over_nu_quantile(0.005, nu),
            chi2_over_nu_quantile(0.995, nu),
        );
        let psds: Vec<Vec<f64>> = runs
            .iter()
            .map(|o| welch.psd(&o.channel(name).unwrap()[skip..], fs))
            .collect();
        let bins: Vec<usize> = (3..=nperseg / 4).collect();
        let mut inside = 0;
        for &j in &bins {
            let mean = psds.iter().map(|p| p[j]).sum::<f64>() / m as f64;
            let ratio = mean / expected[j];
            if ratio >= lo && ratio <= hi {
                inside += 1;
            }
        }
        let coverage = inside as f64 / bins.len() as f64;
        // Log-spectral bias ln(mean over bins of P̂/E), SE from the between-run spread.
        let per_run_bias: Vec<f64> = psds
            .iter()
            .map(|p| {
                (bins.iter().map(|&j| p[j] / expected[j]).sum::<f64>() / bins.len() as f64).ln()
            })
            .collect();
        let all = (bins
            .iter()
            .map(|&j| psds.iter().map(|p| p[j]).sum::<f64>() / m as f64 / expected[j])
            .sum::<f64>()
            / bins.len() as f64)
            .ln();
        let (_, sd) = mean_sd(&per_run_bias);
        let se_b = sd / (m as f64).sqrt();
        println!("{name}: PSD coverage {coverage:.3} of the 99 % band (nu {nu:.0}), log-bias {all:+.4} (SE {se_b:.4})");
        if coverage < 0.95 {
            failures.push(format!("{name}: PSD coverage {coverage:.3} < 0.95"));
        }
        if all.abs() > z * se_b {
            failures.push(format!(
                "{name}: log-spectral bias {all:+.4} (z = {:.2})",
                all / se_b
            ));
        }
    }

    /// Check 3, the autocovariance at `lags` against the sampled R[k], or the continuous
    /// R(τ) of `exact` = (parameters, axis, airspeed) (u: σ²e^(−Vτ/L)).
    fn autocovariance(
        &self,
        lags: &[usize],
        ts: f64,
        exact: Option<(&DrydenParams, Axis, f64)>,
        failures: &mut Vec<String>,
    ) {
        let (runs, name, skip, n, z, r) = (self.runs, self.name, self.skip, self.n, self.z, self.r);
        let m = runs.len();
        for &lag in lags {
            let est: Vec<f64> = runs
                .iter()
                .map(|o| {
                    let x = &o.channel(name).unwrap()[skip..];
                    x.iter().zip(&x[lag..]).map(|(a, b)| a * b).sum::<f64>() / (n - lag) as f64
                })
                .collect();
            let (mean, sd) = mean_sd(&est);
            let want = match exact {
                Some((p, ax, v_mean)) => autocovariance(p, ax, lag as f64 * ts, v_mean),
                None => r[lag],
            };
            let se = sd / (m as f64).sqrt();
            if (mean - want).abs() > z * se {
                failures.push(format!(
                    "{name}: R({:.2} s) = {mean:.4} vs {want:.4} (z = {:.2})",
                    lag as f64 * ts,
                    (mean - want) / se
                ));
            }
        }
    }
}

fn spec(filter: FilterVariant, integrator: Settings) -> RunSpec {
    RunSpec {
        duration_s: 200.0,
        output_rate_hz: 100.0,
        integrator,
        turbulence: Some(TurbulenceSpec {
            filter,
            ..TurbulenceSpec::oloop2()
        }),
        seed: 20261213,
        ..RunSpec::default()
    }
}

fn assert_pass(v: Verdict) {
    assert!(
        v.failures.is_empty(),
        "{} of {} checks failed:\n{}",
        v.failures.len(),
        v.checks,
        v.failures.join("\n")
    );
}

#[test]
fn theory_val_constant_filter_held_noise_rk4() {
    let runs = ensemble(
        &spec(FilterVariant::Constant, Settings::fixed(Method::Rk4, 0.01)),
        40,
    );
    assert_pass(check_against_theory(
        &runs,
        &DrydenParams::OLOOP2,
        SampledModel::Zoh,
        100.0,
        0,
        false,
    ));
}

#[test]
fn theory_val_constant_filter_held_noise_rk45_breakpoints() {
    let runs = ensemble(&spec(FilterVariant::Constant, Settings::default()), 40);
    assert_pass(check_against_theory(
        &runs,
        &DrydenParams::OLOOP2,
        SampledModel::Zoh,
        100.0,
        0,
        false,
    ));
}

/// Airspeed-varying coefficients: u keeps variance σ² for any V(t); the spectrum is a
/// V-mixture, compared at the ensemble-mean airspeed (docs/design/turbulence.md §2.6).
#[test]
fn theory_val_varying_filter_held_noise_rk4() {
    let runs = ensemble(
        &spec(FilterVariant::Varying, Settings::fixed(Method::Rk4, 0.01)),
        40,
    );
    assert_pass(check_against_theory(
        &runs,
        &DrydenParams::OLOOP2,
        SampledModel::Zoh,
        100.0,
        0,
        true,
    ));
}

/// Exact discretisation: the samples are those of the continuous process.
#[test]
fn theory_val_discrete_filter_exact_samples() {
    let runs = ensemble(&spec(FilterVariant::Discrete, Settings::default()), 40);
    assert_pass(check_against_theory(
        &runs,
        &DrydenParams::OLOOP2,
        SampledModel::Exact,
        100.0,
        0,
        false,
    ));
}

/// FDC's RandomNumber block: N(0,1) per step of h without 1/√h scaling is unit-intensity
/// noise times h, so the gust std is σ√h (0.141 σ at h = 0.02 s, docs/design/model.md §7). Compared
/// with the ZOH model scaled by h, sampled at 1/h; zero start with 20 s discarded.
#[test]
fn theory_val_per_step_noise_has_historical_intensity() {
    let h = 0.02;
    let s = RunSpec {
        duration_s: 220.0,
        output_rate_hz: 1.0 / h,
        integrator: Settings::fixed(Method::Rk4, h),
        turbulence: Some(TurbulenceSpec {
            noise: NoiseMode::PerStep,
            start: FilterStart::Zero,
            ..TurbulenceSpec::oloop2()
        }),
        seed: 77,
        ..RunSpec::default()
    };
    let runs = ensemble(&s, 40);
    let skip = (20.0 / h) as usize;
    let p = DrydenParams::OLOOP2;
    let z = z_family(3);
    for ax in Axis::ALL {
        let name = GUSTS[ax.index()];
        let n = runs[0].channel(name).unwrap().len() - skip;
        let r: Vec<f64> = sampled_autocovariance(&p, ax, 45.0, h, SampledModel::Zoh, n)
            .iter()
            .map(|x| x * h)
            .collect();
        let ms = mean_squares(&runs, name, skip);
        let (mean, sd) = mean_sd(&ms);
        let se = (mean_square_variance(&r, n) / runs.len() as f64)
            .sqrt()
            .max(sd / (runs.len() as f64).sqrt());
        let std_ratio = mean.sqrt() / (p.sigma()[ax.index()] * h.sqrt());
        println!(
            "{name}: std {:.4} = {std_ratio:.4} σ√h (z {:.2})",
            mean.sqrt(),
            (mean - r[0]) / se
        );
        assert!(
            (mean - r[0]).abs() <= z * se,
            "{name}: mean square {mean} vs σ²h·zoh {}",
            r[0]
        );
        // The historical figure, quoted to 3 digits (±0.0005), within the same z of the
        // std's standard error (se of the mean square / (2 std)).
        let bound = 0.0005 + z * se / (2.0 * mean.sqrt());
        assert!(
            (mean.sqrt() - 0.141).abs() < bound,
            "{name}: std {} vs the historical 0.141 (bound {bound})",
            mean.sqrt()
        );
    }
}

/// Held noise is addressed by (seed, replicate, axis, sample): every integrator sees the
/// same samples, bit for bit.
#[test]
fn theory_val_held_noise_identical_across_integrators() {
    let base = RunSpec {
        duration_s: 5.0,
        output_rate_hz: 100.0,
        ..spec(FilterVariant::Constant, Settings::default())
    };
    let outs: Vec<RunOutput> = [
        Settings::fixed(Method::Rk4, 0.01),
        Settings::default(),
        Settings::adaptive(Method::Adams, 1e-7, 1e-7),
        Settings::adaptive(Method::Gear, 1e-6, 1e-6),
    ]
    .into_iter()
    .map(|integrator| {
        simulate(&RunSpec {
            integrator,
            ..base.clone()
        })
        .unwrap()
    })
    .collect();
    for ch in ["noise_u", "noise_v", "noise_w"] {
        let a = outs[0].channel(ch).unwrap();
        for o in &outs[1..] {
            assert_eq!(o.channel(ch).unwrap(), a, "{ch}");
        }
    }
    // And the gusts agree to the integration tolerance: every integrator, gear included.
    // rk4 at 0.01 s integrates the held-noise filters exactly but for its local error
    // (the filter poles V/L ≈ 0.3 /s: (0.003)⁵/120 per step, negligible); each adaptive
    // method's global error is at most its steps × the local tolerance (rtol·|x| + atol,
    // with |x| ≤ max |wg| here: the stable filters contract older errors). Measured:
    // rk45 3.6e-12, adams 2.8e-12, gear 2.5e-5 (bound 7e-4 over its steps).
    let wmax = outs[0]
        .channel("wg_mps")
        .unwrap()
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    for (i, (o, tol)) in outs.iter().zip([0.0, 1e-6, 1e-7, 1e-6]).enumerate().skip(1) {
        let d = o
            .channel("wg_mps")
            .unwrap()
            .iter()
            .zip(outs[0].channel("wg_mps").unwrap())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let bound = o.stats.steps as f64 * tol * (wmax + 1.0);
        eprintln!(
            "integrator {i}: wg differs from rk4 by {d:e} (bound {bound:e}, {} steps)",
            o.stats.steps
        );
        assert!(d < bound, "integrator {i}: wg differs by {d} > {bound}");
    }
}

/// Small inputs: the nonlinear response minus trim matches the linear model's response;
/// the mismatch is second order, so doubling the amplitude quadruples it.
#[test]
fn theory_val_nonlinear_matches_linear_for_small_inputs() {
    use beaver_mc::integrate::Solver;
    use beaver_mc::model::{Beaver, Vec12};
    use beaver_mc::sim::{ControlInput, DiscreteGust};
    type Case = (&'static str, fn(f64) -> RunSpec);
    let cases: [Case; 2] = [
        ("elevator block", |a| RunSpec {
            inputs: vec![format!("elevator:block:amplitude={a},start=1,duration=2")
                .parse::<ControlInput>()
                .unwrap()],
            ..calm()
        }),
        ("1-cos gust w", |a| RunSpec {
            gusts: vec![
                format!("w:1-cos:amplitude={},start=1,duration=3", 100.0 * a)
                    .parse::<DiscreteGust>()
                    .unwrap(),
            ],
            ..calm()
        }),
    ];
    fn calm() -> RunSpec {
        RunSpec {
            duration_s: 20.0,
            output_rate_hz: 20.0,
            turbulence: None,
            integrator: Settings::adaptive(Method::Rk45, 1e-10, 1e-12),
            ..RunSpec::default()
        }
    }
    for (label, mk) in cases {
        let mut errs = vec![];
        for amp in [0.005, 0.01] {
            let s = mk(amp);
            let nl = simulate(&s).unwrap();
            let tp = nl.trim.clone().unwrap();
            let (x0, u0) = (tp.x.to_vector(), tp.u.to_vector());
            let lin = linearize(&Beaver::fdc(), &x0, &u0);
            // Linear model δẋ = A δx + B δu(t), same input, same breakpoints.
            let (inputs, gusts) = (s.inputs.clone(), s.gusts.clone());
            let du = move |t: f64| {
                let mut d = Vec12::zeros();
                for i in &inputs {
                    d[i.control.index()] += i.value(t);
                }
                for g in &gusts {
                    let (w, wd) = g.value(t);
                    d[6 + g.axis.index()] += w;
                    d[9 + g.axis.index()] += wd;
                }
                d
            };
            let mut solver =
                Solver::<12>::new(Settings::adaptive(Method::Rk45, 1e-10, 1e-12)).unwrap();
            let (mut t, mut dx) = (0.0, Vec12::zeros());
            let mut max_err = 0.0f64;
            let mut max_resp = 0.0f64;
            let edges = [1.0, 3.0, 4.0];
            for k in 1..=(20.0 * 20.0) as usize {
                let t_out = k as f64 / 20.0;
                let inside: Vec<f64> = edges
                    .iter()
                    .copied()
                    .filter(|&e| e > t && e < t_out)
                    .collect();
                for e in inside {
                    let tm = 0.5 * (t + e);
                    let mut sys = |tt: f64, x: &Vec12| {
                        lin.a * x + lin.b * du(if s.inputs.is_empty() { tt } else { tm })
                    };
                    solver.advance(&mut sys, &mut t, &mut dx, e).unwrap();
                    solver.discontinuity();
                }
                let tm = 0.5 * (t + t_out);
                let mut sys = |tt: f64, x: &Vec12| {
                    lin.a * x + lin.b * du(if s.inputs.is_empty() { tt } else { tm })
                };
                solver.advance(&mut sys, &mut t, &mut dx, t_out).unwrap();
                for (i, name) in ["V_mps", "alpha_rad", "q_radps", "theta_rad"]
                    .iter()
                    .enumerate()
                {
                    let si = [0, 1, 4, 7][i];
                    let scale = [45.0, 1.0, 1.0, 1.0][i]; // V relative to its size, angles in rad
                    let nlv = nl.channel(name).unwrap()[k] - x0[si];
                    max_err = max_err.max((nlv - dx[si]).abs() / scale);
                    max_resp = max_resp.max(dx[si].abs() / scale);
                }
            }
            println!("{label} amplitude {amp}: max |nonlinear − linear| {max_err:.3e} of response {max_resp:.3e}");
            assert!(
                max_err < 0.05 * max_resp,
                "{label}: mismatch {max_err} vs response {max_resp}"
            );
            errs.push(max_err);
        }
        let ratio = errs[1] / errs[0];
        assert!(
            (3.2..4.8).contains(&ratio),
            "{label}: mismatch ratio {ratio} for 2× amplitude (2nd order → 4)"
        );
    }
}

/// scipy_val: our Welch reproduces `scipy.signal.welch` on the same samples to 1e-10
/// relative (tests/data/welch_golden.json, scipy 1.15.3), for even and odd segment
/// lengths, with and without overlap.
#[test]
fn scipy_val_welch_matches_scipy() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/welch_golden.json");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let x: Vec<f64> = v["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_f64().unwrap())
        .collect();
    let fs = v["fs"].as_f64().unwrap();
    for case in v["cases"].as_array().unwrap() {
        let cfg = WelchConfig {
            nperseg: case["nperseg"].as_u64().unwrap() as usize,
            noverlap: case["noverlap"].as_u64().unwrap() as usize,
        };
        let mut w = Welch::new(cfg).unwrap();
        let got = w.psd(&x, fs);
        let want: Vec<f64> = case["psd"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_f64().unwrap())
            .collect();
        let f: Vec<f64> = case["f"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_f64().unwrap())
            .collect();
        assert_eq!(got.len(), want.len(), "{cfg:?}");
        for (a, b) in cfg.frequencies(fs).iter().zip(&f) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0));
        }
        let worst = got
            .iter()
            .zip(&want)
            .map(|(a, b)| ((a - b) / b).abs())
            .fold(0.0, f64::max);
        println!("{cfg:?}: worst relative deviation from scipy {worst:.2e}");
        assert!(worst <= 1e-10, "{cfg:?}: {worst}");
    }
}

/// scipy_val: the von Kármán autocovariances of [`beaver_mc::turbulence::von_karman`]
/// (Bessel K by the `puruspe` crate) equal the same forms evaluated with
/// `scipy.special.kv` (tests/data/von_karman_golden.json) to 1e-12 relative, over
/// lags from 1e-4 s to 100 s (ζ from 2e-5 to 22). Defect tried: K_{1/3} taken as
/// K_{2/3} in the u form (38.2 against scipy's 1.69 at τ = 1e-4 s).
#[test]
fn scipy_val_von_karman_autocovariance_matches_scipy() {
    use beaver_mc::turbulence::von_karman::autocovariance;
    use beaver_mc::turbulence::{Axis, DrydenParams};
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/von_karman_golden.json"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let num = |k: &str| v[k].as_f64().unwrap();
    let (s, l, speed) = (num("sigma"), num("length_m"), num("v_mps"));
    let p = DrydenParams::new([s; 3], [l; 3], Default::default()).unwrap();
    let arr = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_f64().unwrap())
            .collect()
    };
    let taus = arr("tau_s");
    let mut worst = 0.0f64;
    for (axis, key) in [(Axis::U, "u"), (Axis::W, "w"), (Axis::V, "w")] {
        for (tau, want) in taus.iter().zip(arr(key)) {
            let got = autocovariance(&p, axis, *tau, speed);
            let d = ((got - want) / want).abs();
            worst = worst.max(d);
            assert!(d <= 1e-12, "{axis:?} τ {tau}: {got} vs scipy {want}");
        }
    }
    println!("von Kármán autocovariance vs scipy.special.kv: worst relative {worst:.2e}");
}
