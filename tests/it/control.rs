//! Issue 34: closed-loop control laws, each against an independent reference — the
//! matrix exponential of the augmented closed loop, the loop transfer function made from
//! the open-loop plant and the controller's own transfer function, the unsaturated run —
//! and the refusals.

use super::cli::beaver;
use beaver_mc::bode::loops::loop_bode;
use beaver_mc::control::{ClosedLoop, ControllerSpec, Law};
use beaver_mc::integrate::{Method, Settings};
use beaver_mc::linearize::linearize;
use beaver_mc::model::{Beaver, STATE_NAMES};
use beaver_mc::sim::{simulate, ModelKind, RunOutput, RunSpec, Status};
use beaver_mc::trim::{trim, TrimPoint, TrimSpec};
use nalgebra::{Complex, DMatrix, DVector};

fn trimmed() -> (Beaver, TrimPoint) {
    let m = Beaver::fdc();
    let t = trim(&m, &TrimSpec::default()).unwrap();
    (m, t)
}

fn controller(text: &str) -> ControllerSpec {
    ControllerSpec::from_toml(text).unwrap()
}

/// Altitude hold (with both integrators) plus a washed-out yaw damper, a lagged
/// elevator; the altitude reference a 10 m block from 1 s to 6 s.
const AUTOPILOT: &str = r#"
[controller]
[[controller.loop]]
kind = "altitude-hold"
k_h = 0.004
k_i_h = 0.0002
k_theta = 1.5
k_q = 0.6
k_i_theta = 0.3
h_ref = { shape = "block", amplitude = 10.0, start_s = 1.0, duration_s = 5.0 }
[[controller.loop]]
kind = "yaw-damper"
k_r = 0.8
washout_s = 2.0
[controller.actuator.de_rad]
lag_s = 0.1
"#;

fn calm(controller: ControllerSpec, model: ModelKind, integrator: Settings, t: f64) -> RunSpec {
    RunSpec {
        duration_s: t,
        integrator,
        turbulence: None,
        model,
        controller: Some(controller),
        ..RunSpec::default()
    }
}

/// e^{M t} of the block [[A, b],[0, 0]]: the state and the response to a constant b.
fn step(a: &DMatrix<f64>, b: &DVector<f64>, x: &DVector<f64>, t: f64) -> DVector<f64> {
    let n = a.nrows();
    let mut m = DMatrix::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * t));
    m.view_mut((0, n), (n, 1)).copy_from(&(b * t));
    let e = m.exp();
    e.view((0, 0), (n, n)) * x + e.view((0, n), (n, 1)).column(0)
}

/// A closed-loop linear-model run (rk45 at rtol 1e-12) against the matrix exponential
/// of the augmented closed loop ξ̇ = A_cl ξ + B_r r, the reference a 10 m altitude
/// block: every aircraft and controller state within 1e-9 (scaled by the state's
/// largest excursion, at least 1) at every output time. Tried defects: the lag's rate
/// with its sign flipped in `Law::eval` (fails: 1e-1 errors), the D term left out of
/// `ClosedLoop::new`'s lag rows (fails), the reference evaluated without its block.
#[test]
fn theory_val_closed_loop_linear_run_matches_matrix_exponential() {
    let (m, tp) = trimmed();
    let c = controller(AUTOPILOT);
    let s = Settings {
        method: Method::Rk45,
        rtol: 1e-12,
        atol: 1e-12,
        ..Settings::default()
    };
    let spec = calm(c.clone(), ModelKind::Linear, s, 12.0);
    let out = simulate(&spec).unwrap();
    assert_eq!(out.status, Status::Completed, "{}", out.message);
    let (x0, u0) = (tp.x.to_vector(), tp.u.to_vector());
    let law = Law::new(&c, &x0.into()).unwrap();
    let lin = linearize(&m, &x0, &u0);
    let cl = ClosedLoop::new(&lin, &law);
    let n = 12 + law.n;
    let rec = out.control.as_ref().unwrap();
    let xc_col = |i: usize| {
        rec.names
            .iter()
            .position(|n| *n == format!("xc{}", i + 1))
            .unwrap()
    };
    let times = out.channel("time_s").unwrap();
    let mut xi = DVector::zeros(n);
    let mut t_prev = 0.0;
    let mut worst: f64 = 0.0;
    let actual = |k: usize| -> DVector<f64> {
        DVector::from_fn(n, |i, _| {
            if i < 12 {
                out.channel(STATE_NAMES[i]).unwrap()[k] - x0[i]
            } else {
                rec.channels[xc_col(i - 12)][k]
            }
        })
    };
    let scale: Vec<f64> = (0..n)
        .map(|i| {
            (0..times.len())
                .map(|k| actual(k)[i].abs())
                .fold(1.0, f64::max)
        })
        .collect();
    for (k, &t) in times.iter().enumerate() {
        // The reference is constant on each output interval (its edges, 1 s and 6 s,
        // are output times): r of the interval's start.
        let r = if (1.0..6.0).contains(&t_prev) {
            10.0
        } else {
            0.0
        };
        let b = cl.b_ref.column(0) * r;
        if k > 0 {
            xi = step(&cl.a, &b, &xi, t - t_prev);
        }
        let got = actual(k);
        for i in 0..n {
            if matches!(i, 9 | 10) {
                continue; // xe, ye of a linear run are not positions (sim::variant)
            }
            worst = worst.max((got[i] - xi[i]).abs() / scale[i]);
        }
        t_prev = t;
    }
    assert!(worst <= 1e-9, "largest scaled error {worst:e}");
    // The reference moved the aircraft: H rose by metres.
    assert!(scale[11] > 5.0, "H excursion {}", scale[11]);
}

