//! Other tools' discrete Dryden forms in the engine (issue 21, docs/generators.md).
//!
//! Two kinds of oracle. (1) Pathwise: each form's published recursion, written out here
//! from its source (MIL-HDBK-1797 as cited by Yeager 1998 eqs. (30)–(32); Yeager eqs.
//! (18)–(20) for JSBSim's Tustin form; x_{k+1} = x_k + T(A x_k + B n_k) for forward
//! Euler), is run on the engine's own noise draws (the turbulence streams, one N(0, 1)
//! per axis and sample) and must reproduce the recorded gust samples to rounding.
//! (2) Conformance: `analyze` judges the forms against Dryden theory as exact samples;
//! the statements asserted are what the measured verdicts show (docs/results.md).

use crate::common::run_fresh;
use beaver_mc::analysis::{analyze, AnalyzeOptions, VerdictKind};
use beaver_mc::campaign::Campaign;
use beaver_mc::integrate::{Method, Settings};
use beaver_mc::sim::{simulate, FilterVariant, RunOutput, RunSpec, TurbulenceSpec};
use beaver_mc::turbulence::generators::{Form, Recursion};
use beaver_mc::turbulence::spectra::{self, SampledModel};
use beaver_mc::turbulence::{Axis, DrydenParams, NoiseStream, Stream};
use beaver_mc::welch::{Welch, WelchConfig};

const GUSTS: [&str; 3] = ["ug_mps", "vg_mps", "wg_mps"];
const STREAMS: [Stream; 3] = [Stream::TurbU, Stream::TurbV, Stream::TurbW];
const L: f64 = 150.0;
const T: f64 = 0.02;

/// One 20 s run of `filter` with the gust recorded at every sample (output interval =
/// noise_dt = T); the gusts per axis, the design speed, and the noise draws.
fn run(filter: FilterVariant) -> ([Vec<f64>; 3], f64, [Vec<f64>; 3]) {
    let spec = RunSpec {
        duration_s: 20.0,
        output_rate_hz: 1.0 / T,
        integrator: Settings::fixed(Method::Rk4, T),
        turbulence: Some(TurbulenceSpec {
            filter,
            noise_dt_s: T,
            ..TurbulenceSpec::oloop2()
        }),
        seed: 2101,
        replicate: 3,
        ..RunSpec::default()
    };
    let out: RunOutput = simulate(&spec).unwrap();
    assert_eq!(out.status.name(), "completed", "{}", out.message);
    let g = GUSTS.map(|c| out.channel(c).unwrap().to_vec());
    let v = out.channel("V_mps").unwrap()[0];
    let n = g[0].len();
    let eta = STREAMS.map(|s| {
        let mut st = NoiseStream::new(spec.seed, spec.replicate, s);
        (0..n + 2).map(|_| st.next()).collect::<Vec<_>>()
    });
    (g, v, eta)
}

fn max_abs(r: impl Iterator<Item = f64>) -> f64 {
    r.fold(0.0, |m, x| m.max(x.abs()))
}

/// MIL-HDBK-1797 first-order equations, 1797 lengths (L_u = L, L_v = L_w = L/2 for the
/// 8785C L = 150 m of OLOOP2): g_{k+1} = (1 − V T/L') g_k + σ √(2 V T/L') η_k on every
/// axis, σ = 1 m/s. Defect tried: the 8785C length on v, w (L' = L) — v residual 1.7e-1:
/// FAIL.
#[test]
fn theory_val_hdbk_1797_recursion_on_the_engine_draws() {
    let (g, v, eta) = run(FilterVariant::Hdbk1797Discrete);
    for a in 0..3 {
        let lp = if a == 0 { L } else { L / 2.0 };
        let (p, q) = (1.0 - v * T / lp, (2.0 * v * T / lp).sqrt());
        let r = max_abs((0..g[a].len() - 1).map(|k| g[a][k + 1] - p * g[a][k] - q * eta[a][k]));
        assert!(r < 1e-9, "{}: residual {r:e}", GUSTS[a]);
    }
}

