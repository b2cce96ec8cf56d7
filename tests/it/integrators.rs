//! analytic_val_*: the integrators against closed-form solutions.

use beaver_mc::integrate::{Method, MinStepPolicy, Settings, Solver, StepError, System};
use beaver_mc::model::{Beaver, Vec12};
use beaver_mc::trim::{trim, TrimSpec};
use nalgebra::SVector;

type V2 = SVector<f64, 2>;
type V3 = SVector<f64, 3>;

/// Harmonic oscillator x'' = −x with x(0) = 1: exact [cos t, −sin t].
fn oscillator(_t: f64, x: &V2) -> V2 {
    V2::new(x[1], -x[0])
}

fn osc_error(settings: Settings, t_end: f64) -> (f64, beaver_mc::integrate::Stats) {
    let mut s = Solver::<2>::new(settings).unwrap();
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    s.advance(&mut oscillator, &mut t, &mut x, t_end).unwrap();
    assert_eq!(t, t_end);
    let e = (x - V2::new(t_end.cos(), -t_end.sin())).amax();
    (e, *s.stats())
}

/// Observed order log2(e(h)/e(h/2)) at fixed steps, in the asymptotic range (errors
/// far above round-off). The observed order converges to p like O(h); the tolerance
/// 0.15 is larger than the change between the last two halvings (checked too).
fn observed_order(method: Method, n0: usize) -> f64 {
    let t_end = 10.0;
    let mut prev_e: Option<f64> = None;
    let mut orders = vec![];
    for k in 0..4 {
        let n = n0 << k;
        let (e, _) = osc_error(Settings::fixed(method, t_end / n as f64), t_end);
        if let Some(p) = prev_e {
            orders.push((p / e).log2());
        }
        prev_e = Some(e);
    }
    let last = orders[orders.len() - 1];
    let before = orders[orders.len() - 2];
    assert!(
        (last - before).abs() < 0.15,
        "{method}: order not settled: {orders:?}"
    );
    last
}

#[test]
fn analytic_val_fixed_step_orders_of_convergence() {
    for (m, p, n0) in [
        (Method::Euler, 1.0, 2000),
        (Method::Rk4, 4.0, 100),
        (Method::Rk23, 3.0, 200),
        (Method::Rk45, 5.0, 50),
        (Method::Rk45Fehlberg, 4.0, 50),
    ] {
        let q = observed_order(m, n0);
        println!("{m}: observed order {q:.3}");
        assert!(
            (q - p).abs() < 0.15,
            "{m}: observed order {q}, expected {p}"
        );
    }
}

/// Error-per-step control bounds each local error by the tolerance scale
/// atol + rtol·|x| ≤ 2·tol (|x| ≤ 1) in the max norm, so ≤ 2√2·tol in the 2-norm. The
/// oscillator's propagator is a rotation (norm 1), so the global error is at most the
/// sum of the local errors: ‖e‖ ≤ 2√2·N_steps·tol. Tolerance proportionality: with
/// local extrapolation the global error ∝ tol, so 1e4× tighter must give ≥ 1e2× smaller.
#[test]
fn analytic_val_adaptive_methods_achieve_requested_tolerance() {
    for m in [
        Method::Rk23,
        Method::Rk45,
        Method::Rk45Fehlberg,
        Method::Adams,
        Method::Gear,
    ] {
        let mut errs = vec![];
        for tol in [1e-5, 1e-7, 1e-9] {
            let (e, st) = osc_error(Settings::adaptive(m, tol, tol), 10.0);
            let bound = 2.0 * 2f64.sqrt() * st.steps as f64 * tol;
            println!("{m} tol {tol:e}: error {e:.3e} (bound {bound:.1e}), {} steps, {} rejected, {} f-evals", st.steps, st.rejected, st.rhs_evals);
            assert!(e <= bound, "{m}: error {e} at tol {tol} exceeds {bound}");
            errs.push(e);
        }
        let slope = (errs[0] / errs[2]).log10() / 4.0;
        println!("{m}: error/tolerance slope {slope:.2}");
        assert!(
            slope > 0.5,
            "{m}: error does not follow tolerance: {errs:?}"
        );
    }
}