/// The controller's own transfer function k(jω, G(jω)) of [`margins_against_independent`].
type LoopLaw<'a> = dyn Fn(Complex<f64>, &DVector<Complex<f64>>) -> Complex<f64> + 'a;

/// The margins of `law`'s loop broken at δe from `loop_bode` against an independent
/// computation: L(jω) = −lag(jω)·k(jω, G(jω)) from the open-loop plant's responses
/// G = (jωI − A)⁻¹ b_δe (all 12 states) and the loop's own transfer function `k`,
/// evaluated on a fine grid (200 000 points over 0.01–100 rad/s) with each crossover
/// bisected. Agreement 1e-6 (deg, dB, relative in ω): the two routes differ by rounding.
/// Returns the independent (phase margin, gain margin) when there are crossovers.
fn margins_against_independent(text: &str, tau: f64, k: &LoopLaw<'_>) -> (f64, Option<f64>) {
    let (m, tp) = trimmed();
    let (x0, u0) = (tp.x.to_vector(), tp.u.to_vector());
    let law = Law::new(&controller(text), &x0.into()).unwrap();
    let lin = linearize(&m, &x0, &u0);
    let b = loop_bode(&lin, &law, "de_rad", 0.01, 100.0, 50).unwrap();
    let a = DMatrix::from_fn(12, 12, |i, j| Complex::new(lin.a[(i, j)], 0.0));
    let bde = DVector::from_fn(12, |i, _| Complex::new(lin.b[(i, 0)], 0.0));
    let l = |w: f64| -> Complex<f64> {
        let jw = Complex::new(0.0, w);
        let mtx = DMatrix::from_fn(
            12,
            12,
            |i, j| if i == j { jw } else { Complex::new(0.0, 0.0) },
        ) - &a;
        let g = mtx.lu().solve(&bde).unwrap();
        -k(jw, &g) / (jw * tau + 1.0)
    };
    let n = 200_000;
    let lw = |i: usize| 0.01f64.ln() + (100f64.ln() - 0.01f64.ln()) * i as f64 / (n - 1) as f64;
    let bis = |f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64| {
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if (f(mid) < 0.0) == (f(lo) < 0.0) {
                lo = mid
            } else {
                hi = mid
            }
        }
        0.5 * (lo + hi)
    };
    let (mut gc, mut pc) = (vec![], vec![]);
    let mut prev = l(lw(0).exp());
    for i in 1..n {
        let cur = l(lw(i).exp());
        if (prev.norm() < 1.0) != (cur.norm() < 1.0) {
            gc.push(bis(&|x: f64| l(x.exp()).norm().ln(), lw(i - 1), lw(i)).exp());
        }
        if (prev.im < 0.0) != (cur.im < 0.0) && (prev.re < 0.0 || cur.re < 0.0) {
            let x = bis(&|x: f64| l(x.exp()).im, lw(i - 1), lw(i)).exp();
            if l(x).re < 0.0 {
                pc.push(x);
            }
        }
        prev = cur;
    }
    let wrap = |p: f64| if p > 180.0 { p - 360.0 } else { p };
    let (pm, wgc) = gc
        .iter()
        .map(|&w| (wrap(180.0 + l(w).arg().to_degrees()), w))
        .min_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
        .expect("a gain crossover");
    let mg = &b.margins;
    assert!(
        (mg.gain_crossover_radps.unwrap() / wgc - 1.0).abs() < 1e-6,
        "{mg:?} vs {wgc}"
    );
    assert!(
        (mg.phase_margin_deg.unwrap() - pm).abs() < 1e-6,
        "{mg:?} vs {pm}"
    );
    let best = pc
        .iter()
        .map(|&w| (-20.0 * l(w).norm().log10(), w))
        .min_by(|a, b| a.0.abs().total_cmp(&b.0.abs()));
    match best {
        None => assert_eq!((mg.gain_margin_db, mg.phase_crossover_radps), (None, None)),
        Some((gm, w)) => {
            assert!(
                (mg.phase_crossover_radps.unwrap() / w - 1.0).abs() < 1e-6,
                "{mg:?} vs {w}"
            );
            assert!(
                (mg.gain_margin_db.unwrap() - gm).abs() < 1e-6,
                "{mg:?} vs {gm}"
            );
        }
    }
    (pm, best.map(|b| b.0))
}

