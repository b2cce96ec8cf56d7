//! sin/cos, ln and exp for the model's hot path.
//!
//! On |x| ≤ π/4 — where α, β, θ, φ live in all but extreme manoeuvres — the minimax
//! kernels of fdlibm/musl (`__sin`, `__cos`, Sun Microsystems 1993, error < 1 ulp) are
//! evaluated inline; elsewhere the standard library's correctly reduced functions are
//! used. glibc's `sincos` spent ~73 instructions per call on dispatch and reduction
//! that these arguments never need.
//!
//! Likewise the density's ln and exp (MODEL.md §3: ρ = ρ_ref·exp((e−1)·ln(T/T0))): on
//! the primary ranges of fdlibm's `e_log.c` (x ∈ [√½, √2], no exponent reduction) and
//! `e_exp.c` (|x| ≤ ½ ln 2, no reduction) their polynomial kernels are evaluated inline —
//! H up to ≈ 4.5 km, the Beaver's whole operating range — else the standard library's
//! functions. Being plain IEEE arithmetic, the kernels vectorise across SIMD lanes and
//! give the same bits on every machine (glibc's own ln/exp dispatch to FMA variants by
//! CPU).

// Coefficients are written exactly as published in fdlibm (k_sin.c, k_cos.c).
#![allow(clippy::excessive_precision)]

use super::real::{Lanes, Real, LANES};

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

const LG1: f64 = 6.666_666_666_666_735_130e-1;
const LG2: f64 = 3.999_999_999_940_941_908e-1;
const LG3: f64 = 2.857_142_874_366_239_149e-1;
const LG4: f64 = 2.222_219_843_214_978_396e-1;
const LG5: f64 = 1.818_357_216_161_805_012e-1;
const LG6: f64 = 1.531_383_769_920_937_332e-1;
const LG7: f64 = 1.479_819_860_511_658_591e-1;

const P1: f64 = 1.666_666_666_666_660_190_37e-1;
const P2: f64 = -2.777_777_777_701_559_338_42e-3;
const P3: f64 = 6.613_756_321_437_934_361_17e-5;
const P4: f64 = -1.653_390_220_546_525_153_90e-6;
const P5: f64 = 4.138_136_797_057_238_460_39e-8;

/// Is x in the domain of [`ln_kernel`], [√½, √2]?
#[inline(always)]
pub fn in_ln_kernel_domain(x: f64) -> bool {
    (std::f64::consts::FRAC_1_SQRT_2..=std::f64::consts::SQRT_2).contains(&x)
}

/// Is x in the domain of [`exp_kernel`], |x| ≤ ½ ln 2?
#[inline(always)]
pub fn in_exp_kernel_domain(x: f64) -> bool {
    x.abs() <= 0.5 * std::f64::consts::LN_2
}

/// Is x in the domain of the sin/cos [`kernels`], |x| ≤ π/4?
#[inline(always)]
pub fn in_sin_cos_kernel_domain(x: f64) -> bool {
    x.abs() <= std::f64::consts::FRAC_PI_4
}

/// The parts of fdlibm's log for a mantissa m = 1 + f in [√½, √2]: (f, ½f², s, R)
/// with s = f/(2 + f) and R the minimax polynomial in s².
#[inline(always)]
fn log_parts<T: Real>(m: T) -> (T, T, T, T) {
    let f = m - 1.0;
    let hfsq = f * f * 0.5;
    let s = f / (f + 2.0);
    let z = s * s;
    let w = z * z;
    let t1 = w * (T::splat(LG2) + w * (T::splat(LG4) + w * LG6));
    let t2 = z * (T::splat(LG1) + w * (T::splat(LG3) + w * (T::splat(LG5) + w * LG7)));
    (f, hfsq, s, t2 + t1)
}

/// fdlibm `e_log.c` for x = 1 + f in [√½, √2] (exponent k = 0): < 1 ulp.
#[inline(always)]
pub fn ln_kernel<T: Real>(x: T) -> T {
    let (f, hfsq, s, r) = log_parts(x);
    s * (hfsq + r) - hfsq + f
}

/// fdlibm `e_exp.c` for |x| ≤ ½ ln 2 (k = 0): < 1 ulp.
#[inline(always)]
pub fn exp_kernel<T: Real>(x: T) -> T {
    let t = x * x;
    let c = x - t
        * (T::splat(P1) + t * (T::splat(P2) + t * (T::splat(P3) + t * (T::splat(P4) + t * P5))));
    T::splat(1.0) - ((x * c) / (c - 2.0) - x)
}

