//! Dryden turbulence: seeded white noise, FDC-form forming filters (constant and
//! airspeed-varying coefficients, exact discretisation), MIL-F-8785C presets and the
//! theoretical spectra the statistics compare against; von Kármán spectra and their
//! rational shaping filters ([`von_karman`]).

pub mod cs25;
pub mod dryden;
pub mod generators;
pub mod noise;
pub mod per_step;
pub mod preset;
pub mod rotational;
pub mod spectra;
pub mod von_karman;

pub use dryden::{DrydenParams, LengthConvention, Severity};
pub use noise::{NoiseStream, Stream};
pub use preset::Preset;
pub use spectra::Axis;

/// The turbulence spectrum the filters realise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Spectrum {
    /// Dryden (rational; FDC's filters).
    #[default]
    Dryden,
    /// von Kármán, realised by the order-5 rational fit of
    /// [`crate::turbulence::von_karman`] (docs/turbulence-von-karman.md).
    VonKarman,
}

crate::names::named!(Spectrum, "spectrum" { Dryden => "dryden", VonKarman => "von-karman" });

impl Spectrum {
    /// Is it Dryden (the default, not written into specs)?
    pub fn is_dryden(&self) -> bool {
        *self == Spectrum::Dryden
    }
}
