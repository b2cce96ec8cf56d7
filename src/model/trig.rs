//! sin/cos for the model's hot path.
//!
//! On |x| ≤ π/4 — where α, β, θ, φ live in all but extreme manoeuvres — the minimax
//! kernels of fdlibm/musl (`__sin`, `__cos`, Sun Microsystems 1993, error < 1 ulp) are
//! evaluated inline; elsewhere the standard library's correctly reduced functions are
//! used. glibc's `sincos` spent ~73 instructions per call on dispatch and reduction
//! that these arguments never need.

// Coefficients are written exactly as published in fdlibm (k_sin.c, k_cos.c).
#![allow(clippy::excessive_precision)]

use super::real::Real;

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

/// (sin x, cos x), < 1 ulp from the true values.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= std::f64::consts::FRAC_PI_4 {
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
}
