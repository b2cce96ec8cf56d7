//! The single run's own Runge–Kutta steps against the solver's generic ones, bit for
//! bit (the fast path's contract).

use super::aircraft::Aircraft;
use super::driver::Plant;
use super::spec::{FilterVariant, NoiseMode, RunSpec, TurbulenceSpec};
use super::{ix, NZ, Z};
use crate::integrate::tableau::ConstTableau;
use crate::integrate::{ArrayRhs, EmbeddedStages, Settings, Solver};
use crate::model::Beaver;

/// The trimmed start of `spec` (validated) and two fresh solvers for it.
fn start_with_two_solvers(spec: &RunSpec) -> (Aircraft<'_>, Z, Solver<NZ>, Solver<NZ>) {
    spec.validate().unwrap();
    let tp = crate::trim::trim(&Beaver::fdc(), &spec.trim).unwrap();
    let (sys, z0) = Aircraft::at_start(spec, &tp);
    let solver = || Solver::<NZ>::new(spec.integrator).unwrap();
    (sys, z0, solver(), solver())
}

/// A single run's own adaptive steps (rk23, rk45, rk45-fehlberg: the stages with
/// the model inlined, AVX-compiled on this CPU when it has AVX) equal the solver's
/// generic steps through [`System::rhs`] bit for bit — steps, rejections, FSAL
/// reuse and statistics — over 3 s of held noise with inputs crossing the run; and
/// the portable form of the stages equals the dispatched one.
#[test]
fn own_adaptive_steps_equal_generic_solver_steps_bit_for_bit() {
    use crate::integrate::tableau::{Bs23Tab, Dopri5Tab, Rkf45Tab};
    use crate::integrate::Method;
    /// The dispatched (AVX on this CPU) and the portable embedded stages agree.
    fn portable_equal<const S: usize, F: ConstTableau<S>>(a: &Aircraft, t: f64, z: &Z) {
        let (t_new, h) = (t + 0.01, 0.01);
        let k0 = Z::from(a.rhs_array(t, &z.data.0[0]));
        let p = a.rk_step_inlined::<NZ, S, F>(t, t_new, h, z, Some(&k0));
        let d = a.embedded_stages::<S, F>(t, t_new, h, z, &k0);
        for (u, v) in [(p.0, d.0), (p.1, d.1), (p.2, d.2)] {
            assert!(u.iter().zip(&v).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
        assert!(p.1.iter().any(|e| *e != 0.0), "an error estimate");
    }
    for method in [Method::Rk23, Method::Rk45, Method::Rk45Fehlberg] {
        for filter in [FilterVariant::Constant, FilterVariant::Varying] {
            let spec = RunSpec {
                integrator: Settings::adaptive(method, 1e-7, 1e-7),
                replicate: 5,
                turbulence: Some(TurbulenceSpec {
                    filter,
                    ..TurbulenceSpec::oloop2()
                }),
                inputs: vec!["elevator:block:amplitude=-0.05,start=0.5,duration=1"
                    .parse()
                    .unwrap()],
                ..RunSpec::default()
            };
            let (mut sys, z0, mut sa, mut sb) = start_with_two_solvers(&spec);
            let (mut za, mut zb) = (z0, z0);
            let (mut ta, mut tb) = (0.0, 0.0);
            let mut steps = 0;
            for k in 0..300u64 {
                sys.held(k, ta, za[12]);
                let t_stop = (k + 1) as f64 * 0.01;
                sys.set_t_mid(0.5 * (ta + t_stop));
                // A new noise sample: the derivative at the segment start changes.
                sa.discontinuity();
                sb.discontinuity();
                match method {
                    Method::Rk23 => portable_equal::<4, Bs23Tab>(&sys, ta, &za),
                    Method::Rk45 => portable_equal::<7, Dopri5Tab>(&sys, ta, &za),
                    _ => portable_equal::<6, Rkf45Tab>(&sys, ta, &za),
                }
                while ta < t_stop {
                    sa.step(&mut sys, &mut ta, &mut za, t_stop).unwrap();
                    Plant::step(&mut sys, &mut sb, &mut tb, &mut zb, t_stop).unwrap();
                    steps += 1;
                    assert_eq!(ta.to_bits(), tb.to_bits(), "{method} t, segment {k}");
                    for i in 0..NZ {
                        assert_eq!(
                            za[i].to_bits(),
                            zb[i].to_bits(),
                            "{method} {filter:?} segment {k} state {i}"
                        );
                    }
                }
            }
            assert_eq!(sa.stats(), sb.stats(), "{method}");
            assert!(steps >= 300);
            assert_ne!(za[ix::Q], z0[ix::Q]);
        }
    }
}

/// A single run's own fixed steps (the model inlined, AVX-compiled on this CPU when
/// it has AVX; and the portable form) equal the solver's generic step through
/// [`System::rhs`] bit for bit: rk4 and euler, every filter variant with held noise,
/// per-step noise scaled (varying filters) and unscaled (constant filters), no
/// turbulence, with a block and a ramp input crossing the run.
#[test]
fn own_fixed_steps_equal_generic_solver_steps_bit_for_bit() {
    use crate::integrate::tableau::{EulerTab, Rk4Tab};
    let turbs = [
        None,
        Some((FilterVariant::Constant, NoiseMode::Held)),
        Some((FilterVariant::Varying, NoiseMode::Held)),
        Some((FilterVariant::Discrete, NoiseMode::Held)),
        Some((FilterVariant::Hdbk1797Discrete, NoiseMode::Held)),
        Some((FilterVariant::JsbsimTustin, NoiseMode::Held)),
        Some((FilterVariant::ForwardEuler, NoiseMode::Held)),
        Some((FilterVariant::Varying, NoiseMode::PerStepScaled)),
        Some((FilterVariant::Constant, NoiseMode::PerStep)),
    ];
    for (method, h) in [
        (crate::integrate::Method::Rk4, 0.01),
        (crate::integrate::Method::Euler, 0.005),
    ] {
        for turb in turbs {
            let spec = RunSpec {
                integrator: Settings::fixed(method, h),
                replicate: 3,
                turbulence: turb.map(|(filter, noise)| TurbulenceSpec {
                    filter,
                    noise,
                    ..TurbulenceSpec::oloop2()
                }),
                inputs: vec![
                    "elevator:block:amplitude=-0.05,start=0.5,duration=1"
                        .parse()
                        .unwrap(),
                    "aileron:ramp:amplitude=0.02,start=0.2,duration=1"
                        .parse()
                        .unwrap(),
                ],
                ..RunSpec::default()
            };
            let (mut sys, z0, mut sa, mut sb) = start_with_two_solvers(&spec);
            let (mut za, mut zb) = (z0, z0);
            let (mut ta, mut tb) = (0.0, 0.0);
            let per_step = matches!(turb, Some((_, NoiseMode::PerStepScaled)));
            for k in 0..300u64 {
                if per_step {
                    sys.per_step(ta, za[12], Some(h));
                } else {
                    sys.held(k, ta, za[12]);
                }
                let t_stop = (k + 1) as f64 * h;
                sys.set_t_mid(0.5 * (ta + t_stop));
                // The portable form of the same step (before either solver moves).
                let zp = if method == crate::integrate::Method::Rk4 {
                    sys.rk_step_inlined::<NZ, 4, Rk4Tab>(ta, t_stop, t_stop - ta, &za, None)
                        .0
                } else {
                    sys.rk_step_inlined::<NZ, 1, EulerTab>(ta, t_stop, t_stop - ta, &za, None)
                        .0
                };
                sa.step(&mut sys, &mut ta, &mut za, t_stop).unwrap();
                Plant::step(&mut sys, &mut sb, &mut tb, &mut zb, t_stop).unwrap();
                assert_eq!(ta.to_bits(), tb.to_bits());
                for i in 0..NZ {
                    let what = format!("{method} {turb:?} step {k} state {i}");
                    assert_eq!(za[i].to_bits(), zb[i].to_bits(), "{what}");
                    assert_eq!(za[i].to_bits(), zp[i].to_bits(), "portable {what}");
                }
            }
            assert_eq!(sa.stats(), sb.stats());
            // The inputs and the noise reached the states (the discrete filters keep
            // their states outside z).
            assert_ne!(za[ix::P], z0[ix::P]);
            if turb.is_some_and(|(f, _)| !f.is_sampled()) {
                assert_ne!(za[12], z0[12]);
            }
        }
    }
}
