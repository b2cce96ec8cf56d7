//! The lane types: [`F64x4`] (four `f64` runs in lockstep) and, inside code compiled
//! with AVX, `F64x4Avx`; their lane-wise IEEE operations and the crate's one CPU
//! dispatch (`avx_or_portable`). [`super::real::Real`] for them is in `impls.rs`.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Number of lanes of [`F64x4`].
pub const LANES: usize = 4;

/// Four `f64` lanes (four runs in lockstep).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; LANES]);

// x86-64 built with AVX (e.g. RUSTFLAGS="-C target-cpu=native"): one 256-bit register
// per F64x4. Plain x86-64: two SSE2 registers (SSE2 is part of the baseline, so no
// run-time detection is needed). Elsewhere: per-lane arithmetic. The same IEEE
// operations in every case (no FMA: Rust never contracts a*b + c on its own).
#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
mod simd {
    use super::F64x4;
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_div_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd,
        _mm256_storeu_pd, _mm256_sub_pd,
    };

    #[inline(always)]
    fn load(a: &F64x4) -> __m256d {
        // SAFETY: the pointer addresses the 4 initialised f64 of the array.
        unsafe { _mm256_loadu_pd(a.0.as_ptr()) }
    }

    #[inline(always)]
    fn store(v: __m256d) -> F64x4 {
        let mut out = [0.0; 4];
        // SAFETY: the pointer addresses the 4 f64 of `out`.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        F64x4(out)
    }

    macro_rules! op {
        ($name:ident, $name_s:ident, $intr:ident) => {
            #[inline(always)]
            pub fn $name(a: F64x4, b: F64x4) -> F64x4 {
                // SAFETY: AVX is enabled for this build (cfg above).
                store(unsafe { $intr(load(&a), load(&b)) })
            }
            #[inline(always)]
            pub fn $name_s(a: F64x4, b: f64) -> F64x4 {
                // SAFETY: AVX is enabled for this build (cfg above).
                store(unsafe { $intr(load(&a), _mm256_set1_pd(b)) })
            }
        };
    }
    op!(add, add_s, _mm256_add_pd);
    op!(sub, sub_s, _mm256_sub_pd);
    op!(mul, mul_s, _mm256_mul_pd);
    op!(div, div_s, _mm256_div_pd);
}

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
mod simd {
    use super::F64x4;
    use std::arch::x86_64::{
        __m128d, _mm_add_pd, _mm_div_pd, _mm_loadu_pd, _mm_mul_pd, _mm_set1_pd, _mm_storeu_pd,
        _mm_sub_pd,
    };

    #[inline(always)]
    pub fn split(a: &F64x4) -> (__m128d, __m128d) {
        // SAFETY: the pointers address 2 + 2 initialised f64 of the array.
        unsafe {
            (
                _mm_loadu_pd(a.0.as_ptr()),
                _mm_loadu_pd(a.0.as_ptr().add(2)),
            )
        }
    }

    #[inline(always)]
    pub fn join(lo: __m128d, hi: __m128d) -> F64x4 {
        let mut out = [0.0; 4];
        // SAFETY: the pointers address 2 + 2 f64 of `out`.
        unsafe {
            _mm_storeu_pd(out.as_mut_ptr(), lo);
            _mm_storeu_pd(out.as_mut_ptr().add(2), hi);
        }
        F64x4(out)
    }

    macro_rules! op {
        ($name:ident, $name_s:ident, $intr:ident) => {
            #[inline(always)]
            pub fn $name(a: F64x4, b: F64x4) -> F64x4 {
                let ((a0, a1), (b0, b1)) = (split(&a), split(&b));
                // SAFETY: SSE2 is part of the x86-64 baseline target.
                unsafe { join($intr(a0, b0), $intr(a1, b1)) }
            }
            #[inline(always)]
            pub fn $name_s(a: F64x4, b: f64) -> F64x4 {
                let (a0, a1) = split(&a);
                // SAFETY: SSE2 is part of the x86-64 baseline target.
                unsafe {
                    let b = _mm_set1_pd(b);
                    join($intr(a0, b), $intr(a1, b))
                }
            }
        };
    }
    op!(add, add_s, _mm_add_pd);
    op!(sub, sub_s, _mm_sub_pd);
    op!(mul, mul_s, _mm_mul_pd);
    op!(div, div_s, _mm_div_pd);
}