/// JSBSim's Tustin form as Yeager (NASA CR-1998-206937) writes it: τ = L/V,
/// C = 1/(τ_u tan(T/(2τ_u))) (eq. 19, prewarped at V/L_u on every axis),
/// u: ξ_k = −(1 − Cτ)/(1 + Cτ) ξ_{k−1} + σ√(2τ/T)/(1 + Cτ)(ν_k + ν_{k−1}) (eq. 18);
/// v, w (eq. 20, ω = V/L): ξ_k = −2(ω² − C²)/(ω + C)² ξ_{k−1} − (ω − C)²/(ω + C)² ξ_{k−2}
/// plus σ√(3ω/T)/(ω + C)² [(C + ω/√3) ν_k + (2ω/√3) ν_{k−1} + (ω/√3 − C) ν_{k−2}].
/// Defect tried: no prewarping (C = 2/T) — u residual 6.8e-7: FAIL.
#[test]
fn theory_val_jsbsim_tustin_recursion_on_the_engine_draws() {
    let (g, v, nu) = run(FilterVariant::JsbsimTustin);
    let tau_u = L / v;
    let c = 1.0 / tau_u / (T / 2.0 / tau_u).tan();
    let tau = L / v;
    let p = -(1.0 - c * tau) / (1.0 + c * tau);
    let q = (2.0 * tau / T).sqrt() / (1.0 + c * tau);
    let r =
        max_abs((1..g[0].len()).map(|k| g[0][k] - p * g[0][k - 1] - q * (nu[0][k] + nu[0][k - 1])));
    assert!(r < 1e-9, "u: residual {r:e}");
    let w = v / L;
    let s3 = 3f64.sqrt();
    let den = (w + c).powi(2);
    for a in 1..3 {
        let (x, n) = (&g[a], &nu[a]);
        let r = max_abs((2..x.len()).map(|k| {
            x[k] + 2.0 * (w * w - c * c) / den * x[k - 1] + (w - c).powi(2) / den * x[k - 2]
                - (3.0 * w / T).sqrt() / den
                    * ((c + w / s3) * n[k] + 2.0 / s3 * w * n[k - 1] + (w / s3 - c) * n[k - 2])
        }));
        assert!(r < 1e-9, "{}: residual {r:e}", GUSTS[a]);
    }
}

/// Forward Euler of the continuous filters, x_{k+1} = x_k + T(A x_k + B n_k) with
/// n_k = η_k/√T ~ N(0, 1/T), written out here on the FDC-form filters (u: ẋ = n − (V/L)x,
/// g = σ√(2V/L) x; v, w: ẋ₁ = x₂, ẋ₂ = n − (V/L)² x₁ − 2(V/L) x₂,
/// g = σ√(L/V)(V/L)² x₁ + σ√(3L/V)(V/L) x₂). The initial state is solved from the first
/// two samples, then the test's own recursion must give every later sample. Defect
/// tried: the exact transition e^(AT) in place of I + AT — v residual 5.7e-3: FAIL.
#[test]
fn theory_val_forward_euler_recursion_on_the_engine_draws() {
    let (g, v, eta) = run(FilterVariant::ForwardEuler);
    let r = v / L;
    let st = T.sqrt();
    // u: the state is g / (σ√(2r)).
    let bu = (2.0 * r).sqrt();
    let mut x = g[0][0] / bu;
    let mut worst: f64 = 0.0;
    for k in 0..g[0].len() - 1 {
        x = x + T * (-r * x) + st * eta[0][k];
        worst = worst.max((bu * x - g[0][k + 1]).abs());
    }
    assert!(worst < 1e-9, "u: residual {worst:e}");
    let (b0, b1) = ((1.0 / r).sqrt() * r * r, (3.0 / r).sqrt() * r);
    for a in 1..3 {
        let y = &g[a];
        // g0 = b0 x1 + b1 x2; g1 = b0 (x1 + T x2) + b1 (x2 + T(−r² x1 − 2r x2)) + b1 √T η0.
        let m = nalgebra::Matrix2::new(
            b0,
            b1,
            b0 - b1 * T * r * r,
            b0 * T + b1 * (1.0 - 2.0 * r * T),
        );
        let rhs = nalgebra::Vector2::new(y[0], y[1] - b1 * st * eta[a][0]);
        let x0 = m.lu().solve(&rhs).unwrap();
        let (mut x1, mut x2) = (x0[0], x0[1]);
        let mut worst: f64 = 0.0;
        for k in 0..y.len() - 1 {
            let n = eta[a][k] / st;
            (x1, x2) = (x1 + T * x2, x2 + T * (n - r * r * x1 - 2.0 * r * x2));
            worst = worst.max((b0 * x1 + b1 * x2 - y[k + 1]).abs());
        }
        assert!(worst < 1e-9, "{}: residual {worst:e}", GUSTS[a]);
    }
}