/// ln x for any positive normal x: fdlibm `e_log.c` with its exponent reduction
/// x = 2^k·m, m ∈ [√½, √2] (< 1 ulp). Plain IEEE arithmetic, so the same bits on every
/// machine (unlike glibc's `log`, which dispatches to an FMA variant by CPU).
#[inline]
pub fn ln_normal(x: f64) -> f64 {
    let (dk, m) = ln_reduce(x);
    ln_from_parts(dk, m)
}

/// [`ln_normal`] of each lane of `x`: the reduction per lane, the polynomial on lanes
/// (lane i equals `ln_normal(x[i])` bit for bit).
#[inline(always)]
pub(crate) fn ln_normal_lanes<T: Lanes>(x: [f64; LANES]) -> T {
    let r = x.map(ln_reduce);
    ln_from_parts(T::from(r.map(|p| p.0)), T::from(r.map(|p| p.1)))
}

/// The exponent reduction of [`ln_normal`]: (k, m) with x = 2^k·m, m ∈ [√½, √2].
#[inline(always)]
fn ln_reduce(x: f64) -> (f64, f64) {
    debug_assert!(x.is_normal() && x > 0.0);
    let bits = x.to_bits();
    let mut k = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        k += 1;
    }
    (k as f64, m)
}

/// ln(2^k·m) from the reduction's k (as a float) and m.
#[inline(always)]
fn ln_from_parts<T: Real>(dk: T, m: T) -> T {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    let (f, hfsq, s, r) = log_parts(m);
    s * (hfsq + r) + dk * LN2_LO - hfsq + f + dk * LN2_HI
}

/// (sin 2πu, cos 2πu) for u ∈ [0, 1] (< 2 ulp): u is reduced by quarter turns exactly
/// (u − q/4, q = round(4u)), the remainder's angle (|x| ≤ π/4, one rounding) goes to the
/// kernels and the quadrant is applied by exact swaps and sign changes.
#[inline]
pub fn sin_cos_turns(u: f64) -> (f64, f64) {
    let q = quarter_turns(u);
    let (s, c) = kernels(turns_remainder_rad(u, q));
    apply_quarter_turns(q, s, c)
}

/// [`sin_cos_turns`] of each lane of `u`: reduction and kernels on lanes, quadrants per
/// lane (lane i equals `sin_cos_turns(u[i])` bit for bit).
#[inline(always)]
pub(crate) fn sin_cos_turns_lanes<T: Lanes>(u: [f64; LANES]) -> ([f64; LANES], [f64; LANES]) {
    let q = u.map(quarter_turns);
    let (s, c) = kernels(turns_remainder_rad(T::from(u), T::from(q)));
    let (s, c): ([f64; LANES], [f64; LANES]) = (s.into(), c.into());
    let mut out = ([0.0; LANES], [0.0; LANES]);
    for i in 0..LANES {
        (out.0[i], out.1[i]) = apply_quarter_turns(q[i], s[i], c[i]);
    }
    out
}

/// q = round(4u), the nearest whole number of quarter turns.
#[inline(always)]
fn quarter_turns(u: f64) -> f64 {
    (u * 4.0).round()
}

/// The angle of u − q/4 turns [rad] (u − q/4 is exact).
#[inline(always)]
fn turns_remainder_rad<T: Real>(u: T, q: T) -> T {
    (u - q * 0.25) * std::f64::consts::TAU
}

/// (sin, cos) of q quarter turns more than the angle of (s, c).
#[inline(always)]
fn apply_quarter_turns(q: f64, s: f64, c: f64) -> (f64, f64) {
    match q as u64 & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// ln x: [`ln_kernel`] on its domain, else the standard library's.
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    if in_ln_kernel_domain(x) {
        ln_kernel(x)
    } else {
        x.ln()
    }
}

/// eˣ: [`exp_kernel`] on its domain, else the standard library's.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    if in_exp_kernel_domain(x) {
        exp_kernel(x)
    } else {
        x.exp()
    }
}

/// (sin x, cos x), < 1 ulp from the true values.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if in_sin_cos_kernel_domain(x) {
        kernels(x)
    } else {
        x.sin_cos()
    }
}