#[cfg(not(target_arch = "x86_64"))]
mod simd {
    use super::F64x4;
    macro_rules! op {
        ($name:ident, $name_s:ident, $op:tt) => {
            #[inline(always)]
            pub fn $name(a: F64x4, b: F64x4) -> F64x4 {
                let (a, b) = (a.0, b.0);
                F64x4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
            #[inline(always)]
            pub fn $name_s(a: F64x4, b: f64) -> F64x4 {
                let a = a.0;
                F64x4([a[0] $op b, a[1] $op b, a[2] $op b, a[3] $op b])
            }
        };
    }
    op!(add, add_s, +);
    op!(sub, sub_s, -);
    op!(mul, mul_s, *);
    op!(div, div_s, /);
}

macro_rules! lanewise {
    ($tr:ident, $f:ident, $f_s:ident) => {
        impl $tr for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, o: F64x4) -> F64x4 {
                simd::$f(self, o)
            }
        }
        impl $tr<f64> for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, o: f64) -> F64x4 {
                simd::$f_s(self, o)
            }
        }
    };
}
lanewise!(Add, add, add_s);
lanewise!(Sub, sub, sub_s);
lanewise!(Mul, mul, mul_s);
lanewise!(Div, div, div_s);

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        let a = self.0;
        F64x4([-a[0], -a[1], -a[2], -a[3]])
    }
}

/// Four `f64` lanes whose operations are single AVX (256-bit) instructions, for the
/// model's hot path on CPUs that have AVX when the build does not assume it.
///
/// Only code compiled with AVX enabled may use this type: a
/// `#[target_feature(enable = "avx")]` function, entered after run-time detection
/// ([`avx_available`]), into which the generic model code is inlined. The results are
/// those of [`F64x4`] bit for bit (the same IEEE operations, wider registers).
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct F64x4Avx(pub(crate) [f64; LANES]);

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
impl From<F64x4Avx> for [f64; LANES] {
    #[inline(always)]
    fn from(v: F64x4Avx) -> Self {
        v.0
    }
}

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
impl From<[f64; LANES]> for F64x4Avx {
    #[inline(always)]
    fn from(a: [f64; LANES]) -> Self {
        F64x4Avx(a)
    }
}

/// Does this CPU have AVX (so that [`F64x4Avx`] code may run)? Decided once per process
/// and cached. The environment variable `BEAVER_MC_NO_AVX` (any value) forces the
/// portable SSE2 path, so that a machine with AVX can test what a machine without it runs
/// (a build that assumes AVX, e.g. `-C target-cpu=native`, has no such path and no switch).
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
#[inline(always)]
pub(crate) fn avx_available() -> bool {
    static AVX: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX.get_or_init(|| {
        std::env::var_os("BEAVER_MC_NO_AVX").is_none() && std::arch::is_x86_feature_detected!("avx")
    })
}

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
mod avx_ops {
    use super::{F64x4Avx, LANES};
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_div_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd,
        _mm256_storeu_pd, _mm256_sub_pd,
    };
    use std::ops::{Add, Div, Mul, Neg, Sub};

    #[target_feature(enable = "avx")]
    #[inline]
    fn load(a: &F64x4Avx) -> __m256d {
        // SAFETY: the pointer addresses the 4 initialised f64 of the array.
        unsafe { _mm256_loadu_pd(a.0.as_ptr()) }
    }

    #[target_feature(enable = "avx")]
    #[inline]
    fn store(v: __m256d) -> F64x4Avx {
        let mut out = [0.0; LANES];
        // SAFETY: the pointer addresses the 4 f64 of `out`.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        F64x4Avx(out)
    }

    macro_rules! op {
        ($tr:ident, $f:ident, $vv:ident, $vs:ident, $intr:ident) => {
            #[target_feature(enable = "avx")]
            #[inline]
            fn $vv(a: F64x4Avx, b: F64x4Avx) -> F64x4Avx {
                store($intr(load(&a), load(&b)))
            }
            #[target_feature(enable = "avx")]
            #[inline]
            fn $vs(a: F64x4Avx, b: f64) -> F64x4Avx {
                store($intr(load(&a), _mm256_set1_pd(b)))
            }
            impl $tr for F64x4Avx {
                type Output = F64x4Avx;
                #[inline(always)]
                fn $f(self, o: F64x4Avx) -> F64x4Avx {
                    // SAFETY: values of this type exist only in code entered after
                    // AVX was detected (see the type's documentation).
                    unsafe { $vv(self, o) }
                }
            }
            impl $tr<f64> for F64x4Avx {
                type Output = F64x4Avx;
                #[inline(always)]
                fn $f(self, o: f64) -> F64x4Avx {
                    // SAFETY: as above.
                    unsafe { $vs(self, o) }
                }
            }
        };
    }
    op!(Add, add, add_vv, add_vs, _mm256_add_pd);
    op!(Sub, sub, sub_vv, sub_vs, _mm256_sub_pd);
    op!(Mul, mul, mul_vv, mul_vs, _mm256_mul_pd);
    op!(Div, div, div_vv, div_vs, _mm256_div_pd);

    impl Neg for F64x4Avx {
        type Output = F64x4Avx;
        #[inline(always)]
        fn neg(self) -> F64x4Avx {
            let a = self.0;
            F64x4Avx([-a[0], -a[1], -a[2], -a[3]])
        }
    }
}