fn campaign(cells: &str, replicates: usize) -> String {
    format!(
        r#"
[campaign]
name = "gen-it"
seed = 2102
replicates = {replicates}
duration = 120.0
output_rate = 10.0
block_size = 16
[campaign.psd]
nperseg = 256
channels = ["ug_mps", "vg_mps", "wg_mps"]
[operating_point]
speed = 60.0
[turbulence]
preset = "custom"
noise = "held"
[integrator]
method = "rk4"
step = 0.005
{cells}
"#
    )
}

/// One gust verdict: pass, and the whole-band log-bias with its standard error.
#[derive(Debug, Clone, Copy)]
struct Judged {
    pass: bool,
    lb: f64,
    se: f64,
}

/// Per cell, per gust axis: the verdict.
fn verdicts(text: &str, tag: &str) -> Vec<[Judged; 3]> {
    let c = Campaign::parse(text, "gen.toml").unwrap();
    let out = std::env::temp_dir().join(format!("beaver-it-gen-{tag}-{}", std::process::id()));
    assert_eq!(run_fresh(&c, &out).failed(), 0);
    let a = analyze(&out, &AnalyzeOptions::default()).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    (0..c.n_cells())
        .map(|ci| {
            std::array::from_fn(|i| {
                let r = a
                    .results
                    .iter()
                    .find(|r| {
                        r.cell_index == ci && r.kind == VerdictKind::Gust && r.channel == GUSTS[i]
                    })
                    .unwrap();
                let v = r.verdict.as_ref().unwrap_or_else(|| panic!("{}", r.note));
                let c = v.checks.iter().find(|c| c.name == "log_bias").unwrap();
                eprintln!(
                    "{tag} cell {ci} {}: {} log-bias {:+.3} (SE {:.4})",
                    GUSTS[i],
                    if v.pass { "PASS" } else { "FAIL" },
                    c.value,
                    c.se
                );
                Judged {
                    pass: v.pass,
                    lb: c.value,
                    se: c.se,
                }
            })
        })
        .collect()
}

