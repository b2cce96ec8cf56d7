//! The turbulence presets users name (`none`, `oloop2`, `custom`, the MIL-F-8785C
//! severities, `cs25-design`) and their resolution into Dryden parameters at the flight
//! altitude.

use super::dryden::{DrydenParams, LengthConvention, Severity};
use crate::error::Result;

/// A turbulence setting as users name it: calm air, OLOOP2's, custom intensities and
/// lengths, or a MIL-F-8785C severity at the flight altitude.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Preset {
    /// No turbulence.
    None,
    /// OLOOP2: L = 150 m, σ = 1 m/s on every axis.
    Oloop2,
    /// The σ and L given.
    Custom,
    /// MIL-F-8785C light.
    Light,
    /// MIL-F-8785C moderate.
    Moderate,
    /// MIL-F-8785C severe.
    Severe,
    /// The FAR/CS-25 continuous-turbulence design envelope (von Kármán, L = 2 500 ft,
    /// U_σ by altitude; [`super::cs25`]).
    Cs25Design,
}

crate::names::named!(Preset, "turbulence" {
    None => "none", Oloop2 => "oloop2", Custom => "custom",
    Light => "light", Moderate => "moderate", Severe => "severe", Cs25Design => "cs25-design",
});

impl Preset {
    /// The MIL-F-8785C severity of a severity preset.
    pub fn severity(self) -> Option<Severity> {
        match self {
            Preset::Light => Some(Severity::Light),
            Preset::Moderate => Some(Severity::Moderate),
            Preset::Severe => Some(Severity::Severe),
            _ => None,
        }
    }

    /// The parameters, the convention their lengths are labelled in, and the source
    /// label (`oloop2`, `custom`, `mil-f-8785c/moderate`) — `None` for calm air.
    /// `sigma`, `length_m` and `convention` are used by `Custom`, `altitude_m` and
    /// `spectrum` by the severities (von Kármán's high-altitude length is 2500 ft).
    pub fn resolve(
        self,
        sigma: [f64; 3],
        length_m: [f64; 3],
        convention: LengthConvention,
        altitude_m: f64,
        spectrum: super::Spectrum,
    ) -> Result<Option<(DrydenParams, LengthConvention, String)>> {
        Ok(match self {
            Preset::None => None,
            Preset::Oloop2 => Some((
                DrydenParams::OLOOP2,
                LengthConvention::Mil8785c,
                "oloop2".into(),
            )),
            Preset::Custom => Some((
                DrydenParams::new(sigma, length_m, convention)?,
                convention,
                "custom".into(),
            )),
            Preset::Cs25Design => {
                if spectrum != super::Spectrum::VonKarman {
                    return Err(crate::error::Error::invalid(
                        "turbulence.preset",
                        "cs25-design is defined with the von Kármán spectrum (25.341(b)); set spectrum = \"von-karman\"",
                    ));
                }
                Some((
                    super::cs25::params(altitude_m)?,
                    LengthConvention::Mil8785c,
                    "cs25-design".into(),
                ))
            }
            p => {
                let sev = p.severity().expect("a severity preset");
                Some((
                    DrydenParams::mil_8785c_for(altitude_m, sev, spectrum)?,
                    LengthConvention::Mil8785c,
                    format!("mil-f-8785c/{}", sev.name()),
                ))
            }
        })
    }
}