/// Gain and phase margins of a pitch loop (pitch hold with an integrator and a lagged
/// elevator: one gain crossover, no phase crossover — an infinite gain margin, which
/// both routes must agree on) and of the altitude hold around it (phase crossovers near
/// the phugoid) against the independent computation of
/// [`margins_against_independent`]. Tried defects: L = +T in `loop_response` (fails:
/// no gain crossover matches), the lag left out of the broken path (fails: crossover
/// frequencies differ by 10 %), margins' phase crossover taken without Re L < 0 (fails
/// on the altitude loop).
#[test]
fn independent_val_pitch_loop_margins() {
    let (kt, kq, ki, tau) = (1.2, 0.5, 0.25, 0.1);
    let pitch = format!(
        "[controller]\n[[controller.loop]]\nkind = \"pitch-hold\"\nk_theta = {kt}\nk_q = {kq}\nk_i_theta = {ki}\n[controller.actuator.de_rad]\nlag_s = {tau}\n"
    );
    let c = |v: f64| Complex::new(v, 0.0);
    // u = (kθ + ki/s) Δθ + kq Δq (e = −Δy, u = −kθ eθ − kq eq − ki ∫eθ).
    let (pm, gm) = margins_against_independent(&pitch, tau, &|jw, g| {
        (c(kt) + c(ki) / jw) * g[7] + g[4] * kq
    });
    assert!(
        pm > 20.0 && pm < 90.0 && gm.is_none(),
        "a sensible pitch loop: PM {pm}, GM {gm:?}"
    );
    let (kh, kih) = (0.004, 0.0002);
    let alt = format!(
        "[controller]\n[[controller.loop]]\nkind = \"altitude-hold\"\nk_h = {kh}\nk_i_h = {kih}\nk_theta = {kt}\nk_q = {kq}\nk_i_theta = {ki}\n[controller.actuator.de_rad]\nlag_s = {tau}\n"
    );
    // u = (kθ + ki/s)[(kh + kih/s) ΔH + Δθ] + kq Δq.
    let (_, gm) = margins_against_independent(&alt, tau, &|jw, g| {
        (c(kt) + c(ki) / jw) * ((c(kh) + c(kih) / jw) * g[11] + g[7]) + g[4] * kq
    });
    assert!(gm.is_some(), "the altitude loop has a phase crossover");
}

