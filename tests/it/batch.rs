//! Runs in SIMD lanes equal the same runs made one by one, bit for bit.

use beaver_mc::integrate::{Method, Settings};
use beaver_mc::sim::batch::{batchable, simulate_many_counted};
use beaver_mc::sim::{simulate_from, RunOutput, RunSpec, Status};
use beaver_mc::trim::trim;

fn assert_same(a: &RunOutput, b: &RunOutput, what: &str) {
    assert_eq!(a.status, b.status, "{what}");
    assert_eq!(a.message, b.message, "{what}");
    assert_eq!(a.t_end_s.to_bits(), b.t_end_s.to_bits(), "{what}");
    assert_eq!(a.stats, b.stats, "{what}");
    assert_eq!(a.predicted_ms, b.predicted_ms, "{what}");
    assert_eq!(a.channels.len(), b.channels.len(), "{what}");
    for (c, (x, y)) in a.channels.iter().zip(&b.channels).enumerate() {
        assert_eq!(x.len(), y.len(), "{what}: channel {c}");
        for (i, (p, q)) in x.iter().zip(y).enumerate() {
            assert_eq!(
                p.to_bits(),
                q.to_bits(),
                "{what}: channel {c} sample {i}: {p} vs {q}"
            );
        }
    }
}

/// Runs `n` replicates of `base` in lanes and alone, asserts equality; returns how many
/// were made in lanes.
fn check(base: &RunSpec, n: u64, what: &str) -> usize {
    check_outputs(base, n, what).1
}

/// [`check`], also returning the outputs (the single runs').
fn check_outputs(base: &RunSpec, n: u64, what: &str) -> (Vec<RunOutput>, usize) {
    assert!(batchable(base), "{what}");
    let tp = trim(&beaver_mc::model::Beaver::fdc(), &base.trim).unwrap();
    let specs: Vec<RunSpec> = (0..n)
        .map(|r| RunSpec {
            replicate: r,
            ..base.clone()
        })
        .collect();
    let (many, in_lanes) = simulate_many_counted(&specs, &tp).unwrap();
    assert_eq!(many.len(), specs.len());
    let mut singles = Vec::new();
    for (s, m) in specs.iter().zip(&many) {
        let one = simulate_from(s, &tp).unwrap();
        assert_same(m, &one, &format!("{what}, replicate {}", s.replicate));
        singles.push(one);
    }
    (singles, in_lanes)
}

/// The reference OLOOP2 run (rk4, held noise), 6 replicates: 4 in lanes, 2 alone.
#[test]
fn batch_lanes_equal_single_runs_oloop2() {
    let base = RunSpec {
        integrator: Settings::fixed(Method::Rk4, 0.01),
        duration_s: 20.0,
        ..RunSpec::default()
    };
    assert_eq!(check(&base, 6, "oloop2 rk4"), 4);
}

/// Euler, filters started at zero, an elevator doublet and a 1 − cos gust on top of the
/// turbulence: inputs and gusts are the same in every lane.
#[test]
fn batch_lanes_equal_single_runs_with_inputs_and_gusts() {
    let mut base = RunSpec {
        integrator: Settings::fixed(Method::Euler, 0.005),
        duration_s: 10.0,
        ..RunSpec::default()
    };
    base.inputs = vec!["elevator:block:amplitude=-0.02,start=1,duration=2"
        .parse()
        .unwrap()];
    base.gusts = vec!["w:1-cos:amplitude=1,start=2,duration=3".parse().unwrap()];
    if let Some(t) = base.turbulence.as_mut() {
        t.start = beaver_mc::sim::FilterStart::Zero;
    }
    assert_eq!(check(&base, 4, "euler with inputs"), 4);
    base.turbulence = None;
    assert_eq!(check(&base, 4, "euler calm"), 4);
}

/// von Kármán cells (constant modal filters, held noise) in lanes, the exponentials
/// shared by the four runs: rk4 from the stationary start and euler from zero with an
/// elevator block input, 6 replicates each (4 in lanes, 2 alone), equal to the runs made
/// alone bit for bit. The airspeed-varying and the discrete von Kármán filters keep
/// running alone. Defects tried: every lane reading lane 0's modal states (fails on
/// the gusts of lanes 1–3); the states not gathered again after a noise sample (fails).
#[test]
fn batch_lanes_equal_single_runs_von_karman() {
    use beaver_mc::sim::{FilterStart, FilterVariant};
    let mut base = RunSpec {
        integrator: Settings::fixed(Method::Rk4, 0.01),
        duration_s: 20.0,
        ..RunSpec::default()
    };
    turb(&mut base).spectrum = beaver_mc::turbulence::Spectrum::VonKarman;
    assert_eq!(check(&base, 6, "von Kármán rk4"), 4);
    let mut euler = RunSpec {
        integrator: Settings::fixed(Method::Euler, 0.005),
        duration_s: 10.0,
        ..base.clone()
    };
    euler.inputs = vec!["elevator:block:amplitude=-0.02,start=1,duration=2"
        .parse()
        .unwrap()];
    turb(&mut euler).start = FilterStart::Zero;
    assert_eq!(check(&euler, 6, "von Kármán euler"), 4);
    for filter in [FilterVariant::Varying, FilterVariant::Discrete] {
        let mut other = base.clone();
        turb(&mut other).filter = filter;
        assert!(!batchable(&other), "{filter:?}");
    }
}