impl From<F64x4> for [f64; LANES] {
    #[inline(always)]
    fn from(v: F64x4) -> Self {
        v.0
    }
}

impl From<[f64; LANES]> for F64x4 {
    #[inline(always)]
    fn from(a: [f64; LANES]) -> Self {
        F64x4(a)
    }
}

/// Outside builds that can detect AVX at run time (a build that assumes AVX, or another
/// architecture), the AVX lane type is [`F64x4`] itself: code written for both paths
/// compiles everywhere, and [`avx_or_portable`] always takes the portable one.
#[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx"))))]
pub(crate) type F64x4Avx = F64x4;

/// The one CPU dispatch of the crate: `avx()` compiled with AVX enabled when this
/// build can detect AVX at run time and the CPU has it ([`avx_available`]), else
/// `portable()`. Both closures must compute the same IEEE operations (the physics is
/// generic over the lane type, so they do). Mark both closures `#[inline(always)]`:
/// the AVX one is then inlined into the AVX-compiled frame, and with it the generic code
/// it calls (an un-inlined closure would be compiled for SSE2 and call every AVX lane
/// operation out of line — measured 4.5× the instructions of the lane run). Physics and
/// driver code call this and hold no `cfg(target_feature)` or `unsafe` of their own.
#[inline(always)]
pub(crate) fn avx_or_portable<R>(avx: impl FnOnce() -> R, portable: impl FnOnce() -> R) -> R {
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
    if avx_available() {
        // SAFETY: the CPU has AVX (run-time detection, cached).
        return unsafe { with_avx(avx) };
    }
    #[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx"))))]
    drop(avx);
    portable()
}

/// [`avx_or_portable`] with an argument handed to the closure that runs, e.g. the
/// `&mut` of an output written in place (two closures cannot both capture it). Mark
/// both closures `#[inline(always)]`, as there.
#[inline(always)]
pub(crate) fn avx_or_portable_on<A, R>(
    arg: A,
    avx: impl FnOnce(A) -> R,
    portable: impl FnOnce(A) -> R,
) -> R {
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
    if avx_available() {
        // SAFETY: the CPU has AVX (run-time detection, cached).
        return unsafe {
            with_avx(
                #[inline(always)]
                || avx(arg),
            )
        };
    }
    #[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx"))))]
    drop(avx);
    portable(arg)
}

/// `f` inlined into a frame compiled with AVX enabled.
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
#[target_feature(enable = "avx")]
unsafe fn with_avx<R>(f: impl FnOnce() -> R) -> R {
    f()
}