/// The fdlibm kernels (sin x, cos x) for |x| ≤ π/4, for `f64` or lanes of it (the same
/// IEEE operations in the same order either way).
#[inline(always)]
pub fn kernels<T: Real>(x: T) -> (T, T) {
    let z = x * x;
    let w = z * z;
    // musl __sin(x, 0, 0)
    let r = T::splat(S2) + z * (T::splat(S3) + z * S4) + z * w * (T::splat(S5) + z * S6);
    let s = x + z * x * (T::splat(S1) + z * r);
    // musl __cos(x, 0)
    let r = z * (T::splat(C1) + z * (T::splat(C2) + z * C3))
        + w * w * (T::splat(C4) + z * (T::splat(C5) + z * C6));
    let hz = z * 0.5;
    let w1 = T::splat(1.0) - hz;
    let c = w1 + (((T::splat(1.0) - w1) - hz) + z * r);
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the standard library over the kernel's whole domain and beyond: at most
    /// 1 ulp apart (each is < 1 ulp from the truth, so they may differ by one rounding).
    #[test]
    fn agrees_with_std_to_one_ulp() {
        let n = 200_001;
        for k in 0..n {
            let x = -1.0 + 2.0 * k as f64 / (n - 1) as f64;
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            let ulp = |v: f64| f64::EPSILON * v.abs().max(f64::MIN_POSITIVE);
            assert!((s - s0).abs() <= ulp(s0), "sin({x}) {s} vs {s0}");
            assert!((c - c0).abs() <= ulp(c0), "cos({x}) {c} vs {c0}");
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(sin_cos(3.0), 3.0f64.sin_cos());
    }

    /// The full-range ln and the sin/cos of turns against the standard library (≤ 1 ulp
    /// and ≤ 2 ulp), over the uniforms Box–Muller sees.
    #[test]
    fn ln_normal_and_turns_agree_with_std() {
        let ulp = |v: f64| f64::EPSILON * v.abs().max(f64::MIN_POSITIVE);
        let mut x = 1.0f64;
        while x > 1e-300 {
            use std::f64::consts::{FRAC_1_SQRT_2, SQRT_2};
            // Mantissas at and either side of the reduction's threshold √2, and between.
            let below = |v: f64| f64::from_bits(v.to_bits() - 1);
            let above = |v: f64| f64::from_bits(v.to_bits() + 1);
            for m in [
                1.0,
                below(FRAC_1_SQRT_2),
                FRAC_1_SQRT_2,
                0.9,
                1.3,
                below(SQRT_2),
                SQRT_2,
                above(SQRT_2),
                1.99,
            ] {
                let v = x * m;
                assert!((ln_normal(v) - v.ln()).abs() <= ulp(v.ln()), "ln({v})");
            }
            x *= 0.37;
        }
        assert_eq!(ln_normal(1.0), 0.0);
        assert_eq!(ln_normal(2f64.powi(-53)), 2f64.powi(-53).ln());
        let n = 400_000;
        for k in 0..=n {
            let u = k as f64 / n as f64;
            let (s, c) = sin_cos_turns(u);
            let (s0, c0) = (std::f64::consts::TAU * u).sin_cos();
            // The std side rounds 2πu (≤ ½ ulp of it) and uses TAU, 2.45e-16 below 2π
            // (so 2.45e-16·u off in angle); the reduced form avoids both.
            let tol = |v: f64| 2.0 * ulp(v) + 0.5 * ulp(std::f64::consts::TAU * u) + 2.45e-16 * u;
            assert!((s - s0).abs() <= tol(s0), "sin 2π{u}: {s} vs {s0}");
            assert!((c - c0).abs() <= tol(c0), "cos 2π{u}: {c} vs {c0}");
        }
        assert_eq!(sin_cos_turns(0.0), (0.0, 1.0));
        assert_eq!(sin_cos_turns(0.25), (1.0, -0.0));
    }

    /// ln and exp kernels against the standard library over their whole domains and
    /// beyond: at most 1 ulp apart (each < 1 ulp from the truth).
    #[test]
    fn ln_exp_agree_with_std_to_one_ulp() {
        let ulp = |v: f64| f64::EPSILON * v.abs().max(f64::MIN_POSITIVE);
        let n = 400_001;
        let mut exact = 0;
        for k in 0..n {
            let x = 0.6 + 0.9 * k as f64 / (n - 1) as f64;
            let (a, b) = (ln(x), x.ln());
            assert!((a - b).abs() <= ulp(b), "ln({x}) {a} vs {b}");
            exact += (a == b) as usize;
            let y = -0.4 + 0.8 * k as f64 / (n - 1) as f64;
            let (a, b) = (exp(y), y.exp());
            assert!((a - b).abs() <= ulp(b), "exp({y}) {a} vs {b}");
        }
        // Most arguments give the very same double (the kernels are not a poor fit).
        assert!(exact > n * 9 / 10, "{exact} of {n}");
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(ln(3.0), 3.0f64.ln());
        assert_eq!(exp(1.0), 1.0f64.exp());
    }
}