/// A lane that leaves the envelope: the batch is made one by one, so every run keeps
/// its own status and message.
#[test]
fn batch_with_a_failing_lane_equals_single_runs() {
    let mut base = RunSpec {
        integrator: Settings::fixed(Method::Rk4, 0.01),
        duration_s: 20.0,
        ..RunSpec::default()
    };
    if let Some(t) = base.turbulence.as_mut() {
        t.params =
            beaver_mc::turbulence::DrydenParams::new([3.0; 3], [150.0; 3], Default::default())
                .unwrap();
    }
    base.envelope.v_min_mps = 41.0;
    base.envelope.v_max_mps = 49.0;
    let tp = trim(&beaver_mc::model::Beaver::fdc(), &base.trim).unwrap();
    let statuses: Vec<Status> = (0..4)
        .map(|r| {
            simulate_from(
                &RunSpec {
                    replicate: r,
                    ..base.clone()
                },
                &tp,
            )
            .unwrap()
            .status
        })
        .collect();
    assert!(statuses.contains(&Status::EnvelopeExceeded), "{statuses:?}");
    assert_eq!(check(&base, 4, "failing lane"), 0, "made one by one");
}

/// Summary of the outputs' statuses and statistics, for the tests' diagnostics.
fn summary(outs: &[RunOutput]) -> Vec<String> {
    outs.iter()
        .map(|o| {
            format!(
                "{:?} t={} steps={} rej={} clamp={} evals={} restarts={} | {}",
                o.status,
                o.t_end_s,
                o.stats.steps,
                o.stats.rejected,
                o.stats.clamped_min_step,
                o.stats.rhs_evals,
                o.stats.restarts,
                o.message
            )
        })
        .collect()
}

fn adaptive(method: Method, rtol: f64, duration_s: f64) -> RunSpec {
    RunSpec {
        integrator: Settings {
            method,
            rtol,
            atol: rtol,
            ..Settings::default()
        },
        duration_s,
        ..RunSpec::default()
    }
}

fn turb(base: &mut RunSpec) -> &mut beaver_mc::sim::TurbulenceSpec {
    base.turbulence.as_mut().unwrap()
}

/// The step counts of the outputs, for asserting that lanes took different steps.
fn steps(outs: &[RunOutput]) -> Vec<(u64, u64)> {
    outs.iter()
        .map(|o| (o.stats.steps, o.stats.rejected))
        .collect()
}

/// Do at least two of `outs` differ in `f`?
fn differ<T: PartialEq>(outs: &[RunOutput], f: impl Fn(&RunOutput) -> T) -> bool {
    outs.iter().any(|o| f(o) != f(&outs[0]))
}

/// rk23, rk45 and rk45-fehlberg on the thesis' OLOOP2 set-up (held noise at 0.01 s: a
/// stop and a restart every 0.01 s), 6 replicates: 4 in lanes, 2 alone, each equal to
/// its single run (oracle) bit for bit. rk23 takes about two steps per interval with
/// rejections, a different number in each lane.
///
/// Caught (mutated, run, reverted): every lane stepping with lane 0's h in
/// `rk_stages_lanes`; the growth limit of a lane not reset to 5 at each step
/// (`lane_need`: rk23's statistics differ); the f0 evaluation's result given to every
/// live lane, not only to those that asked (the others got another lane's derivative).
#[test]
fn adaptive_lanes_equal_single_runs_for_each_method() {
    for m in [Method::Rk23, Method::Rk45, Method::Rk45Fehlberg] {
        let (outs, in_lanes) = check_outputs(&adaptive(m, 1e-7, 10.0), 6, &format!("{m}"));
        assert_eq!(in_lanes, 4, "{m}");
        if m == Method::Rk23 {
            assert!(
                outs.iter().all(|o| o.stats.rejected > 0),
                "{:?}",
                summary(&outs)
            );
            assert!(differ(&outs, |o| o.stats.steps), "{:?}", steps(&outs));
        }
    }
}

