//! Dryden turbulence: seeded white noise, FDC-form forming filters (constant and
//! airspeed-varying coefficients, exact discretisation), MIL-F-8785C presets and the
//! theoretical spectra the statistics compare against.

pub mod dryden;
pub mod noise;
pub mod per_step;
pub mod spectra;
pub mod von_karman;

pub use dryden::{DrydenParams, LengthConvention, Preset, Severity};
pub use noise::{NoiseStream, Stream};
pub use spectra::Axis;