/// Exponential decay x' = −x: same checks on a non-oscillatory problem.
#[test]
fn analytic_val_exponential_decay() {
    for m in [Method::Rk23, Method::Rk45, Method::Adams, Method::Gear] {
        let mut s = Solver::<1>::new(Settings::adaptive(m, 1e-8, 1e-10)).unwrap();
        let (mut t, mut x) = (0.0, SVector::<f64, 1>::new(1.0));
        s.advance(&mut |_t: f64, x: &SVector<f64, 1>| -x, &mut t, &mut x, 5.0)
            .unwrap();
        // The decay contracts earlier local errors (≤ rtol|x| + atol each) by e^−(5−t), so
        // the relative error at t = 5 is at most N·(rtol + atol/x(5)).
        let rel = (x[0] / (-5.0f64).exp() - 1.0).abs();
        let bound = s.stats().steps as f64 * (1e-8 + 1e-10 / (-5.0f64).exp());
        assert!(rel < bound, "{m}: relative error {rel} > {bound}");
    }
}

/// Robertson's chemical kinetics (Hairer & Wanner II, §IV.1), stiff. Reference values at
/// t = 40 from Hairer & Wanner's RADAU5 runs: y1 = 0.7158271, y2 = 9.185535e-6, y3 = 0.2841637.
fn robertson(_t: f64, y: &V3) -> V3 {
    V3::new(
        -0.04 * y[0] + 1e4 * y[1] * y[2],
        0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] * y[1],
        3e7 * y[1] * y[1],
    )
}

#[test]
fn analytic_val_stiff_robertson_gear_versus_rk45() {
    let run = |m: Method, policy: MinStepPolicy, min_step: f64| {
        let settings = Settings {
            min_step,
            min_step_policy: policy,
            ..Settings::adaptive(m, 1e-6, 1e-10)
        };
        let mut s = Solver::<3>::new(settings).unwrap();
        let (mut t, mut y) = (0.0, V3::new(1.0, 0.0, 0.0));
        let r = s.advance(&mut robertson, &mut t, &mut y, 40.0);
        (r, y, *s.stats())
    };
    let (r, y, gear) = run(Method::Gear, MinStepPolicy::Accept, 0.0);
    r.unwrap();
    println!("gear: {gear:?}");
    assert!(
        (y[0] - 0.7158271).abs() < 1e-5
            && (y[1] / 9.185535e-6 - 1.0).abs() < 1e-3
            && (y[2] - 0.2841637).abs() < 1e-5,
        "{y:?}"
    );
    let (r, y, rk) = run(Method::Rk45, MinStepPolicy::Accept, 0.0);
    r.unwrap();
    println!("rk45: {rk:?}");
    assert!((y[0] - 0.7158271).abs() < 1e-4);
    assert!(
        gear.steps * 50 < rk.steps,
        "gear {} vs rk45 {} steps",
        gear.steps,
        rk.steps
    );
    // rk45 with a minimum step it cannot respect on this stiff problem: fail policy.
    let (r, _, _) = run(Method::Rk45, MinStepPolicy::Fail, 0.01);
    match r {
        Err(e @ StepError::StepSizeTooSmall { t_s, .. }) => {
            assert_eq!(e.status(), "step_size_too_small");
            assert!((0.0..40.0).contains(&t_s));
        }
        other => panic!("expected step_size_too_small, got {other:?}"),
    }
    // Accept policy: the step is clamped to min_step and taken, counted — and at
    // h = 0.01 s the explicit rk45 is unstable on Robertson: the fast eigenvalue ≈ −6e7·y₂
    // reaches −2.4e4 /s within the step (y₂ ≈ 0.04 h = 4e-4 at its end), hλ ≈ −240, far
    // outside the stability region (about −3.3 on the real axis); the first clamped step
    // already leaves the finite numbers, and the run ends `non_finite` at t = min_step —
    // the policy's two observable effects, asserted exactly.
    let (r, y, st) = run(Method::Rk45, MinStepPolicy::Accept, 0.01);
    eprintln!("rk45 accept at min_step 0.01: {r:?} {y:?} {st:?}");
    match r {
        Err(StepError::NonFinite { t_s }) => assert!((t_s - 0.01).abs() < 1e-12, "{t_s}"),
        other => panic!("expected non_finite at the first clamped step, got {other:?}"),
    }
    assert_eq!(st.clamped_min_step, 1, "{st:?}");
}

