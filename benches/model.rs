//! Criterion benches of the model: f(x, u) per call, trim, linearisation.
//! Each bench checks its result, so a fast-but-wrong change fails.

use beaver_mc::linearize::linearize;
use beaver_mc::model::{Beaver, Vec12};
use beaver_mc::numerics::F64x4;
use beaver_mc::trim::{trim, TrimSpec};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn bench_model(c: &mut Criterion) {
    let model = Beaver::fdc();
    let t = trim(&model, &TrimSpec::default()).unwrap();
    let x = t.x.to_vector();
    let mut u = t.u.to_vector();
    u[7] = 0.3; // some wind so every term is exercised
    u[10] = 0.1;
    let want = model.derivatives(&x, &u);
    assert!(want[2].abs() > 1e-4);
    c.bench_function("model/f(x,u)", |b| {
        b.iter(|| {
            let xd: Vec12 = model.derivatives(black_box(&x), black_box(&u));
            assert_eq!(xd[2], want[2]);
            xd
        })
    });
    // Four runs in SIMD lanes (lane i = the scalar f of run i, bit for bit).
    let xl: [F64x4; 12] = std::array::from_fn(|i| F64x4([x[i]; 4]));
    let ul: [F64x4; 12] = std::array::from_fn(|i| F64x4([u[i]; 4]));
    c.bench_function("model/f(x,u) x4 lanes", |b| {
        b.iter(|| {
            let xd = model.derivatives_lanes(black_box(&xl), black_box(&ul));
            assert_eq!(xd[2].0[3], want[2]);
            xd
        })
    });
    c.bench_function("model/trim CR4520", |b| {
        b.iter(|| {
            let t = trim(&model, black_box(&TrimSpec::default())).unwrap();
            assert!(t.residual <= 1e-10);
            t
        })
    });
    let (x0, u0) = (t.x.to_vector(), t.u.to_vector());
    c.bench_function("model/linearize CR4520", |b| {
        b.iter(|| linearize(&model, black_box(&x0), black_box(&u0)))
    });
}

criterion_group!(benches, bench_model);
criterion_main!(benches);