/// The expectation of the whole-band log-bias statistic of `form` (`None`: the exact
/// discrete filter) on `axis` at airspeed `v`, sample time `t` = the output interval,
/// Welch segments of `nperseg`: ln of the band mean of E_form[j] / E_exact[j], where
/// E is the exact expected Welch estimate ([`Welch::expected`]: window leakage and
/// aliasing included) of the recursion's stationary ARMA autocovariance
/// r_0 = cᵀPc + d², r_k = cᵀΦᵏPc + cᵀΦᵏ⁻¹γ d, and of the sampled Dryden process
/// (`spectra::sampled_autocovariance`, exact). The analysis band is bins 3 … nperseg/4
/// (docs/design/turbulence.md §3.1). An independent theory of what each form must
/// show: the ensemble statistic estimates it with a bias of order SE² (ln of a mean).
fn predicted_log_bias(form: Option<Form>, axis: usize, v: f64, t: f64, nperseg: usize) -> f64 {
    let p = DrydenParams::OLOOP2;
    let exact =
        spectra::sampled_autocovariance(&p, Axis::ALL[axis], v, t, SampledModel::Exact, nperseg);
    let r = match form {
        None => exact.clone(),
        Some(f) => {
            let rec = Recursion::new(f, &p, axis, v, t);
            let pm = rec.stationary().unwrap();
            let (mut phik, mut phik1) = (nalgebra::Matrix2::identity(), nalgebra::Matrix2::zeros());
            (0..nperseg)
                .map(|k| {
                    let rk = if k == 0 {
                        (rec.c.transpose() * pm * rec.c)[(0, 0)] + rec.d * rec.d
                    } else {
                        (rec.c.transpose() * phik * pm * rec.c)[(0, 0)]
                            + (rec.c.transpose() * phik1 * rec.gamma)[(0, 0)] * rec.d
                    };
                    phik1 = phik;
                    phik = rec.phi * phik;
                    rk
                })
                .collect()
        }
    };
    let mut w = Welch::new(WelchConfig::half_overlap(nperseg)).unwrap();
    let fs = 1.0 / t;
    let (ef, ee) = (w.expected(&r, fs).unwrap(), w.expected(&exact, fs).unwrap());
    let band = 3..=nperseg / 4;
    let n = band.clone().count() as f64;
    (band.map(|j| ef[j] / ee[j]).sum::<f64>() / n).ln()
}

/// Conformance at L = 150 m, V = 60 m/s, T = 0.1 s (V T/L = 0.04; OLOOP2 intensity),
/// 32 × 120 s at 10 Hz, judged as exact samples of the Dryden process. The oracle is
/// each form's own spectrum ([`predicted_log_bias`]): on every form and axis the
/// measured log-bias must lie within 5 SE of its prediction (a t statistic with 31
/// degrees of freedom: P(|t| > 5) = 2e-5 per check, 2.4e-4 for the 12). A verdict is
/// asserted only where the prediction decides it with high power: FAIL where |μ| exceeds
/// the log-bias limit max(3.26 SE, 0.03) by more than 5 SE (the 1797 v, w: +0.3, 4/3 of
/// Dryden's power at high frequency from a first-order spectrum; Tustin: −0.2, the
/// bilinear map's zero at the Nyquist frequency where the sampled process has its aliased
/// power), PASS for the exact discrete filter (μ = 0; the verdict's own false-fail rate,
/// docs/design/test-statistics.md). The 1797 u (= forward Euler u) and forward Euler
/// v, w predict +0.040 and +0.057, within 2 SE of the limit (0.036): their verdicts depend on the seed
/// (docs/results.md shows both outcomes), so they are not asserted. Measured (seed 2102,
/// 32 runs, SE 0.011): every z within ±2.3 (predictions: +0.040 for the 1797 u =
/// forward Euler u, +0.057 forward Euler v, w, +0.340 1797 v, w, −0.212 Tustin). The
/// prediction uses the engine's [`Recursion`] (checked against the published equations
/// by the pathwise tests above); what this test checks is the simulation and the
/// analysis around it. Defects tried: the Tustin feedthrough d·η_k dropped from the
/// engine's sample (src/sim/turb) — Tustin u z = 16.3: FAIL; the 1797 prediction taken
/// from the forward-Euler recursion (v, w: the wrong theory) — z = 27: FAIL.
#[test]
fn theory_val_generators_conformance_at_oloop2_length() {
    let cells = r#"
[[cells]]
turbulence = { sigma_u = 1.0, sigma_v = 1.0, sigma_w = 1.0, length_u = 150.0, length_v = 150.0, length_w = 150.0, filter = ["discrete", "hdbk-1797-discrete", "forward-euler", "jsbsim-tustin"], noise_dt = 0.1 }
"#;
    let v = verdicts(&campaign(cells, 32), "oloop2");
    let forms = [
        None,
        Some(Form::Hdbk1797),
        Some(Form::ForwardEuler),
        Some(Form::JsbsimTustin),
    ];
    let mut decided = 0;
    for (ci, form) in forms.iter().enumerate() {
        for a in 0..3 {
            let j = v[ci][a];
            let mu = predicted_log_bias(*form, a, 60.0, 0.1, 256);
            let z = (j.lb - mu) / j.se;
            eprintln!(
                "{form:?} {}: log-bias {:+.4} predicted {mu:+.4}, z {z:+.2}",
                GUSTS[a], j.lb
            );
            assert!(z.abs() < 5.0, "{form:?} {}: z = {z:.2}", GUSTS[a]);
            let limit = (3.26 * j.se).max(0.03);
            if form.is_none() {
                assert!(mu.abs() < 1e-12, "exact prediction {mu:e}");
                assert!(j.pass, "discrete {}: {j:?}", GUSTS[a]);
                decided += 1;
            } else if mu.abs() > limit + 5.0 * j.se {
                assert!(!j.pass, "{form:?} {}: predicted FAIL, {j:?}", GUSTS[a]);
                decided += 1;
            }
        }
    }
    // discrete 3, 1797 v, w, Tustin 3.
    assert_eq!(decided, 8, "verdicts decided by the theory");
}

