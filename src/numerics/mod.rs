//! The shared numerics below the model, the integrators and the turbulence: the number
//! type of the equations ([`Real`]: `f64` or SIMD lanes), the lane types and the one
//! AVX dispatch ([`lanes`]), and the fdlibm ports that make every lane's sin, cos, exp
//! and ln the same bits as the scalar call ([`trig`]).
//!
//! Imports run one way inside: `real` (the trait) ← `trig` (kernels generic over it) ←
//! `impls` (the trait for `f64` and the lanes, sin/cos by `trig`); `lanes` below all.

mod impls;
pub mod lanes;
pub mod real;
pub mod trig;

pub(crate) use lanes::{avx_or_portable, avx_or_portable_on, F64x4Avx};
pub use lanes::{F64x4, LANES};
pub(crate) use real::Lanes;
pub use real::Real;
