//! sin/cos, ln, exp and asin for the model, the recorder and the noise: fdlibm's
//! algorithms (Sun Microsystems 1993, as in musl), each < 1 ulp, in plain IEEE
//! arithmetic — so the same bits on every machine. (glibc's own functions dispatch to
//! FMA variants by CPU at run time and may differ in the last bit between nodes; tested
//! here against Java's `StrictMath`, which is specified as fdlibm bit for bit.)
//!
//! On |x| ≤ π/4 — where α, β, θ, φ live in all but extreme manoeuvres — the minimax
//! kernels (`__sin`, `__cos`) are evaluated inline, vectorisable across SIMD lanes;
//! beyond, the angle is reduced by multiples of π/2 (`__rem_pio2`, Cody–Waite in up to
//! three rounds) and the kernels take the reduction's tail. glibc's `sincos` spent ~73
//! instructions per call on dispatch and reduction that the small angles never need.
//!
//! ln and exp (the density table's nodes and the formula off its grid,
//! `model::atmosphere`; ln also in the noise transform): on the primary ranges of
//! `e_log.c` (x ∈ [√½, √2], no exponent reduction) and `e_exp.c` (|x| ≤ ½ ln 2, no
//! reduction) the polynomial kernels are evaluated inline, else the same functions with
//! their reductions. Only where no flyable state leads (angles beyond 10⁶ rad, exp beyond
//! ±700, ln of 0, negatives or subnormals) is the standard library called.

// Coefficients are written exactly as published in fdlibm (k_sin.c, k_cos.c).
#![allow(clippy::excessive_precision)]

use super::lanes::LANES;
use super::real::{Lanes, Real};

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
    match q as i64 & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// ln x: [`ln_kernel`] on its domain, [`ln_normal`] (the same function with exponent
/// reduction) for other positive normal x; the standard library's only where the result
/// is ±∞ or NaN or x is subnormal (no flyable state).
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    if in_ln_kernel_domain(x) {
        ln_kernel(x)
    } else {
        ln_outside(x)
    }
}

#[cold]
#[inline(never)]
fn ln_outside(x: f64) -> f64 {
    if x.is_normal() && x > 0.0 {
        ln_normal(x)
    } else {
        x.ln()
    }
}

/// eˣ: [`exp_kernel`] on its domain, fdlibm's `e_exp.c` with its reduction
/// x = k·ln 2 + r for |x| ≤ 700; the standard library's beyond (results below 1e-304 or
/// above 1e304: no flyable state).
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    if in_exp_kernel_domain(x) {
        exp_kernel(x)
    } else {
        exp_outside(x)
    }
}

#[cold]
#[inline(never)]
fn exp_outside(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    // fdlibm's invln2 (0x3ff71547_652b82fe) is the std constant.
    const INV_LN2: f64 = std::f64::consts::LOG2_E;
    if x.abs() > 700.0 || x.is_nan() {
        return x.exp();
    }
    let k = if x.abs() < 1.5 * std::f64::consts::LN_2 {
        // fdlibm: |x| < 1.5 ln 2 → k = ±1.
        if x < 0.0 {
            -1.0
        } else {
            1.0
        }
    } else {
        (INV_LN2 * x + if x < 0.0 { -0.5 } else { 0.5 }).trunc()
    };
    // k·LN2_HI is exact (LN2_HI has 32 significant bits, |k| < 2^11).
    let (hi, lo) = (x - k * LN2_HI, k * LN2_LO);
    let r = hi - lo;
    let t = r * r;
    let c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))));
    let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // y·2^k by the exponent field (y ≈ 1, |k| ≤ 1010: stays normal).
    f64::from_bits((y.to_bits() as i64 + ((k as i64) << 52)) as u64)
}

/// (sin x, cos x), < 1 ulp from the true values: the [`kernels`] on |x| ≤ π/4, else
/// fdlibm's reduction by multiples of π/2 (Cody–Waite, `__rem_pio2` medium case, for
/// |x| < 2^20·π/2) and the kernels with the reduction's tail; the standard library's
/// only beyond (angles of over 10^6 rad: no flyable state).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if in_sin_cos_kernel_domain(x) {
        kernels(x)
    } else {
        sin_cos_outside(x)
    }
}

#[cold]
#[inline(never)]
fn sin_cos_outside(x: f64) -> (f64, f64) {
    match rem_pio2(x) {
        Some((n, y0, y1)) => {
            let (s, c) = (sin_tail(y0, y1), cos_tail(y0, y1));
            apply_quarter_turns(n, s, c)
        }
        None => x.sin_cos(),
    }
}

