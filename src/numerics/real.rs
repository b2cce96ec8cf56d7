//! The number type of the model's equations: `f64` for one run, [`super::F64x4`] for four
//! runs evaluated together in SIMD lanes. The trait alone: the lane types are in
//! [`super::lanes`], the implementations in `impls.rs`.
//!
//! Every operation of [`super::F64x4`] is the IEEE operation of `f64` applied lane by lane (no
//! fused multiply-add, no reassociation), and what is done per lane (angle reductions,
//! table lookups) is the very same scalar code, so lane i of a batched evaluation equals
//! the scalar evaluation of run i bit for bit.

use super::lanes::LANES;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Arithmetic the model needs, for `f64` and for lanes of `f64`.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// The constant `c` in every lane.
    fn splat(c: f64) -> Self;
    /// (sin x, cos x) as [`super::trig::sin_cos`].
    fn sin_cos(self) -> (Self, Self);
    /// [`Real::sin_cos`] of four values, each the same bits as alone. For `f64` the four
    /// angles go through the kernels on SIMD lanes at once (one evaluation of the
    /// polynomials instead of four); lane types take them one after another.
    #[inline(always)]
    fn sin_cos4(a: [Self; 4]) -> [(Self, Self); 4] {
        // Written out, not `a.map(Self::sin_cos)`: `map` is not inlined into the AVX
        // frame of the lane batch, and the AVX lane operations then run out of line
        // (measured: the lane run 1.86× the instructions).
        [
            a[0].sin_cos(),
            a[1].sin_cos(),
            a[2].sin_cos(),
            a[3].sin_cos(),
        ]
    }
    /// Does `pred` hold for every lane's value?
    fn all_lanes(self, pred: impl Fn(f64) -> bool) -> bool;
    /// `f` of each lane's value.
    fn map_lanes(self, f: impl Fn(f64) -> f64) -> Self;
    /// A table lookup per lane: the row `f(v)` for each lane's value v, gathered column
    /// by column (element j holds each lane's row\[j\]).
    fn gather<'a, const N: usize>(self, f: impl Fn(f64) -> &'a [f64; N]) -> [Self; N];
}

/// A lane type the batch integrator can run on: [`F64x4`], or [`F64x4Avx`] inside
/// AVX-compiled code.
pub(crate) trait Lanes: Real + From<[f64; LANES]> + Into<[f64; LANES]> {}
impl<T: Real + From<[f64; LANES]> + Into<[f64; LANES]>> Lanes for T {}
