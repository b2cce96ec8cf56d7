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

#[test]
fn explore_adaptive() {
    for m in [Method::Rk23, Method::Rk45, Method::Rk45Fehlberg] {
        let base = RunSpec {
            integrator: Settings {
                method: m,
                ..Settings::default()
            },
            duration_s: 5.0,
            ..RunSpec::default()
        };
        let (o, n) = check_outputs(&base, 4, "explore");
        eprintln!("{m} {n} {:#?}", summary(&o));
    }
}