/// Lanes out of step: rk45 at rtol = atol = 1e-10 with the noise held 0.1 s and
/// output at 5 Hz takes several steps per segment, with rejections, a different number
/// in each lane, so the lanes are at different times within an iteration — each equal
/// to its single run (oracle) bit for bit.
///
/// Caught (mutated, run, reverted): lane 0's h in every lane; the f0 evaluation's
/// result given to every live lane, not only to those whose FSAL stage was stale
/// (steps and rejections differ).
#[test]
fn adaptive_lanes_out_of_step_equal_single_runs() {
    for m in [Method::Rk45, Method::Rk23] {
        let mut base = adaptive(m, 1e-10, 5.0);
        base.output_rate_hz = 5.0;
        turb(&mut base).noise_dt_s = 0.1;
        let (outs, in_lanes) = check_outputs(&base, 4, &format!("{m} out of step"));
        assert_eq!(in_lanes, 4);
        assert!(differ(&outs, |o| o.stats.steps), "{:?}", steps(&outs));
        assert!(
            outs.iter().any(|o| o.stats.rejected > 0),
            "{:?}",
            steps(&outs)
        );
    }
}

/// The min-step policy in lanes: rk23 with min_step = 6 ms, above the steps its error
/// test wants at times. `accept`: steps taken at the floor and counted
/// (`clamped_min_step` > 0, different in each lane). `fail`: each lane ends with
/// step_size_too_small at its own time while the others go on. Oracle: the single runs,
/// bit for bit (statuses and messages included).
///
/// Caught (mutated, run, reverted): lane 0's h in every lane; the f0 result given to
/// every live lane. Not caught, and harmless: leaving the acceptance loop after a
/// lane's failure (the later lanes' trials are then made again, identically, in the
/// next iteration).
#[test]
fn adaptive_lanes_at_the_min_step_equal_single_runs() {
    let mut base = adaptive(Method::Rk23, 1e-7, 5.0);
    base.integrator.min_step = 6e-3;
    let (outs, _) = check_outputs(&base, 4, "min step accept");
    assert!(
        outs.iter().all(|o| o.stats.clamped_min_step > 0),
        "{:?}",
        summary(&outs)
    );
    assert!(
        differ(&outs, |o| o.stats.clamped_min_step),
        "{:?}",
        summary(&outs)
    );
    base.integrator.min_step_policy = beaver_mc::integrate::MinStepPolicy::Fail;
    let (outs, in_lanes) = check_outputs(&base, 4, "min step fail");
    assert_eq!(in_lanes, 4);
    assert!(
        outs.iter().all(|o| o.status == Status::StepSizeTooSmall),
        "{:?}",
        summary(&outs)
    );
    assert!(
        differ(&outs, |o| o.t_end_s.to_bits()),
        "{:?}",
        summary(&outs)
    );
}

/// An elevator doublet (a block: evaluated at each lane's own segment midpoint) and a
/// 1 − cos gust (at each lane's own stage times) on top of the turbulence, filters
/// started at zero, input edges as stops; rk23 (lanes out of step) and rk45; and calm
/// air. Oracle: the single runs, bit for bit.
///
/// Caught (mutated, run, reverted): the gust evaluated at lane 0's stage time in
/// every lane; the block evaluated at lane 0's segment midpoint.
#[test]
fn adaptive_lanes_with_inputs_and_gusts_equal_single_runs() {
    for m in [Method::Rk23, Method::Rk45] {
        let mut base = adaptive(m, 1e-7, 6.0);
        base.inputs = vec!["elevator:block:amplitude=-0.02,start=1,duration=2"
            .parse()
            .unwrap()];
        base.gusts = vec!["w:1-cos:amplitude=1,start=2,duration=3".parse().unwrap()];
        turb(&mut base).start = beaver_mc::sim::FilterStart::Zero;
        turb(&mut base).noise_dt_s = 0.05;
        assert_eq!(check(&base, 4, &format!("{m} with inputs")), 4);
        base.turbulence = None;
        assert_eq!(check(&base, 4, &format!("{m} calm with inputs")), 4);
    }
}