/// fdlibm/musl `__rem_pio2`, medium case: x = n·π/2 + (y0 + y1), |y0 + y1| ≤ π/4
/// (about), for finite |x| < 2^20·π/2; `None` beyond.
fn rem_pio2(x: f64) -> Option<(f64, f64, f64)> {
    // fdlibm's invpio2 (0x3fe45f30_6dc9c883) is the std constant.
    const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
    const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
    const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
    const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
    const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
    const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
    const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;
    if x.is_nan() || x.abs() >= 1_647_099.0 {
        return None; // 2^20·π/2 ≈ 1 647 099.3; also NaN and ±∞
    }
    let biased_exp = |v: f64| ((v.to_bits() >> 52) & 0x7ff) as i64;
    // (musl moves n by one when r − w leaves [−π/4, π/4]; that happens only under
    // directed rounding, never in Rust's round-to-nearest.)
    let fnn = (x * INV_PIO2).round_ties_even();
    let mut r = x - fnn * PIO2_1;
    let mut w = fnn * PIO2_1T; // good to 85 bits
    let mut y0 = r - w;
    let ex = biased_exp(x);
    // A 2nd round (good to 118 bits) when more than 16 bits cancelled, a 3rd (151 bits,
    // all cases) when more than 49: each with the next pieces of π/2.
    for (p, pt, lost) in [(PIO2_2, PIO2_2T, 16), (PIO2_3, PIO2_3T, 49)] {
        if ex - biased_exp(y0) <= lost {
            break;
        }
        let t = r;
        w = fnn * p;
        r = t - w;
        w = fnn * pt - ((t - r) - w);
        y0 = r - w;
    }
    let y1 = (r - y0) - w;
    Some((fnn, y0, y1))
}