/// Forward Euler breaks at large V T/L and approaches the exact form as T → 0: at a
/// short length L = 15 m (V = 60 m/s) it fails on every axis at T = 0.1 s
/// (V T/L = 0.4) and passes at T = 0.005 s (0.02), where the exact discrete filter
/// passes at both.
#[test]
fn theory_val_forward_euler_breaks_at_large_vt_over_l() {
    let cells = r#"
[[cells]]
turbulence = { sigma_u = 1.0, sigma_v = 1.0, sigma_w = 1.0, length_u = 15.0, length_v = 15.0, length_w = 15.0, filter = ["forward-euler", "discrete"], noise_dt = [0.1, 0.005] }
"#;
    let v = verdicts(&campaign(cells, 16), "fe");
    eprintln!("{v:?}");
    // Cell order: filter outer, noise_dt inner.
    assert!(
        v[0].iter().all(|x| !x.pass),
        "forward Euler at 0.1 s {:?}",
        v[0]
    );
    assert!(
        v[1].iter().all(|x| x.pass),
        "forward Euler at 0.005 s {:?}",
        v[1]
    );
    assert!(
        v[2].iter().all(|x| x.pass) && v[3].iter().all(|x| x.pass),
        "discrete {:?}",
        &v[2..]
    );
}

/// Bad settings are one-line errors: per-step noise with a form, a form with von
/// Kármán, an unstable recursion.
#[test]
fn cli_generators_refuse_what_they_cannot_do() {
    let bad = |t: TurbulenceSpec, want: &str| {
        let e = RunSpec {
            turbulence: Some(t),
            ..RunSpec::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains(want) && !e.contains('\n'), "{e}");
    };
    let base = TurbulenceSpec {
        filter: FilterVariant::Hdbk1797Discrete,
        ..TurbulenceSpec::oloop2()
    };
    bad(
        TurbulenceSpec {
            noise: beaver_mc::sim::NoiseMode::PerStep,
            start: beaver_mc::sim::FilterStart::Zero,
            ..base.clone()
        },
        "needs noise 'held'",
    );
    bad(
        TurbulenceSpec {
            spectrum: beaver_mc::turbulence::Spectrum::VonKarman,
            ..base.clone()
        },
        "no von Kármán counterpart",
    );
    bad(
        TurbulenceSpec {
            noise_dt_s: 4.0,
            ..base.clone()
        },
        "unstable",
    );
    bad(
        TurbulenceSpec {
            filter: FilterVariant::JsbsimTustin,
            noise_dt_s: 10.0,
            params: beaver_mc::turbulence::DrydenParams::new(
                [1.0; 3],
                [100.0; 3],
                Default::default(),
            )
            .unwrap(),
            ..base
        },
        "Nyquist",
    );
}
