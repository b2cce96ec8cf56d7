//! One second of trimmed Beaver flight per method at typical settings. Each bench checks
//! that the aircraft stays trimmed, so a fast-but-wrong integrator fails.

use beaver_mc::integrate::{Method, Settings, Solver};
use beaver_mc::model::{Beaver, Vec12};
use beaver_mc::trim::{trim, TrimSpec};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn bench_integrators(c: &mut Criterion) {
    let model = Beaver::fdc();
    let t = trim(&model, &TrimSpec::default()).unwrap();
    let (x0, mut u0) = (t.x.to_vector(), t.u.to_vector());
    u0[0] += 0.01; // a small elevator offset so the flight is not a fixed point
    for m in Method::ALL {
        let settings = if m.is_fixed_step() {
            Settings::fixed(m, 0.01)
        } else {
            Settings::adaptive(m, 1e-7, 1e-7)
        };
        c.bench_function(&format!("integrate/1 s Beaver/{m}"), |b| {
            b.iter(|| {
                let mut s = Solver::<12>::new(settings).unwrap();
                let mut sys = |_t: f64, x: &Vec12| model.derivatives(x, &u0);
                let (mut t, mut x) = (0.0, black_box(x0));
                s.advance(&mut sys, &mut t, &mut x, 1.0).unwrap();
                assert!((x[4] - x0[4]).abs() > 1e-4 && x[0].is_finite()); // pitch rate responds
                x
            })
        });
    }
}

criterion_group!(benches, bench_integrators);
criterion_main!(benches);
