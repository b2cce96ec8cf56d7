//! Issue 19: fixed states, saved initial conditions, Bode plots and the linear model
//! (OLOOP1-L), each against an independent reference.

use beaver_mc::fixed::FixedStates;
use beaver_mc::integrate::{Method, Settings};
use beaver_mc::linearize::{linearize, LinearModel, LAT_STATES, LONG_STATES};
use beaver_mc::model::{Beaver, Vec12, STATE_NAMES};
use beaver_mc::sim::{
    simulate, Control, ControlInput, DiscreteGust, ModelKind, RunOutput, RunSpec, Shape, Status,
};
use beaver_mc::trim::{trim, TrimPoint, TrimSpec};
use beaver_mc::turbulence::Axis;
use nalgebra::{Complex, DMatrix, DVector};

fn trimmed() -> (Beaver, TrimPoint) {
    let m = Beaver::fdc();
    let t = trim(&m, &TrimSpec::default()).unwrap();
    (m, t)
}

fn states(out: &RunOutput, k: usize) -> Vec12 {
    Vec12::from_fn(|i, _| out.channel(STATE_NAMES[i]).unwrap()[k])
}

fn elevator_block(a: f64) -> ControlInput {
    ControlInput {
        control: Control::Elevator,
        shape: Shape::Block,
        amplitude: a,
        start_s: 1.0,
        duration_s: 1.0,
    }
}

/// Classical RK4 on ẋ = f(x, u(t)) with the `fixed` derivatives zeroed, written here
/// independently of the crate's solver; u is the trim plus the block input, constant over
/// each step (the block's edges fall on steps), evaluated at the step's midpoint.
fn rk4_zeroed(
    m: &Beaver,
    tp: &TrimPoint,
    inp: &[ControlInput],
    fixed: &[usize],
    h: f64,
    n: usize,
) -> Vec<Vec12> {
    let f = |x: &Vec12, u: &Vec12| {
        let mut d = m.derivatives(x, u);
        for &i in fixed {
            d[i] = 0.0;
        }
        d
    };
    let mut x = tp.x.to_vector();
    let mut out = vec![x];
    for k in 0..n {
        let mut u = tp.u.to_vector();
        for i in inp {
            u[i.control.index()] += i.value((k as f64 + 0.5) * h);
        }
        let k1 = f(&x, &u);
        let k2 = f(&(x + k1 * (h / 2.0)), &u);
        let k3 = f(&(x + k2 * (h / 2.0)), &u);
        let k4 = f(&(x + k3 * h), &u);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        out.push(x);
    }
    out
}