/// Van der Pol μ = 1000 in MATLAB's `vdp1000` form y₂' = μ(1 − y₁²)y₂ − y₁. On the slow
/// branch dy₁/dt = y₁/(μ(1 − y₁²)), so going from y₁ = 2 to 1 takes μ(3/2 − ln 2) ≈ 807 s:
/// at t = 500 both methods must agree with y₁ ∈ (1, 2); gear needs far fewer steps.
#[test]
fn analytic_val_stiff_van_der_pol() {
    let mu = 1000.0;
    let mut vdp = |_t: f64, y: &V2| V2::new(y[1], mu * (1.0 - y[0] * y[0]) * y[1] - y[0]);
    let mut steps = vec![];
    for m in [Method::Gear, Method::Rk45] {
        let mut s = Solver::<2>::new(Settings::adaptive(m, 1e-5, 1e-5)).unwrap();
        let (mut t, mut y) = (0.0, V2::new(2.0, 0.0));
        s.advance(&mut vdp, &mut t, &mut y, 500.0).unwrap();
        // Slow manifold: y1 drifts from 2 toward 1 on a time scale ~ μ.
        assert!(y[0] > 1.0 && y[0] < 2.0, "{m}: {y:?}");
        steps.push((y, s.stats().steps));
    }
    assert!((steps[0].0[0] - steps[1].0[0]).abs() < 1e-3, "{steps:?}");
    assert!(steps[0].1 * 50 < steps[1].1, "{steps:?}");
}

/// A right-hand side with a jump at t = 1 (x' = x before, x' = −2x after; exact
/// x(2) = e⁻¹). With t = 1 a breakpoint each method reaches tolerance and no accepted
/// step straddles it; the right-hand side before the jump is evaluated left-continuously
/// (the segment, not t, selects the branch).
#[test]
fn analytic_val_breakpoint_is_hit_and_not_straddled() {
    struct Jump {
        seg: usize,
    }
    impl System<1> for Jump {
        fn rhs(&mut self, _t: f64, x: &SVector<f64, 1>) -> SVector<f64, 1> {
            x * if self.seg == 0 { 1.0 } else { -2.0 }
        }
    }
    for m in Method::ALL {
        let settings = if m.is_fixed_step() {
            Settings::fixed(m, 0.3)
        } else {
            Settings::adaptive(m, 1e-9, 1e-12)
        };
        let mut s = Solver::<1>::new(settings).unwrap();
        let mut sys = Jump { seg: 0 };
        let (mut t, mut x) = (0.0, SVector::<f64, 1>::new(1.0));
        let mut times = vec![0.0];
        for (seg, stop) in [(0, 1.0), (1, 2.0)] {
            if seg == 1 {
                s.discontinuity();
            }
            sys.seg = seg;
            while t < stop {
                s.step(&mut sys, &mut t, &mut x, stop).unwrap();
                times.push(t);
            }
        }
        assert!(times.contains(&1.0), "{m}: 1.0 not hit exactly");
        assert!(
            times.windows(2).all(|w| !(w[0] < 1.0 && w[1] > 1.0)),
            "{m}: a step straddles 1.0"
        );
        if m.is_fixed_step() {
            // Exact oracle: each step multiplies by the stability polynomial R(λh);
            // steps 0.3, 0.3, 0.3, 0.1 on each side of the breakpoint.
            let r = |z: f64| {
                if m == Method::Euler {
                    1.0 + z
                } else {
                    1.0 + z + z * z / 2.0 + z.powi(3) / 6.0 + z.powi(4) / 24.0
                }
            };
            let mut want = 1.0;
            for lam in [1.0, -2.0] {
                for h in [0.3, 0.3, 0.3, 0.1] {
                    want *= r(lam * h);
                }
            }
            assert!((x[0] - want).abs() < 1e-14, "{m}: {} vs {want}", x[0]);
        } else {
            let e = (x[0] - (-1.0f64).exp()).abs();
            assert!(e < 2e-8, "{m}: error {e}");
        }
    }
}

