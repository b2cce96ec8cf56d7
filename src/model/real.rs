//! The number type of the model's equations: `f64` for one run, [`F64x4`] for four runs
//! evaluated together in SIMD lanes.
//!
//! Every operation of [`F64x4`] is the IEEE operation of `f64` applied lane by lane (no
//! fused multiply-add, no reassociation), and the transcendental functions call the very
//! same scalar code per lane, so lane i of a batched evaluation equals the scalar
//! evaluation of run i bit for bit.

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
    /// Natural logarithm (the standard library's, per lane).
    fn ln(self) -> Self;
    /// Exponential (the standard library's, per lane).
    fn exp(self) -> Self;
}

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
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
}

/// Number of lanes of [`F64x4`].
pub const LANES: usize = 4;

/// Four `f64` lanes (four runs in lockstep).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; LANES]);

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, o: F64x4) -> F64x4 {
                let (a, b) = (self.0, o.0);
                F64x4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
        impl $tr<f64> for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, o: f64) -> F64x4 {
                let a = self.0;
                F64x4([a[0] $op o, a[1] $op o, a[2] $op o, a[3] $op o])
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        let a = self.0;
        F64x4([-a[0], -a[1], -a[2], -a[3]])
    }
}

impl F64x4 {
    /// Apply a scalar function per lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> F64x4 {
        let a = self.0;
        F64x4([f(a[0]), f(a[1]), f(a[2]), f(a[3])])
    }
}

impl Real for F64x4 {
    #[inline(always)]
    fn splat(c: f64) -> Self {
        F64x4([c; LANES])
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        // The kernels are polynomials: evaluated on all lanes at once when every lane is
        // in their domain, else lane by lane (the scalar function, reduction included).
        if self
            .0
            .iter()
            .all(|x| x.abs() <= std::f64::consts::FRAC_PI_4)
        {
            super::trig::kernels(self)
        } else {
            let mut s = [0.0; LANES];
            let mut c = [0.0; LANES];
            for i in 0..LANES {
                (s[i], c[i]) = super::trig::sin_cos(self.0[i]);
            }
            (F64x4(s), F64x4(c))
        }
    }
    #[inline(always)]
    fn ln(self) -> Self {
        self.map(f64::ln)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        self.map(f64::exp)
    }
}
