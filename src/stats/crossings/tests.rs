//! The crossing judgement against an independent simulation with known theory: AR(1)
//! sequences x_{k+1} = ρx_k + √(1 − ρ²)e_k (exactly Gaussian, R(k) = ρ^k), and the
//! defects that must fail it.

use super::count::count;
use super::default_levels_sigma;
use super::judge::{judge, CrossingVerdict, GaussTheory};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u = |r: &mut ChaCha8Rng| ((r.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let (u1, u2) = (u(rng), u(rng));
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// `m` stationary AR(1) records of `n` samples, each multiplied by `scale(record, k)`.
fn ar1(
    rho: f64,
    m: usize,
    n: usize,
    seed: u64,
    scale: &dyn Fn(&mut ChaCha8Rng) -> Vec<f64>,
) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..m)
        .map(|_| {
            let mut x = normal(&mut rng);
            let mut rec = Vec::with_capacity(n);
            for _ in 0..n {
                rec.push(x);
                x = rho * x + (1.0 - rho * rho).sqrt() * normal(&mut rng);
            }
            let s = scale(&mut rng);
            rec.iter()
                .zip(s.iter().cycle())
                .map(|(x, s)| x * s)
                .collect()
        })
        .collect()
}

fn judged(recs: &[Vec<f64>], theory: &GaussTheory) -> CrossingVerdict {
    let sigma = theory.r0.sqrt();
    let levels: Vec<f64> = default_levels_sigma().iter().map(|a| a * sigma).collect();
    let counted: Vec<_> = recs
        .iter()
        .map(|r| count(r, &levels, theory.mean, sigma))
        .collect();
    let refs: Vec<_> = counted.iter().collect();
    judge(&refs, &levels, sigma, theory).expect("records")
}

fn failed(v: &CrossingVerdict) -> Vec<&str> {
    v.checks
        .iter()
        .filter(|c| !c.pass)
        .map(|c| c.name.as_str())
        .collect()
}

fn theory(rho: f64) -> GaussTheory {
    GaussTheory {
        mean: 0.0,
        r0: 1.0,
        r1: rho,
        r2: rho * rho,
    }
}

/// 40 records × 20 000 samples at ρ = 0.3 and 0.95: every check passes against the
/// closed form; the counted rate at the mean matches arccos(ρ)/(2π) to its SE.
#[test]
fn theory_val_ar1_crossings_match_closed_form() {
    for (rho, seed) in [(0.3, 1), (0.95, 2)] {
        let recs = ar1(rho, 40, 20_000, seed, &|_| vec![1.0]);
        let v = judged(&recs, &theory(rho));
        assert!(
            failed(&v).is_empty(),
            "ρ {rho}: failed {:?}: {:#?}",
            failed(&v),
            v.checks
        );
        assert!(
            v.levels.iter().filter(|l| l.judged).count() >= 20,
            "ρ {rho}: too few judged"
        );
        let n0 = v.checks.iter().find(|c| c.name == "n0_sampled").unwrap();
        assert!(n0.value.abs() < 4.0 * n0.se, "ρ {rho}: {n0:?}");
    }
}

/// The defects: theory with ρ taken at 2Δt fails n0_sampled and crossings (the maxima
/// rate moves by 1.5 % only, within its 3 % tolerance); records with
/// σ × 1.1 fail crossings, marginal and kurtosis; a modulated Gaussian (a log-normal
/// factor per block of 200 samples, ten correlation times with E[m²] = 1 and kurtosis 3·E[m⁴] = 4.9) passes
/// n0_sampled — a positive factor keeps every sign — and fails kurtosis and crossings.
#[test]
fn theory_val_ar1_defects_fail() {
    let rho = 0.95;
    let recs = ar1(rho, 40, 20_000, 3, &|_| vec![1.0]);
    let wrong = GaussTheory {
        mean: 0.0,
        r0: 1.0,
        r1: rho * rho,
        r2: rho.powi(4),
    };
    let f = failed(&judged(&recs, &wrong)).join(",");
    assert!(
        f.contains("n0_sampled") && f.contains("crossings"),
        "ρ at 2Δt: {f}"
    );
    let big: Vec<Vec<f64>> = recs
        .iter()
        .map(|r| r.iter().map(|x| 1.1 * x).collect())
        .collect();
    let f = failed(&judged(&big, &theory(rho))).join(",");
    for c in ["crossings", "marginal", "kurtosis"] {
        assert!(f.contains(c), "σ × 1.1: {c} not failed ({f})");
    }
    // s² = ln(4.9/3)/4: E[m⁴] = exp(4s²) = 4.9/3 with m = exp(sZ − s²).
    let s = ((4.9f64 / 3.0).ln() / 4.0).sqrt();
    let patchy = ar1(rho, 40, 20_000, 4, &|rng| {
        let mut m = vec![];
        for _ in 0..100 {
            let f = (s * normal(rng) - s * s).exp();
            m.extend(std::iter::repeat_n(f, 200));
        }
        m
    });
    let v = judged(&patchy, &theory(rho));
    let f = failed(&v).join(",");
    assert!(
        f.contains("kurtosis") && f.contains("crossings"),
        "modulated: {f}"
    );
    assert!(!f.contains("n0_sampled"), "modulated: n0 failed ({f})");
}
