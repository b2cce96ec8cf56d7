//! [`Real`] for `f64` and the lane types: their arithmetic from [`super::lanes`], sin and
//! cos from the fdlibm ports of [`super::trig`] (on all lanes at once where every lane is
//! in the kernels' domain).

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
use super::lanes::F64x4Avx;
use super::lanes::{F64x4, LANES};
use super::real::{Lanes, Real};

impl Real for f64 {
    #[inline(always)]
    fn splat(c: f64) -> Self {
        c
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        super::trig::sin_cos(self)
    }
    #[inline(always)]
    fn sin_cos4(a: [f64; 4]) -> [(f64, f64); 4] {
        // On [`F64x4`] (two SSE2 registers; VEX-encoded inside the model's AVX frame): a
        // nested AVX dispatch here cost more than the 256-bit registers saved.
        sin_cos4_on::<F64x4>(a)
    }
    #[inline(always)]
    fn all_lanes(self, pred: impl Fn(f64) -> bool) -> bool {
        pred(self)
    }
    #[inline(always)]
    fn map_lanes(self, f: impl Fn(f64) -> f64) -> Self {
        f(self)
    }
    #[inline(always)]
    fn gather<'a, const N: usize>(self, f: impl Fn(f64) -> &'a [f64; N]) -> [Self; N] {
        *f(self)
    }
}

/// [`Real`] for a four-lane type `$t` (its lanes in field 0): the lane-wise parts by the
/// shared helpers below, so [`F64x4`] and [`F64x4Avx`] differ only in their arithmetic.
macro_rules! lanes_real {
    ($t:ident) => {
        impl $crate::numerics::real::Real for $t {
            #[inline(always)]
            fn splat(c: f64) -> Self {
                $t([c; $crate::numerics::lanes::LANES])
            }
            #[inline(always)]
            fn sin_cos(self) -> (Self, Self) {
                lanes_sin_cos(self, self.0, $t)
            }
            #[inline(always)]
            fn all_lanes(self, pred: impl Fn(f64) -> bool) -> bool {
                self.0.iter().all(|&v| pred(v))
            }
            #[inline(always)]
            fn map_lanes(self, f: impl Fn(f64) -> f64) -> Self {
                $t(self.0.map(f))
            }
            #[inline(always)]
            fn gather<'a, const N: usize>(self, f: impl Fn(f64) -> &'a [f64; N]) -> [Self; N] {
                lanes_gather(self.0, f, $t)
            }
        }
    };
}

lanes_real!(F64x4);
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
lanes_real!(F64x4Avx);

/// sin/cos of lanes `x` (values `a`): the polynomial kernels on all lanes at once when
/// every lane is in their domain, else lane by lane (the scalar function, reduction
/// included) — lane i equals [`super::trig::sin_cos`] of `a[i]` either way.
#[inline(always)]
fn lanes_sin_cos<T: Real>(x: T, a: [f64; LANES], wrap: fn([f64; LANES]) -> T) -> (T, T) {
    if a.iter().all(|&v| super::trig::in_sin_cos_kernel_domain(v)) {
        super::trig::kernels(x)
    } else {
        let mut s = [0.0; LANES];
        let mut c = [0.0; LANES];
        for i in 0..LANES {
            (s[i], c[i]) = super::trig::sin_cos(a[i]);
        }
        (wrap(s), wrap(c))
    }
}

/// (sin, cos) of the four values `a` on the lanes of `T` (lane i: the bits of
/// [`super::trig::sin_cos`] of `a[i]`, by [`lanes_sin_cos`]).
#[inline(always)]
fn sin_cos4_on<T: Lanes>(a: [f64; LANES]) -> [(f64, f64); LANES] {
    let (s, c) = lanes_sin_cos(T::from(a), a, T::from);
    let (s, c): ([f64; LANES], [f64; LANES]) = (s.into(), c.into());
    std::array::from_fn(|i| (s[i], c[i]))
}

/// [`Real::gather`] for lanes of values `a`: the four rows, transposed.
#[inline(always)]
fn lanes_gather<'a, T, const N: usize>(
    a: [f64; LANES],
    f: impl Fn(f64) -> &'a [f64; N],
    wrap: fn([f64; LANES]) -> T,
) -> [T; N] {
    let (r0, r1, r2, r3) = (f(a[0]), f(a[1]), f(a[2]), f(a[3]));
    if std::ptr::eq(r0, r1) && std::ptr::eq(r0, r2) && std::ptr::eq(r0, r3) {
        // The usual case (the runs of a batch fly near one another): one row, broadcast.
        std::array::from_fn(|j| wrap([r0[j]; LANES]))
    } else {
        std::array::from_fn(|j| wrap([r0[j], r1[j], r2[j], r3[j]]))
    }
}