/// musl `__sin(x, y, 1)`: sin(x + y) for |x| ≤ π/4, y the tail of x.
fn sin_tail(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// musl `__cos(x, y)`: cos(x + y) for |x| ≤ π/4, y the tail of x.
fn cos_tail(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// asin x for x ∈ [−1, 1] (NaN otherwise): fdlibm `e_asin.c` (< 1 ulp), plain IEEE
/// arithmetic (the C library's asin dispatches to an FMA variant by CPU).
pub fn asin(x: f64) -> f64 {
    // fdlibm's pio2_hi and pio4_hi are the std constants (0x3ff921fb_54442d18, …).
    const PIO2_HI: f64 = std::f64::consts::FRAC_PI_2;
    const PIO2_LO: f64 = 6.123_233_995_736_766_035_87e-17;
    const PIO4_HI: f64 = std::f64::consts::FRAC_PI_4;
    const PS0: f64 = 1.666_666_666_666_666_574_15e-1;
    const PS1: f64 = -3.255_658_186_224_009_154_05e-1;
    const PS2: f64 = 2.012_125_321_348_629_258_81e-1;
    const PS3: f64 = -4.005_553_450_067_941_140_27e-2;
    const PS4: f64 = 7.915_349_942_898_145_321_76e-4;
    const PS5: f64 = 3.479_331_075_960_211_675_70e-5;
    const QS1: f64 = -2.403_394_911_734_414_218_78;
    const QS2: f64 = 2.020_945_760_233_505_694_71;
    const QS3: f64 = -6.882_839_716_054_532_930_30e-1;
    const QS4: f64 = 7.703_815_055_590_193_527_91e-2;
    let rat = |t: f64| {
        let p = t * (PS0 + t * (PS1 + t * (PS2 + t * (PS3 + t * (PS4 + t * PS5)))));
        let q = 1.0 + t * (QS1 + t * (QS2 + t * (QS3 + t * QS4)));
        (p, q)
    };
    let a = x.abs();
    if a >= 1.0 || a.is_nan() {
        return if a == 1.0 {
            x * PIO2_HI + x * PIO2_LO
        } else {
            f64::NAN // |x| > 1 or NaN
        };
    }
    if a < 0.5 {
        if a < 2f64.powi(-27) {
            return x;
        }
        let (p, q) = rat(x * x);
        return x + x * (p / q);
    }
    let w = 1.0 - a;
    let t = w * 0.5;
    let (p, q) = rat(t);
    let s = t.sqrt();
    let r = if a >= f64::from_bits(0x3fef_3333_0000_0000) {
        // |x| ≥ 0.975 (fdlibm's high-word threshold)
        let w = p / q;
        PIO2_HI - (2.0 * (s + s * w) - PIO2_LO)
    } else {
        let w = f64::from_bits(s.to_bits() & 0xffff_ffff_0000_0000);
        let c = (t - w * w) / (s + w);
        let r = p / q;
        let p = 2.0 * s * r - (PIO2_LO - 2.0 * c);
        let q = PIO4_HI - 2.0 * w;
        PIO4_HI - (p - q)
    };
    if x > 0.0 {
        r
    } else {
        -r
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
    }

    /// The functions outside the kernels' domains (own reductions, no C library) and
    /// asin against the standard library: each side < 1 ulp from the truth (fdlibm's
    /// and glibc's documented bounds), so they differ by < 2 ulp; most give the same
    /// double.
    #[test]
    fn reductions_and_asin_agree_with_std() {
        let ulp = |v: f64| f64::EPSILON * v.abs().max(f64::MIN_POSITIVE);
        let (mut n, mut same) = (0usize, 0usize);
        let mut check = |what: &str, x: f64, a: f64, b: f64, abs_floor: f64| {
            assert!(
                (a - b).abs() <= 2.0 * ulp(b).max(abs_floor),
                "{what}({x}): {a} vs {b}"
            );
            n += 1;
            same += (a.to_bits() == b.to_bits()) as usize;
        };
        // sin/cos: up to 1e5 rad, and near multiples of π/2 (cancellation: the 2nd and
        // 3rd reduction rounds), where the result's ulp is tiny but the absolute error
        // of both sides is bounded by an ulp of the reduced argument's scale.
        let m = 200_000;
        for k in 0..=m {
            let x = -60.0 + 120.0 * k as f64 / m as f64;
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            check("sin", x, s, s0, 0.0);
            check("cos", x, c, c0, 0.0);
        }
        for j in 1..2000 {
            for x in [j as f64 * 51.3, j as f64 * std::f64::consts::FRAC_PI_2] {
                let (s, c) = sin_cos(x);
                let (s0, c0) = x.sin_cos();
                // Near a multiple of π/2 the result is tiny; both are within an ulp of
                // the true value relative to the reduced argument (≥ 1e-17 here).
                check("sin", x, s, s0, 1e-32);
                check("cos", x, c, c0, 1e-32);
            }
        }
        // exp over its whole reduced range.
        for k in 0..=m {
            let y = -700.0 + 1400.0 * k as f64 / m as f64;
            check("exp", y, exp(y), y.exp(), 0.0);
        }
        // ln over many decades.
        let mut x = 1e-300;
        while x < 1e300 {
            check("ln", x, ln(x), x.ln(), 0.0);
            x *= 1.013;
        }
        // asin over [−1, 1], dense at the branch points 0.5 and 0.975 and near ±1.
        for k in 0..=m {
            let u = -1.0 + 2.0 * k as f64 / m as f64;
            check("asin", u, asin(u), u.asin(), 0.0);
        }
        for v in [0.5, 0.975, 1.0 - 1e-9, 1.0, 1e-9, 2f64.powi(-28)] {
            for x in [v, -v, f64::from_bits(v.to_bits() - 1)] {
                check("asin", x, asin(x), x.asin(), 0.0);
            }
        }
        assert!(asin(1.5).is_nan() && asin(f64::NAN).is_nan());
        assert!(same > n * 8 / 10, "{same} of {n} identical");
    }

    /// An independent implementation of the same algorithms: Java's `StrictMath`, which
    /// its specification requires to return fdlibm's results bit for bit (values printed
    /// by OpenJDK 17 `StrictMath.sin/cos/exp/log/asin`; e.g. exp(1) = 2.7182818284590455,
    /// fdlibm's famous one ulp above e).
    #[test]
    fn equal_to_fdlibm_as_java_strictmath() {
        #[rustfmt::skip]
        let table: &[(&str, u64, u64)] = &[
        ("sin", 0xc04e000000000000, 0x3fd382046846e0c2),
        ("cos", 0xc04e000000000000, 0xbfee7a2ac9656853),
        ("sin", 0xc008000000000000, 0xbfc210386db6d55b),
        ("cos", 0xc008000000000000, 0xbfefae04be85e5d2),
        ("sin", 0xbff0000000000000, 0xbfeaed548f090cee),
        ("cos", 0xbff0000000000000, 0x3fe14a280fb5068c),
        ("sin", 0x3fe999999999999a, 0x3fe6f494c2bffecd),
        ("cos", 0x3fe999999999999a, 0x3fe64b6bde719865),
        ("sin", 0x3ff0000000000000, 0x3feaed548f090cee),
        ("cos", 0x3ff0000000000000, 0x3fe14a280fb5068c),
        ("sin", 0x4004000000000000, 0x3fe326af0dcfcab0),
        ("cos", 0x4004000000000000, 0xbfe9a2f7ef858b7d),
        ("sin", 0x400921fb54442d18, 0x3ca1a62633145c07),
        ("cos", 0x400921fb54442d18, 0xbff0000000000000),
        ("sin", 0x4012d97c7f3321d2, 0xbff0000000000000),
        ("cos", 0x4012d97c7f3321d2, 0xbcaa79394c9e8a0a),
        ("sin", 0x4024000000000000, 0xbfe1689ef5f34f52),
        ("cos", 0x4024000000000000, 0xbfead9ac890c6b1f),
        ("sin", 0x4049a66666666666, 0x3feb81f94eb62e02),
        ("cos", 0x4049a66666666666, 0x3fe059a05a7105bc),
        ("sin", 0x4059000000000000, 0xbfe03425b78c4db8),
        ("cos", 0x4059000000000000, 0x3feb981dbf665fdf),
        ("sin", 0x408f440000000000, 0x3fefd948c50a7a0d),
        ("cos", 0x408f440000000000, 0x3fb8dbff75eb664f),
        ("sin", 0x40c81cd6c8b43958, 0xbfe687d5890974a5),
        ("cos", 0x40c81cd6c8b43958, 0x3fe6b94c3bbe24b8),
        ("sin", 0x41032cbd0fba43a8, 0x3daaa8ecfb27878a),
        ("cos", 0x41032cbd0fba43a8, 0x3ff0000000000000),
        ("exp", 0xc085e00000000000, 0xd14f2b0fb9307f),
        ("exp", 0xc059200000000000, 0x36e01a0e5643644f),
        ("exp", 0xbff3333333333333, 0x3fd346c4167a12de),
        ("exp", 0xbfe0000000000000, 0x3fe368b2fc6f960a),
        ("exp", 0x3fd999999999999a, 0x3ff7de8392fbbfe0),
        ("exp", 0x3fe6666666666666, 0x40001c2a61268987),
        ("exp", 0x3ff0000000000000, 0x4005bf0a8b14576a),
        ("exp", 0x4000000000000000, 0x401d8e64b8d4ddae),
        ("exp", 0x4024000000000000, 0x40d5829dcf950560),
        ("exp", 0x40562ccccccccccd, 0x47ef4705bbffae5c),
        ("exp", 0x4085df3333333333, 0x7f0ac3c2d2582f8f),
        ("ln", 0x1a56e1fc2f8f359, 0xc085963447f87fb5),
        ("ln", 0x10000000000000, 0xc086232bdd7abcd2),
        ("ln", 0x3ee4f8b588e368f1, 0xc027069e2aa2aa5b),
        ("ln", 0x3fd3333333333333, 0xbff34378fcbda721),
        ("ln", 0x3fe0000000000000, 0xbfe62e42fefa39ef),
        ("ln", 0x3ff8000000000000, 0x3fd9f323ecbf984c),
        ("ln", 0x4000000000000000, 0x3fe62e42fefa39ef),
        ("ln", 0x4024000000000000, 0x40026bb1bbb55516),
        ("ln", 0x4202a05f20000000, 0x4037069e2aa2aa5b),
        ("ln", 0x7e37e43c8800759c, 0x4085963447f87fb5),
        ("asin", 0xbff0000000000000, 0xbff921fb54442d18),
        ("asin", 0xbfefae147ae147ae, 0xbff6de3c6f33d51d),
        ("asin", 0xbfef333333333333, 0xbff58c2b5ce0c3e5),
        ("asin", 0xbfe3333333333333, 0xbfe4978fa3269ee1),
        ("asin", 0xbfe0000000000000, 0xbfe0c152382d7366),
        ("asin", 0xbfd3333333333333, 0xbfd380159e14f6ff),
        ("asin", 0x3e112e0be826d695, 0x3e112e0be826d695),
        ("asin", 0x3fb999999999999a, 0x3fb9a49276037884),
        ("asin", 0x3fdffffff543388f, 0x3fe0c15231fa7144),
        ("asin", 0x3fe0000000000000, 0x3fe0c152382d7366),
        ("asin", 0x3fe6666666666666, 0x3fe8d00e692afd95),
        ("asin", 0x3fef2b020c49ba5e, 0x3ff579ea14c91a41),
        ("asin", 0x3fef333333333333, 0x3ff58c2b5ce0c3e5),
        ("asin", 0x3fefff2e48e8a71e, 0x3ff8e80e1a01556a),
        ("asin", 0x3ff0000000000000, 0x3ff921fb54442d18),
        ];
        let mut differ = Vec::new();
        for &(f, x, want) in table {
            let x = f64::from_bits(x);
            let got = match f {
                "sin" => sin_cos(x).0,
                "cos" => sin_cos(x).1,
                "exp" => exp(x),
                "ln" => ln(x),
                "asin" => asin(x),
                _ => unreachable!(),
            };
            if got.to_bits() != want {
                differ.push(format!("{f}({x}) = {got}, fdlibm {}", f64::from_bits(want)));
            }
        }
        assert!(differ.is_empty(), "{differ:#?}");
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
    }
}