/// Lanes that end early while the others go on: a narrow airspeed envelope under
/// 3 m/s turbulence (each lane leaves it at its own time, 1.1 s to 14.5 s), and a
/// divergence (σ = 100 m/s, no envelope: one lane's solution becomes non-finite at
/// 0.24 s, the other three complete). Oracle: the single runs, bit for bit (statuses
/// and messages included).
///
/// Caught (mutated, run, reverted): a lane outside the envelope left live (its status
/// set but its loop going on: t_end and statistics differ).
#[test]
fn adaptive_lanes_that_end_early_equal_single_runs() {
    let mut base = adaptive(Method::Rk45, 1e-7, 20.0);
    turb(&mut base).params =
        beaver_mc::turbulence::DrydenParams::new([3.0; 3], [150.0; 3], Default::default()).unwrap();
    base.envelope.v_min_mps = 41.0;
    base.envelope.v_max_mps = 49.0;
    let (outs, in_lanes) = check_outputs(&base, 4, "envelope");
    assert_eq!(in_lanes, 4);
    assert!(
        outs.iter().all(|o| o.status == Status::EnvelopeExceeded),
        "{:?}",
        summary(&outs)
    );
    assert!(
        differ(&outs, |o| o.t_end_s.to_bits()),
        "{:?}",
        summary(&outs)
    );

    let mut base = adaptive(Method::Rk45, 1e-7, 5.0);
    turb(&mut base).params =
        beaver_mc::turbulence::DrydenParams::new([100.0; 3], [150.0; 3], Default::default())
            .unwrap();
    base.envelope.v_min_mps = -1e300;
    base.envelope.v_max_mps = 1e300;
    base.envelope.alpha_max_rad = 1e300;
    base.envelope.beta_max_rad = 1e300;
    let (outs, in_lanes) = check_outputs(&base, 4, "diverged");
    assert_eq!(in_lanes, 4);
    let statuses: Vec<Status> = outs.iter().map(|o| o.status).collect();
    assert!(statuses.contains(&Status::Diverged), "{:?}", summary(&outs));
    assert!(
        statuses.contains(&Status::Completed),
        "{:?}",
        summary(&outs)
    );
}

/// Per-step noise (unscaled and scaled) with adaptive steps: each lane draws its
/// samples at its own accepted steps (output at 5 Hz, so the steps differ), and the
/// predicted gust mean squares follow each lane's own steps. Oracle: the single runs,
/// bit for bit (predictions included).
///
/// Caught (mutated, run, reverted): the hold of the sample passed to the predictor
/// measured from the segment's start instead of the step's (`t_before` not moved on
/// after an accepted step).
#[test]
fn adaptive_lanes_with_per_step_noise_equal_single_runs() {
    for noise in [
        beaver_mc::sim::NoiseMode::PerStep,
        beaver_mc::sim::NoiseMode::PerStepScaled,
    ] {
        let mut base = adaptive(Method::Rk45, 1e-7, 5.0);
        base.output_rate_hz = 5.0;
        turb(&mut base).noise = noise;
        turb(&mut base).start = beaver_mc::sim::FilterStart::Zero;
        let (outs, in_lanes) = check_outputs(&base, 4, &format!("{noise:?}"));
        assert_eq!(in_lanes, 4);
        assert!(outs.iter().all(|o| !o.predicted_ms.is_empty()));
        assert!(differ(&outs, |o| o.stats.steps), "{:?}", steps(&outs));
    }
}

/// Four runs that are not of one cell (here: two tolerances) are made one by one, each
/// equal to its single run (oracle).
///
/// Caught (mutated, run, reverted): the one-cell check of `simulate_lanes` dropped (the
/// lanes then all take the first run's tolerances).

#[test]
fn adaptive_runs_of_mixed_cells_are_made_alone() {
    let base = adaptive(Method::Rk45, 1e-7, 2.0);
    let tp = trim(&beaver_mc::model::Beaver::fdc(), &base.trim).unwrap();
    let specs: Vec<RunSpec> = (0..4u64)
        .map(|r| {
            let mut s = RunSpec {
                replicate: r,
                ..base.clone()
            };
            if r == 2 {
                s.integrator.rtol = 1e-6;
            }
            s
        })
        .collect();
    let (many, in_lanes) = simulate_many_counted(&specs, &tp).unwrap();
    assert_eq!(in_lanes, 0);
    for (s, m) in specs.iter().zip(&many) {
        assert_same(m, &simulate_from(s, &tp).unwrap(), "mixed");
    }
}

/// von Kármán cells (constant modal filters) with adaptive steps in lanes: rk45 with
/// held noise, rk23 with per-step noise (filters started at zero, output at 5 Hz: the
/// lanes take different steps); each lane evaluates its own filters at its own time. Oracle: the single
/// runs, bit for bit. Defect tried: every lane evaluated at lane 0's time (fails).
#[test]
fn adaptive_lanes_von_karman_equal_single_runs() {
    for (method, noise) in [
        (Method::Rk45, beaver_mc::sim::NoiseMode::Held),
        (Method::Rk23, beaver_mc::sim::NoiseMode::PerStep),
    ] {
        let mut base = adaptive(method, 1e-6, 4.0);
        base.output_rate_hz = 5.0;
        turb(&mut base).spectrum = beaver_mc::turbulence::Spectrum::VonKarman;
        turb(&mut base).noise = noise;
        turb(&mut base).start = beaver_mc::sim::FilterStart::Zero;
        let (outs, in_lanes) = check_outputs(&base, 4, &format!("{method} {noise:?}"));
        assert_eq!(in_lanes, 4);
        assert!(
            differ(&outs, |o| (o.stats.steps, o.stats.rejected)),
            "{:?}",
            summary(&outs)
        );
    }
}