fn rate_limited(rate: Option<f64>, limits: &str) -> ControllerSpec {
    let rate = rate.map_or(String::new(), |r| format!("rate = {r:?}"));
    controller(&format!(
        r#"
[controller]
[[controller.loop]]
kind = "altitude-hold"
k_h = 0.004
k_theta = 1.5
k_q = 0.6
k_i_theta = 0.3
h_ref = {{ shape = "block", amplitude = 10.0, start_s = 1.0, duration_s = 10.0 }}
[controller.actuator.de_rad]
lag_s = 0.1
{rate}
{limits}
"#
    ))
}

/// Saturation: a rate limit that binds (0.01 rad/s on the elevator, a 10 m altitude
/// step) is recorded (saturated fraction > 0) and its run departs from the linear
/// prediction (the linear-model run of the same loop) far more than the unlimited
/// nonlinear run does; limits that never bind (1e3 rad/s, ±10 rad) give the unlimited
/// run bit for bit, with fraction 0. Tried defects: the rate clamp not applied
/// (fraction 0 yet 'departs' fails), the probe comparing |rate| ≥ limit (never-binding
/// fraction still 0: not caught) — and the clamp applied to the command instead of the
/// lag's rate (bit-for-bit part passes, binding part fails).
#[test]
fn saturation_is_recorded_and_never_binding_limits_are_bit_for_bit() {
    let s = Settings::fixed(Method::Rk4, 0.01);
    let run = |c: ControllerSpec, model| {
        let o = simulate(&calm(c, model, s, 20.0)).unwrap();
        assert_eq!(o.status, Status::Completed, "{}", o.message);
        o
    };
    let free = run(rate_limited(None, ""), ModelKind::Nonlinear);
    let loose = run(
        rate_limited(Some(1e3), "min = -10.0\nmax = 10.0"),
        ModelKind::Nonlinear,
    );
    let tight = run(rate_limited(Some(0.01), ""), ModelKind::Nonlinear);
    let linear = run(rate_limited(None, ""), ModelKind::Linear);
    for (a, b) in free.channels.iter().zip(&loose.channels) {
        assert_eq!(
            a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    assert_eq!(loose.control.as_ref().unwrap().saturated_fraction, 0.0);
    let frac = tight.control.as_ref().unwrap().saturated_fraction;
    assert!(frac > 0.05, "binding rate limit recorded: {frac}");
    let dev = |o: &RunOutput| {
        let (h, hl) = (o.channel("H_m").unwrap(), linear.channel("H_m").unwrap());
        h.iter()
            .zip(hl)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let (d_free, d_tight) = (dev(&free), dev(&tight));
    assert!(
        d_tight > 5.0 * d_free && d_tight > 1.0,
        "departure {d_tight} vs {d_free}"
    );
}

fn refused(name: &str, text: &str, extra: &[&str]) -> String {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("control_refusals");
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join(format!("{name}.toml"));
    std::fs::write(&f, text).unwrap();
    let out = dir.join(format!("{name}.parquet"));
    let _ = std::fs::remove_file(&out);
    let mut args = vec![
        "simulate",
        "--turbulence",
        "none",
        "--duration",
        "1",
        "--controller",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = beaver(&args);
    assert_eq!(code, 2, "{name}: exit 2, got {code}: {stdout} {stderr}");
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "{name}: one line: {stderr}"
    );
    assert!(!out.exists(), "{name}: nothing written");
    stderr
}

/// Refusals, each one line with exit 2 and nothing written: a loop unstable at the trim
/// (negative pitch gains; the line names the loop and the rightmost eigenvalue, which
/// the closed loop's own eigenvalues confirm), an unknown measured channel, an unknown
/// input, a controller of the wrong size, a rate limit without a lag. Tried defect: the
/// stability check skipped (the unstable run is made: exit 0/1, fails).
#[test]
fn refusals_are_one_line_with_exit_2() {
    let unstable =
        "[controller]\n[[controller.loop]]\nkind = \"pitch-hold\"\nk_theta = -3.0\nk_q = -1.0\n";
    let e = refused("unstable", unstable, &[]);
    assert!(
        e.contains("'pitch-hold'") && e.contains("unstable") && e.contains("rightmost eigenvalue"),
        "{e}"
    );
    let (m, tp) = trimmed();
    let (x0, u0) = (tp.x.to_vector(), tp.u.to_vector());
    let law = Law::new(&controller(unstable), &x0.into()).unwrap();
    let cl = ClosedLoop::new(&linearize(&m, &x0, &u0), &law);
    let r = cl.rightmost(&law);
    assert!(r.re > 0.1, "{r}");
    assert!(e.contains(&format!("{:.6}", r.re)), "{e} names {r}");
    let ss = |measured: &str, inputs: &str, b: &str| {
        format!("[controller]\n[[controller.loop]]\nkind = \"state-space\"\nmeasured = {measured}\ninputs = {inputs}\na = [[-1.0]]\nb = {b}\nc = [[0.1]]\nd = [[0.0]]\n")
    };
    let e = refused(
        "channel",
        &ss("[\"thta_rad\"]", "[\"de_rad\"]", "[[1.0]]"),
        &[],
    );
    assert!(
        e.contains("unknown measured channel 'thta_rad'") && e.contains("theta_rad"),
        "{e}"
    );
    let e = refused(
        "input",
        &ss("[\"theta_rad\"]", "[\"elevator\"]", "[[1.0]]"),
        &[],
    );
    assert!(e.contains("unknown input 'elevator'"), "{e}");
    let e = refused(
        "size",
        &ss("[\"theta_rad\"]", "[\"de_rad\"]", "[[1.0, 2.0]]"),
        &[],
    );
    assert!(e.contains("matrix b is 1x2, expected 1x1"), "{e}");
    let e = refused(
        "rate",
        "[controller]\n[[controller.loop]]\nkind = \"yaw-damper\"\nk_r = 0.5\n[controller.actuator.dr_rad]\nrate = 0.5\n",
        &[],
    );
    assert!(e.contains("actuator.dr_rad.rate"), "{e}");
}

/// Four closed-loop runs of one cell in SIMD lanes equal the same runs made one by one,
/// bit for bit — every channel, the controller's channels and the saturated fraction —
/// in moderate turbulence with the elevator's rate limit binding (so the clamps act
/// lane by lane), rk4 and euler; a fifth replicate is made alone. Tried defect: the
/// law's ẋc left out of the lanes' right-hand side (fails: the controller states stay
/// zero in lanes).
#[test]
fn closed_loop_lanes_equal_single_runs_bit_for_bit() {
    use beaver_mc::sim::batch::simulate_many_counted;
    use beaver_mc::sim::simulate_from;
    let (_, tp) = trimmed();
    let c = rate_limited(Some(0.05), "min = -0.3\nmax = 0.3");
    for method in [Method::Rk4, Method::Euler] {
        let base = RunSpec {
            duration_s: 10.0,
            integrator: Settings::fixed(method, 0.01),
            controller: Some(c.clone()),
            ..RunSpec::default()
        };
        let specs: Vec<RunSpec> = (0..5)
            .map(|r| RunSpec {
                replicate: r,
                ..base.clone()
            })
            .collect();
        let (many, in_lanes) = simulate_many_counted(&specs, &tp).unwrap();
        assert_eq!(in_lanes, 4, "{method}: four in lanes");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut saturated = 0.0;
        for (s, m) in specs.iter().zip(&many) {
            let one = simulate_from(s, &tp).unwrap();
            assert_eq!(m.status, Status::Completed, "{}", m.message);
            assert_eq!(
                (m.status, &m.message, m.stats),
                (one.status, &one.message, one.stats)
            );
            for (a, b) in m.channels.iter().zip(&one.channels) {
                assert_eq!(bits(a), bits(b), "{method} replicate {}", s.replicate);
            }
            let (rm, ro) = (m.control.as_ref().unwrap(), one.control.as_ref().unwrap());
            assert_eq!(rm.names, ro.names);
            assert_eq!(
                rm.saturated_fraction.to_bits(),
                ro.saturated_fraction.to_bits()
            );
            for (a, b) in rm.channels.iter().zip(&ro.channels) {
                assert_eq!(
                    bits(a),
                    bits(b),
                    "{method} replicate {} controller",
                    s.replicate
                );
            }
            saturated += rm.saturated_fraction;
        }
        assert!(saturated > 0.0, "the rate limit binds somewhere");
    }
}