/// Fixed states: a run with β, p, r, φ, ψ, ye fixed equals an independent RK4
/// integration of the model with those derivatives zeroed (to 1e-10 of each state's
/// excursion; elevator and aileron blocks), and differs from one that leaves ṗ in (the
/// check can fail).
#[test]
fn oracle_val_fixed_states_equal_zeroed_derivative_integration() {
    let (m, tp) = trimmed();
    let aileron = ControlInput {
        control: Control::Aileron,
        ..elevator_block(0.05)
    };
    let inp = [elevator_block(-0.02), aileron];
    let fixed = FixedStates::LONGITUDINAL_ONLY;
    let spec = RunSpec {
        duration_s: 4.0,
        output_rate_hz: 100.0,
        integrator: Settings::fixed(Method::Rk4, 0.01),
        turbulence: None,
        inputs: inp.to_vec(),
        fix_states: fixed,
        ..RunSpec::default()
    };
    let out = simulate(&spec).unwrap();
    assert_eq!(out.status, Status::Completed);
    let reference = rk4_zeroed(&m, &tp, &inp, &fixed.indices(), 0.01, 400);
    // A plausible defect: one of the fixed derivatives (ṗ) left in.
    let wrong = rk4_zeroed(&m, &tp, &inp, &[2, 5, 6, 8, 10], 0.01, 400);
    let dev = |r: &[Vec12]| {
        (0..12)
            .map(|i| {
                let span = r
                    .iter()
                    .map(|x| (x[i] - r[0][i]).abs())
                    .fold(1e-3, f64::max);
                (0..=400)
                    .map(|k| (states(&out, k)[i] - r[k][i]).abs() / span)
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
    };
    let (ok, bad) = (dev(&reference), dev(&wrong));
    eprintln!("fixed-state run vs zeroed RK4: {ok:.3e} (defect p free: {bad:.3e})");
    assert!(ok < 1e-10, "{ok}");
    assert!(bad > 1e-6, "the defect is not seen: {bad}");
}

/// The longitudinal-only example keeps β, p, r, φ, ψ, ye exactly at their trim values,
/// through OLOOP2 turbulence (lateral gusts included) and an aileron input.
#[test]
fn oracle_val_longitudinal_only_keeps_fixed_states_exactly_constant() {
    let (_, tp) = trimmed();
    let spec = RunSpec {
        duration_s: 5.0,
        inputs: vec![ControlInput {
            control: Control::Aileron,
            ..elevator_block(0.05)
        }],
        fix_states: FixedStates::LONGITUDINAL_ONLY,
        ..RunSpec::default()
    };
    let out = simulate(&spec).unwrap();
    assert_eq!(out.status, Status::Completed);
    let x0 = tp.x.to_vector();
    for i in FixedStates::LONGITUDINAL_ONLY.indices() {
        let c = out.channel(STATE_NAMES[i]).unwrap();
        // Equal as numbers (a trim's −0.0 becomes +0.0 after the first step, x + h·0).
        let moved = c.iter().find(|&&v| v != x0[i]);
        assert!(
            moved.is_none(),
            "{} moved: {moved:?} vs {}",
            STATE_NAMES[i],
            x0[i]
        );
    }
    let q = out.channel("q_radps").unwrap();
    assert!(q.iter().any(|v| v.abs() > 1e-4), "the free states do move");
    assert!(out.channel("vg_mps").unwrap().iter().any(|v| v.abs() > 0.1));
}

// ---------------------------------------------------------------- Bode

/// G(jω) = adj(jωI − A) b(ω) / det(jωI − A) by the Faddeev–LeVerrier recursion
/// (characteristic polynomial and adjugate), independent of the LU solve in `bode`.
fn faddeev_leverrier(a: &DMatrix<f64>, b: &DVector<Complex<f64>>, w: f64) -> DVector<Complex<f64>> {
    let n = a.nrows();
    let mut mk = DMatrix::<f64>::identity(n, n);
    let mut ms = vec![mk.clone()];
    let mut c = vec![1.0]; // c[k]: coefficient of s^(n−k)
    for k in 1..=n {
        let am = a * &mk;
        let ck = -am.trace() / k as f64;
        c.push(ck);
        mk = am + DMatrix::identity(n, n) * ck;
        if k < n {
            ms.push(mk.clone());
        }
    }
    let s = Complex::new(0.0, w);
    let det: Complex<f64> = c
        .iter()
        .enumerate()
        .map(|(k, ck)| s.powu((n - k) as u32) * ck)
        .sum();
    let mut adj = DMatrix::<Complex<f64>>::zeros(n, n);
    for (k, m) in ms.iter().enumerate() {
        adj += m.map(|x| Complex::new(x, 0.0)) * s.powu((n - 1 - k) as u32);
    }
    adj * b / det
}

/// Largest deviation of the Bode result from the reference G (dB and degrees, the
/// phase compared modulo 360°).
fn bode_dev(b: &beaver_mc::bode::Bode, g: &dyn Fn(usize, f64) -> Complex<f64>) -> (f64, f64) {
    let (mut db, mut deg) = (0.0f64, 0.0f64);
    for (o, (_, _, r)) in b.outputs.iter().enumerate() {
        for (k, &w) in b.frequency_radps.iter().enumerate() {
            let z = g(o, w);
            db = db.max((r.magnitude_db[k] - 20.0 * z.norm().log10()).abs());
            let d = (r.phase_deg[k] - z.arg().to_degrees()).rem_euclid(360.0);
            deg = deg.max(d.min(360.0 - d));
        }
    }
    (db, deg)
}

fn request(input: &str, model: beaver_mc::bode::BodeModel) -> beaver_mc::bode::BodeRequest {
    beaver_mc::bode::BodeRequest::new(input)
        .model(model)
        .frequencies(0.01, 100.0, 120)
}

/// Bode of δe → V, α, q, θ (lon) and of the w gust (lon) and δr → β, p, r, φ (lat)
/// against the Faddeev–LeVerrier transfer function: 1e-8 dB and 1e-7°. The same check
/// against a model with A negated or B scaled by 1.01 fails (the oracle discriminates).
#[test]
fn theory_val_bode_matches_faddeev_leverrier_transfer_function() {
    use beaver_mc::bode::{bode, BodeModel};
    let (m, tp) = trimmed();
    let lin = linearize(&m, &tp.x.to_vector(), &tp.u.to_vector());
    let cases: [(&str, BodeModel, &[usize], usize, usize); 3] = [
        ("elevator", BodeModel::Lon, &LONG_STATES, 0, usize::MAX),
        ("wg", BodeModel::Lon, &LONG_STATES, 8, 11),
        ("rudder", BodeModel::Lat, &LAT_STATES, 2, usize::MAX),
    ];
    for (input, model, st, j, jd) in cases {
        let b = bode(&lin, &request(input, model)).unwrap();
        assert_eq!(b.outputs.len(), 4);
        let a = lin.a_block(st);
        let reference = |a: &DMatrix<f64>, scale: f64| {
            let a = a.clone();
            move |o: usize, w: f64| {
                let bv = DVector::from_fn(4, |i, _| {
                    let bd = if jd == usize::MAX {
                        0.0
                    } else {
                        lin.b[(st[i], jd)]
                    };
                    Complex::new(lin.b[(st[i], j)], w * bd) * scale
                });
                faddeev_leverrier(&a, &bv, w)[o]
            }
        };
        let (db, deg) = bode_dev(&b, &reference(&a, 1.0));
        eprintln!("bode {input}: {db:.2e} dB, {deg:.2e} deg");
        assert!(db < 1e-8 && deg < 1e-7, "{input}: {db} dB {deg} deg");
        let (db_neg, deg_neg) = bode_dev(&b, &reference(&(-&a), 1.0));
        let (db_sc, _) = bode_dev(&b, &reference(&a, 1.01));
        assert!(db_neg > 1e-3 || deg_neg > 1e-2, "negated A not seen");
        assert!(db_sc > 0.08, "B x 1.01 not seen: {db_sc}");
        // Unwrapped: neighbours within 180°.
        for (_, _, r) in &b.outputs {
            assert!(r.phase_deg.windows(2).all(|p| (p[1] - p[0]).abs() < 180.0));
        }
    }
}

/// Outputs of C and D (issue 19): `nz` of the lon model against C·G + D·b with G by
/// Faddeev–LeVerrier (1e-8 dB), and the kinematic identity of the full model — the
/// output ḣ is the derivative of the state H, so G_ḣ(jω) = jω·G_H(jω) for every input
/// (1e-9 relative). Defects tried: D dropped (nz to δe is off by 26 dB: δe acts on
/// nz directly), C indexed by block row instead of state (0.22 dB): both fail.
#[test]
fn theory_val_bode_outputs_of_c_and_d() {
    use beaver_mc::bode::{bode, BodeModel};
    let (m, tp) = trimmed();
    let lin = linearize(&m, &tp.x.to_vector(), &tp.u.to_vector());
    let nz = beaver_mc::linearize::OUTPUT_NAMES
        .iter()
        .position(|n| *n == "nz_g")
        .unwrap();
    for (input, j, jd) in [("elevator", 0usize, usize::MAX), ("wg", 8, 11)] {
        let mut rq = request(input, BodeModel::Lon);
        rq.outputs = vec!["nz".into()];
        let b = bode(&lin, &rq).unwrap();
        assert_eq!(b.outputs[0].0, "nz");
        assert_eq!(b.outputs[0].1, "g");
        let a = lin.a_block(&LONG_STATES);
        let col = |k: usize, w: f64| {
            let d = if jd == usize::MAX {
                0.0
            } else {
                lin.d[(nz, jd)]
            };
            Complex::new(lin.d[(nz, k)], w * d)
        };
        let reference = |_: usize, w: f64| {
            let bv = DVector::from_fn(4, |i, _| {
                let bd = if jd == usize::MAX {
                    0.0
                } else {
                    lin.b[(LONG_STATES[i], jd)]
                };
                Complex::new(lin.b[(LONG_STATES[i], j)], w * bd)
            });
            let g = faddeev_leverrier(&a, &bv, w);
            (0..4)
                .map(|i| g[i] * lin.c[(nz, LONG_STATES[i])])
                .sum::<Complex<f64>>()
                + col(j, w)
        };
        let (db, deg) = bode_dev(&b, &reference);
        eprintln!("bode {input} -> nz: {db:.2e} dB, {deg:.2e} deg");
        assert!(db < 1e-8 && deg < 1e-7, "{input}: {db} dB {deg} deg");
    }
    for input in ["elevator", "wg", "ug", "rpm"] {
        let mut rq = request(input, BodeModel::Full);
        rq.outputs = vec!["H".into(), "hdot".into()];
        let b = bode(&lin, &rq).unwrap();
        let worst = b
            .frequency_radps
            .iter()
            .enumerate()
            .map(|(k, &w)| {
                let (h, hd) = (b.complex[0][k], b.complex[1][k]);
                let want = Complex::new(0.0, w) * h;
                (hd - want).norm() / want.norm()
            })
            .fold(0.0, f64::max);
        eprintln!("bode {input}: hdot vs jw H {worst:.2e}");
        assert!(worst < 1e-9, "{input}: {worst}");
    }
    let mut rq = request("elevator", BodeModel::Lon);
    rq.outputs = vec!["nzz".into()];
    let e = bode(&lin, &rq).unwrap_err().to_string();
    assert!(
        e.contains("unknown output 'nzz'") && e.contains("nz"),
        "{e}"
    );
}

/// `bode --json` has exactly the contract keys; the SVG and PNG are written; bad
/// requests are one-line errors with status 2.
#[test]
fn cli_bode_json_contract_and_errors() {
    use super::cli::beaver;
    let (code, out, err) = beaver(&["bode", "--input", "elevator", "--points", "7", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(keys, ["frequency_radps", "input", "model", "outputs"]);
    assert_eq!(
        (v["input"].as_str(), v["model"].as_str()),
        (Some("elevator"), Some("lon"))
    );
    assert_eq!(v["frequency_radps"].as_array().unwrap().len(), 7);
    for o in ["V", "alpha", "q", "theta"] {
        assert_eq!(v["outputs"][o]["magnitude_db"].as_array().unwrap().len(), 7);
        assert_eq!(v["outputs"][o]["phase_deg"].as_array().unwrap().len(), 7);
    }
    let dir = std::env::temp_dir().join(format!("beaver-bode-{}", std::process::id()));
    for ext in ["svg", "png"] {
        let p = dir.join(format!("b.{ext}"));
        let (code, _, err) = beaver(&["bode", "--input", "wg", "--out", p.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        assert!(std::fs::metadata(&p).unwrap().len() > 1000);
    }
    let svg = std::fs::read_to_string(dir.join("b.svg")).unwrap();
    assert!(svg.contains("rad/s") && svg.contains("dB of (m/s)/(m/s)"));
    let _ = std::fs::remove_dir_all(&dir);
    for args in [
        vec!["bode", "--input", "nose"],
        vec!["bode", "--input", "elevator", "--outputs", "beta"],
        vec!["bode", "--input", "elevator", "--model", "side"],
        vec!["bode", "--input", "elevator", "--from", "10", "--to", "1"],
        vec![
            "bode",
            "--input",
            "elevator",
            "--fix",
            "q",
            "--outputs",
            "q",
        ],
        vec!["bode", "--input", "elevator", "--out", "x.pdf"],
    ] {
        let (code, out, err) = beaver(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            out.is_empty() && err.starts_with("error: ") && err.lines().count() == 1,
            "{args:?}: {err}"
        );
    }
}

// ------------------------------------------------------- linear model runs

/// The augmented system of a forcing: its matrix, initial state, start and end time.
type Forcing = (DMatrix<f64>, DVector<f64>, f64, f64);

/// Δx(t) of the linear model from Δx(0) = 0, exactly, by matrix exponentials of the
/// system augmented with the input's generator: a block (constant) input on [t0, t1],
/// or a 1 − cos gust on [t0, t0 + T] generated by e = [1, cos ωτ, sin ωτ].
fn exact_linear(
    lin: &LinearModel,
    forcing: &dyn Fn(&DMatrix<f64>) -> Forcing,
    t: f64,
) -> DVector<f64> {
    let a = DMatrix::from_fn(12, 12, |i, j| lin.a[(i, j)]);
    let (m_aug, z0, t0, t1) = forcing(&a);
    if t <= t0 {
        return DVector::zeros(12);
    }
    let za = (m_aug.clone() * (t.min(t1) - t0)).exp() * &z0;
    let x1 = za.rows(0, 12).into_owned();
    if t <= t1 {
        return x1;
    }
    (a * (t - t1)).exp() * x1
}

fn linear_run(inputs: Vec<ControlInput>, gusts: Vec<DiscreteGust>) -> RunOutput {
    let spec = RunSpec {
        duration_s: 6.0,
        output_rate_hz: 20.0,
        integrator: Settings {
            rtol: 1e-11,
            atol: 1e-11,
            max_step: 0.05,
            ..Settings::default()
        },
        turbulence: None,
        inputs,
        gusts,
        model: ModelKind::Linear,
        ..RunSpec::default()
    };
    let out = simulate(&spec).unwrap();
    assert_eq!(out.status, Status::Completed, "{}", out.message);
    out
}

/// Largest |run − exact| over time per state, relative to the state's largest |Δ|.
fn linear_dev(out: &RunOutput, lin: &LinearModel, exact: &dyn Fn(f64) -> DVector<f64>) -> f64 {
    let t = out.channel("time_s").unwrap();
    let x0 = lin.x0;
    let ex: Vec<DVector<f64>> = t.iter().map(|&t| exact(t)).collect();
    (0..12)
        .map(|i| {
            // States that hardly move are compared absolutely (at 1e-6 · 1e-6).
            let span = ex.iter().map(|d| d[i].abs()).fold(1e-6, f64::max);
            (0..t.len())
                .map(|k| (states(out, k)[i] - x0[i] - ex[k][i]).abs() / span)
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

/// A linear run (all 12 states and inputs) equals the matrix-exponential solution for an
/// elevator block and for a 1 − cos w gust (to 1e-6 of each state's excursion, nz too),
/// and an exponential solution that drops the gust-rate inputs (ẇw) or flips B's sign
/// does not (the check can fail).
#[test]
fn theory_val_linear_run_matches_matrix_exponential() {
    let (m, tp) = trimmed();
    let lin = linearize(&m, &tp.x.to_vector(), &tp.u.to_vector());
    // Elevator block −0.02 rad on [1, 2] s.
    let out = linear_run(vec![elevator_block(-0.02)], vec![]);
    let block = |scale: f64| {
        let lin = &lin;
        move |a: &DMatrix<f64>| {
            let mut m = DMatrix::zeros(13, 13);
            m.view_mut((0, 0), (12, 12)).copy_from(a);
            for i in 0..12 {
                m[(i, 12)] = scale * lin.b[(i, 0)] * -0.02;
            }
            let mut z0 = DVector::zeros(13);
            z0[12] = 1.0;
            (m, z0, 1.0, 2.0)
        }
    };
    let ok = linear_dev(&out, &lin, &|t| exact_linear(&lin, &block(1.0), t));
    let bad = linear_dev(&out, &lin, &|t| exact_linear(&lin, &block(-1.0), t));
    eprintln!("linear elevator block vs expm: {ok:.3e} (sign-flipped B: {bad:.3e})");
    assert!(ok < 1e-6 && bad > 0.5, "{ok} {bad}");
    // 1 − cos gust, w axis, 2 m/s over [1, 3] s.
    let gust = DiscreteGust {
        axis: Axis::W,
        amplitude_mps: 2.0,
        start_s: 1.0,
        duration_s: 2.0,
    };
    let out = linear_run(vec![], vec![gust]);
    let om = std::f64::consts::TAU / 2.0;
    let cosine = |with_rate: bool| {
        let lin = &lin;
        move |a: &DMatrix<f64>| {
            let mut m = DMatrix::zeros(15, 15);
            m.view_mut((0, 0), (12, 12)).copy_from(a);
            for i in 0..12 {
                // ww = (A/2)(e0 − e1), ẇw = (A/2) ω e2.
                m[(i, 12)] = lin.b[(i, 8)];
                m[(i, 13)] = -lin.b[(i, 8)];
                m[(i, 14)] = if with_rate { lin.b[(i, 11)] * om } else { 0.0 };
            }
            m[(13, 14)] = -om;
            m[(14, 13)] = om;
            let z0 = DVector::from_fn(15, |i, _| if i == 12 || i == 13 { 1.0 } else { 0.0 });
            (m, z0, 1.0, 3.0)
        }
    };
    let ok = linear_dev(&out, &lin, &|t| exact_linear(&lin, &cosine(true), t));
    let bad = linear_dev(&out, &lin, &|t| exact_linear(&lin, &cosine(false), t));
    eprintln!("linear 1-cos gust vs expm: {ok:.3e} (without the gust-rate input: {bad:.3e})");
    assert!(ok < 1e-6 && bad > 1e-3, "{ok} {bad}");
    // nz through C and D: y0 + C Δx + D Δu at the output times.
    let t = out.channel("time_s").unwrap();
    let nz = out.channel("nz_g").unwrap();
    let y0 = m.recorded_outputs(&lin.x0, &lin.u0)[2];
    let mut nz_dev = 0.0f64;
    for (k, &tk) in t.iter().enumerate() {
        let dx = exact_linear(&lin, &cosine(true), tk);
        let (w, wd) = gust.value(tk);
        let y = y0
            + (0..12).map(|j| lin.c[(3, j)] * dx[j]).sum::<f64>()
            + lin.d[(3, 8)] * w
            + lin.d[(3, 11)] * wd;
        nz_dev = nz_dev.max((nz[k] - y).abs());
    }
    assert!(nz_dev < 1e-6, "nz through C, D: {nz_dev}");
}

// ------------------------------------------------- saved initial conditions

/// `simulate --initial` with the unedited output of `trim --json` gives the default run
/// bit for bit (every channel); an edited q = 0.02 rad/s starts there; `--initial` with
/// a trim flag, a disagreeing edit and a missing file are one-line errors, status 2.
#[test]
fn regress_initial_unedited_trim_file_is_the_default_run_bit_for_bit() {
    use super::cli::beaver;
    use beaver_mc::dataset::parquet::{f64_column, read_parquet};
    let dir = std::env::temp_dir().join(format!("beaver-initial-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (code, trim_json, _) = beaver(&["trim", "--json"]);
    assert_eq!(code, 0);
    let ic = dir.join("trim.json");
    std::fs::write(&ic, &trim_json).unwrap();
    let p = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let run = |extra: &[&str], out: &str| {
        let mut a = vec!["simulate", "--duration", "3", "--out"];
        let o = p(out);
        a.push(&o);
        a.extend_from_slice(extra);
        let (code, _, err) = beaver(&a);
        assert_eq!(code, 0, "{err}");
        read_parquet(&dir.join(out)).unwrap().0
    };
    let a = run(&[], "a.parquet");
    let ics = p("trim.json");
    let b = run(&["--initial", &ics], "b.parquet");
    for ch in beaver_mc::sim::written_channels(false) {
        let (x, y) = (f64_column(&a, ch).unwrap(), f64_column(&b, ch).unwrap());
        assert!(
            x.iter().zip(&y).all(|(u, v)| u.to_bits() == v.to_bits()),
            "{ch} differs"
        );
    }
    let mut v: serde_json::Value = serde_json::from_str(&trim_json).unwrap();
    v["q"] = 0.02.into();
    std::fs::write(dir.join("bad.json"), v.to_string()).unwrap();
    v["x"][4] = 0.02.into();
    std::fs::write(dir.join("q.json"), v.to_string()).unwrap();
    let qs = p("q.json");
    let c = run(&["--initial", &qs], "c.parquet");
    let q = f64_column(&c, "q_radps").unwrap();
    assert_eq!(q[0], 0.02);
    assert_ne!(q[1], 0.02);
    let (bads, missing) = (p("bad.json"), p("none.json"));
    for args in [
        vec!["simulate", "--initial", &ics, "--speed", "40"],
        vec!["simulate", "--initial", &bads],
        vec!["simulate", "--initial", &missing],
        vec!["simulate", "--initial", &ics, "--model", "linear"],
        vec!["simulate", "--fix", "beta,nose"],
        vec!["simulate", "--model", "affine"],
        vec!["linearize", "--fix", "p,,q"],
    ] {
        let (code, _, err) = beaver(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.starts_with("error: ") && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `linearize --fix`: the fixed rows and columns are gone from A, the modes are those of
/// the remaining blocks (longitudinal-only: short period and phugoid, no lateral modes).
#[test]
fn cli_linearize_fix_removes_rows_and_columns() {
    use super::cli::beaver;
    let (code, out, err) = beaver(&["linearize", "--fix", "beta,p,r,phi,psi,ye", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["A"].as_array().unwrap().len(), 6);
    assert_eq!(v["B"].as_array().unwrap()[0].as_array().unwrap().len(), 12);
    assert_eq!(v["C"].as_array().unwrap()[0].as_array().unwrap().len(), 6);
    let names: Vec<&str> = v["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["short_period", "phugoid"]);
    let (_, full, _) = beaver(&["linearize", "--json"]);
    let f: serde_json::Value = serde_json::from_str(&full).unwrap();
    // A's entry (alpha, q) is the same number in both.
    assert_eq!(v["A"][1][2], f["A"][1][4]);
}

// ------------------------------------------------------------- campaigns

fn str_column(b: &[arrow_array::RecordBatch], name: &str) -> Vec<String> {
    use arrow_array::Array;
    b.iter()
        .flat_map(|rb| {
            let c = rb
                .column_by_name(name)
                .unwrap_or_else(|| panic!("no column {name}"));
            let s = c
                .as_any()
                .downcast_ref::<arrow_array::StringArray>()
                .unwrap();
            (0..s.len())
                .map(|i| s.value(i).to_string())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// `model = ["nonlinear", "linear"]` × `fix_states = ["", "beta,p,r,phi,psi,ye"]` on
/// common random numbers: four cells, the runs/ columns `model` and `fix_states`, the
/// same gusts in every cell of a replicate, fixed states constant (zero variance), and
/// each run equal to its `simulate` alone; a campaign without the keys has neither column.
#[test]
fn campaign_model_and_fix_states_axes() {
    use beaver_mc::campaign::Campaign;
    use beaver_mc::dataset::parquet::{f64_column, read_parquet};
    let spec = r#"
        [campaign]
        name = "lin"
        replicates = 2
        duration = 4.0
        [campaign.psd]
        nperseg = 64
        [operating_point]
        model = ["nonlinear", "linear"]
        fix_states = ["", "beta,p,r,phi,psi,ye"]
        [integrator]
        method = "rk4"
        step = 0.01
    "#;
    let c = Campaign::parse(spec, "lin.toml").unwrap();
    assert_eq!(c.cells.len(), 4);
    let dir = std::env::temp_dir().join(format!("beaver-lin-campaign-{}", std::process::id()));
    let s = super::common::run_fresh(&c, &dir);
    assert_eq!(s.failed(), 0);
    let (runs, _) = read_parquet(&dir.join("runs/part-000000.parquet")).unwrap();
    let model = str_column(&runs, "model");
    let fix = str_column(&runs, "fix_states");
    // The model varies fastest (it comes after fix_states in the expansion order).
    assert_eq!(model[..4], ["nonlinear", "linear", "nonlinear", "linear"]);
    let lon = "beta,p,r,psi,phi,ye";
    assert_eq!(fix[..4], ["", "", lon, lon]);
    let ug = f64_column(&runs, "ug_mps_var").unwrap();
    assert!(
        ug[..4].iter().all(|v| v.to_bits() == ug[0].to_bits()),
        "common random numbers"
    );
    let p_var = f64_column(&runs, "p_radps_var").unwrap();
    assert!(p_var[2] == 0.0 && p_var[3] == 0.0 && p_var[0] > 0.0 && p_var[1] > 0.0);
    let q_max = f64_column(&runs, "q_radps_max").unwrap();
    // Run 1: the linear cell without fixed states, made alone.
    let (_, _, run) = c.run(1);
    let alone = simulate(&run).unwrap();
    let m = alone
        .channel("q_radps")
        .unwrap()
        .iter()
        .copied()
        .fold(f64::MIN, f64::max);
    assert_eq!(m.to_bits(), q_max[1].to_bits(), "{m} vs {}", q_max[1]);
    let _ = std::fs::remove_dir_all(&dir);
    let plain = Campaign::parse(
        "[campaign]\nname = \"p\"\nreplicates = 1\nduration = 2.0\n[campaign.psd]\nnperseg = 64\n",
        "p.toml",
    )
    .unwrap();
    let s = super::common::run_fresh(&plain, &dir);
    assert_eq!(s.failed(), 0);
    let (runs, _) = read_parquet(&dir.join("runs/part-000000.parquet")).unwrap();
    assert!(runs[0].schema().field_with_name("model").is_err());
    assert!(runs[0].schema().field_with_name("fix_states").is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `initial = "trim.json"` (relative to the campaign file) runs exactly as the trimmed
/// default campaign (every runs/ statistic bit for bit); with a trim key or the linear
/// model it is refused naming the key.
#[test]
fn campaign_initial_key_equals_the_trimmed_campaign() {
    use beaver_mc::campaign::Campaign;
    use beaver_mc::dataset::parquet::{f64_column, read_parquet};
    let dir = std::env::temp_dir().join(format!("beaver-initial-campaign-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (code, trim_json, _) = super::cli::beaver(&["trim", "--json"]);
    assert_eq!(code, 0);
    std::fs::write(dir.join("trim.json"), trim_json).unwrap();
    let base = "[campaign]\nname = \"i\"\nreplicates = 2\nduration = 3.0\n[campaign.psd]\nnperseg = 64\n[integrator]\nmethod = \"rk4\"\nstep = 0.01\n";
    let with = format!("{base}[operating_point]\ninitial = \"trim.json\"\n");
    std::fs::write(dir.join("i.toml"), &with).unwrap();
    let ci = Campaign::load(&dir.join("i.toml")).unwrap();
    let ct = Campaign::parse(base, "t.toml").unwrap();
    let (a, b) = (dir.join("a"), dir.join("b"));
    assert_eq!(super::common::run_fresh(&ci, &a).failed(), 0);
    assert_eq!(super::common::run_fresh(&ct, &b).failed(), 0);
    let (ra, _) = read_parquet(&a.join("runs/part-000000.parquet")).unwrap();
    let (rb, _) = read_parquet(&b.join("runs/part-000000.parquet")).unwrap();
    for ch in beaver_mc::sim::written_channels(false).iter().skip(1) {
        for s in ["mean", "var", "min", "max"] {
            let col = format!("{ch}_{s}");
            let (x, y) = (
                f64_column(&ra, &col).unwrap(),
                f64_column(&rb, &col).unwrap(),
            );
            assert!(
                x.iter().zip(&y).all(|(u, v)| u.to_bits() == v.to_bits()),
                "{col}"
            );
        }
    }
    for (extra, key) in [
        ("speed = 40.0\n", "operating_point.speed"),
        ("model = \"linear\"\n", "operating_point.model"),
    ] {
        std::fs::write(dir.join("j.toml"), format!("{with}{extra}")).unwrap();
        let e = Campaign::load(&dir.join("j.toml")).unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
    std::fs::write(
        dir.join("j.toml"),
        format!("{base}[operating_point]\ninitial = \"none.json\"\n"),
    )
    .unwrap();
    let e = Campaign::load(&dir.join("j.toml")).unwrap_err().to_string();
    assert!(
        e.contains("operating_point.initial") && e.contains("cannot read"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// For a small elevator block (−0.002 rad) the linear run stays within 2 % of the
/// nonlinear run's excursion in V, α, q, θ and nz (column for column, totals), and the
/// difference grows with the amplitude (the linear model is a linearisation, not a copy
/// of the nonlinear one).
#[test]
fn theory_val_linear_run_near_nonlinear_for_small_inputs() {
    let run = |model: ModelKind, a: f64| {
        let spec = RunSpec {
            duration_s: 10.0,
            turbulence: None,
            inputs: vec![elevator_block(a)],
            model,
            ..RunSpec::default()
        };
        simulate(&spec).unwrap()
    };
    let rel = |a: f64| {
        let (nl, li) = (run(ModelKind::Nonlinear, a), run(ModelKind::Linear, a));
        ["V_mps", "alpha_rad", "q_radps", "theta_rad", "nz_g"]
            .iter()
            .map(|c| {
                let (x, y) = (nl.channel(c).unwrap(), li.channel(c).unwrap());
                let span = x.iter().map(|v| (v - x[0]).abs()).fold(0.0, f64::max);
                let d = x
                    .iter()
                    .zip(y)
                    .map(|(u, v)| (u - v).abs())
                    .fold(0.0, f64::max);
                d / span
            })
            .fold(0.0, f64::max)
    };
    let (small, large) = (rel(-0.002), rel(-0.05));
    eprintln!(
        "linear vs nonlinear: {small:.2e} of the excursion at 0.002 rad, {large:.2e} at 0.05 rad"
    );
    assert!(small < 0.02, "{small}");
    // The departure is second order: relative to the first-order excursion it grows in
    // proportion to the amplitude, so large/small = 0.05/0.002 = 25 but for the
    // third-order term (measured: 25.7, 3 %); asserted within 10 %.
    let ratio = large / small;
    assert!(
        (ratio / 25.0 - 1.0).abs() < 0.10,
        "{large} / {small} = {ratio}, not 25"
    );
}