/// Work pinned on one reference problem (oscillator, 10 s, rtol = atol = 1e-8) so that a
/// change that alters the work shows in review. Update deliberately, with a reason.
#[test]
fn regress_solver_statistics_pinned() {
    let pinned = [
        (Method::Rk23, (1243, 0, 3731)),
        (Method::Rk45, (99, 0, 596)),
        (Method::Rk45Fehlberg, (109, 0, 655)),
        // Issue 3: order raised only after k+1 steps at an order (was 140 steps, 65 rejected).
        (Method::Adams, (87, 6, 182)),
        (Method::Gear, (190, 1, 386)),
    ];
    for (m, (steps, rejected, evals)) in pinned {
        let (_, st) = osc_error(Settings::adaptive(m, 1e-8, 1e-8), 10.0);
        println!(
            "(Method::{m:?}, ({}, {}, {})),  // jac {} lu {}",
            st.steps, st.rejected, st.rhs_evals, st.jac_evals, st.lu_decomps
        );
        assert_eq!(
            (st.steps, st.rejected, st.rhs_evals),
            (steps, rejected, evals),
            "{m}"
        );
    }
}

/// The trimmed Beaver stays trimmed for 60 s with every method: all states but xe, ye
/// within 1e-6 of trim relative to max(|x|, 1); xe, ye advance at the trimmed ground speed.
#[test]
fn analytic_val_trimmed_beaver_stays_trimmed() {
    let model = Beaver::fdc();
    let t0 = trim(&model, &TrimSpec::default()).unwrap();
    let (x0, u0) = (t0.x.to_vector(), t0.u.to_vector());
    let xd0 = model.derivatives(&x0, &u0);
    for m in Method::ALL {
        let settings = if m.is_fixed_step() {
            Settings::fixed(m, 0.01)
        } else {
            Settings::adaptive(m, 1e-7, 1e-7)
        };
        let mut s = Solver::<12>::new(settings).unwrap();
        let mut sys = |_t: f64, x: &Vec12| model.derivatives(x, &u0);
        let (mut t, mut x) = (0.0, x0);
        s.advance(&mut sys, &mut t, &mut x, 60.0).unwrap();
        for i in 0..12 {
            let want = if i == 9 || i == 10 {
                x0[i] + 60.0 * xd0[i]
            } else {
                x0[i]
            };
            let scale = want.abs().max(1.0);
            assert!(
                (x[i] - want).abs() <= 1e-6 * scale,
                "{m}: state {i}: {} vs {}",
                x[i],
                want
            );
        }
        println!("{m}: {:?}", s.stats());
    }
}

/// Regression (found running campaigns/min-step.toml): a step shortened to land on a
/// stop that fails its error test while min_step exceeds the remaining interval must be
/// taken (accept) or fail the run (fail) — it used to be retried forever.
#[test]
fn regress_min_step_larger_than_the_interval_to_a_stop() {
    // x' = −50x: rk45 wants h ≈ 0.02 at tol 1e-8; stops every 0.01 s, min_step 0.1.
    let f = |_t: f64, x: &SVector<f64, 1>| x * -50.0;
    for policy in [MinStepPolicy::Accept, MinStepPolicy::Fail] {
        let settings = Settings {
            min_step: 0.1,
            max_step: 1.0,
            min_step_policy: policy,
            ..Settings::adaptive(Method::Rk45, 1e-12, 1e-12)
        };
        let mut s = Solver::<1>::new(settings).unwrap();
        let (mut t, mut x) = (0.0, SVector::<f64, 1>::new(1.0));
        let mut r = Ok(());
        for k in 1..=100 {
            let stop = k as f64 * 0.01;
            r = s.advance(&mut { f }, &mut t, &mut x, stop);
            if r.is_err() {
                break;
            }
        }
        match policy {
            MinStepPolicy::Accept => {
                r.unwrap();
                assert_eq!(t, 1.0);
                assert!(s.stats().clamped_min_step > 0);
            }
            MinStepPolicy::Fail => assert!(
                matches!(r, Err(StepError::StepSizeTooSmall { .. })),
                "{r:?}"
            ),
        }
    }
}
