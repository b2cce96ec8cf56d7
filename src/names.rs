//! Every name a user writes for an enumerated setting — in a campaign file, on the
//! command line, in a dataset column — and its one conversion to and from the enum.
//! Campaign expansion and the CLI both parse through [`Named`], so a value means the
//! same everywhere and is refused with the same message.

use crate::error::{Error, Result};

/// An enumerated setting with user-facing names.
pub trait Named: Sized + Copy + 'static {
    /// Every value, in documentation order.
    const ALL: &'static [Self];
    /// The user-facing name of the value.
    fn name(self) -> &'static str;
    /// The value called `s`; errors list the names (`what` names the setting).
    fn from_name(what: &str, s: &str) -> Result<Self> {
        Self::ALL
            .iter()
            .copied()
            .find(|v| v.name() == s)
            .ok_or_else(|| {
                Error::invalid(
                    what,
                    format!(
                        "unknown value '{s}', expected one of {}",
                        Self::ALL
                            .iter()
                            .map(|v| v.name())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })
    }
}

/// Serialise a value as its user-facing name (serde `serialize_with`), so outputs spell
/// it as users write it.
pub fn serialize_name<T: Named, S: serde::Serializer>(
    v: &T,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(v.name())
}

/// Implements [`Named`], `FromStr` and `Display` for an enum from its name table.
macro_rules! named {
    ($t:ty, $what:literal { $($v:ident => $n:literal),* $(,)? }) => {
        impl $crate::names::Named for $t {
            const ALL: &'static [Self] = &[$(<$t>::$v),*];
            fn name(self) -> &'static str {
                match self { $(<$t>::$v => $n),* }
            }
        }
        impl $t {
            /// The user-facing name (campaign files, CLI, dataset columns).
            pub fn name(self) -> &'static str {
                $crate::names::Named::name(self)
            }
        }
        impl std::str::FromStr for $t {
            type Err = $crate::error::Error;
            fn from_str(s: &str) -> $crate::error::Result<Self> {
                <$t as $crate::names::Named>::from_name($what, s)
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                // `pad`, so a width in a format string is honoured.
                f.pad($crate::names::Named::name(*self))
            }
        }
    };
}

use crate::integrate::{Method, MinStepPolicy};
use crate::sim::{FilterStart, FilterVariant, ModelKind, NoiseMode};
use crate::turbulence::Spectrum;
use crate::turbulence::{LengthConvention, Preset, Severity};

named!(FilterVariant, "filter" {
    Constant => "constant", Varying => "varying", Discrete => "discrete",
    Hdbk1797Discrete => "hdbk-1797-discrete", JsbsimTustin => "jsbsim-tustin",
    ForwardEuler => "forward-euler",
});
named!(NoiseMode, "noise" { Held => "held", PerStep => "per-step", PerStepScaled => "per-step-scaled" });
named!(Spectrum, "spectrum" { Dryden => "dryden", VonKarman => "von-karman" });
named!(ModelKind, "model" { Nonlinear => "nonlinear", Linear => "linear" });
named!(FilterStart, "start" { Stationary => "stationary", Zero => "zero" });
named!(MinStepPolicy, "min_step_policy" { Accept => "accept", Fail => "fail" });
named!(LengthConvention, "length_convention" { Mil8785c => "mil-f-8785c", Mil1797 => "mil-hdbk-1797" });
named!(Severity, "severity" { Light => "light", Moderate => "moderate", Severe => "severe" });
named!(Preset, "turbulence" {
    None => "none", Oloop2 => "oloop2", Custom => "custom",
    Light => "light", Moderate => "moderate", Severe => "severe", Cs25Design => "cs25-design",
});

// Methods keep their own `FromStr` ("unknown method …"); their names are listed here.
impl Named for Method {
    const ALL: &'static [Self] = &Method::ALL;
    fn name(self) -> &'static str {
        Method::name(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Serde's names (the run spec's JSON) and the user-facing names agree where both
    /// exist, and every name parses back to its value.
    #[test]
    fn names_round_trip() {
        fn check<T: Named + PartialEq + std::fmt::Debug + std::str::FromStr>()
        where
            T::Err: std::fmt::Debug,
        {
            for v in T::ALL {
                assert_eq!(v.name().parse::<T>().unwrap(), *v);
            }
            assert!("no-such-name".parse::<T>().is_err());
        }
        check::<FilterVariant>();
        check::<NoiseMode>();
        check::<FilterStart>();
        check::<MinStepPolicy>();
        check::<LengthConvention>();
        check::<Severity>();
        check::<Preset>();
        check::<Method>();
        check::<ModelKind>();
        for v in NoiseMode::ALL {
            assert_eq!(serde_json::to_value(v).unwrap(), v.name());
        }
        let e = "fancy".parse::<FilterVariant>().unwrap_err().to_string();
        assert!(
            e.contains("unknown value 'fancy', expected one of constant, varying, discrete"),
            "{e}"
        );
    }
}
