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

/// Implements [`Named`], `FromStr`, `Display` and serde's `Serialize`/`Deserialize` for
/// an enum from its name table, written next to the enum: the one place a value's
/// user-facing name is spelt (campaign files, CLI, dataset columns, manifests, JSON).
/// `@no_from_str` leaves `FromStr` to the enum (a message of its own).
macro_rules! named {
    ($t:ty, $what:literal { $($v:ident => $n:literal),* $(,)? }) => {
        $crate::names::named!(@no_from_str $t, $what { $($v => $n),* });
        impl std::str::FromStr for $t {
            type Err = $crate::error::Error;
            fn from_str(s: &str) -> $crate::error::Result<Self> {
                <$t as $crate::names::Named>::from_name($what, s)
            }
        }
    };
    (@no_from_str $t:ty, $what:literal { $($v:ident => $n:literal),* $(,)? }) => {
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
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                // `pad`, so a width in a format string is honoured.
                f.pad($crate::names::Named::name(*self))
            }
        }
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                s.serialize_str($crate::names::Named::name(*self))
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
                let s = <String as serde::Deserialize>::deserialize(d)?;
                <$t as $crate::names::Named>::from_name($what, &s).map_err(serde::de::Error::custom)
            }
        }
    };
}
pub(crate) use named;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::{Method, MinStepPolicy};
    use crate::sim::{FilterStart, FilterVariant, ModelKind, NoiseMode, Status};
    use crate::turbulence::{LengthConvention, Preset, Severity, Spectrum};

    /// Every enumerated setting: its name parses back to it, serde writes the name (the
    /// run spec's JSON, manifests) and reads it back, and an unknown name is refused by
    /// both with the list of names.
    #[test]
    fn names_round_trip() {
        fn check<T>()
        where
            T: Named + PartialEq + std::fmt::Debug + std::str::FromStr,
            T: serde::Serialize + serde::de::DeserializeOwned,
            T::Err: std::fmt::Debug,
        {
            assert!(!T::ALL.is_empty());
            for v in T::ALL {
                assert_eq!(v.name().parse::<T>().unwrap(), *v);
                let json = serde_json::to_value(v).unwrap();
                assert_eq!(json, v.name());
                assert_eq!(serde_json::from_value::<T>(json).unwrap(), *v);
            }
            assert!("no-such-name".parse::<T>().is_err());
            let e = serde_json::from_value::<T>("no-such-name".into()).unwrap_err();
            assert!(e.to_string().contains(T::ALL[0].name()), "{e}");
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
        check::<Spectrum>();
        check::<Status>();
        // The names users write, where serde's kebab-case once spelt them otherwise.
        assert_eq!(LengthConvention::Mil8785c.name(), "mil-f-8785c");
        assert_eq!(
            serde_json::to_value(LengthConvention::Mil1797).unwrap(),
            "mil-hdbk-1797"
        );
        let e = "fancy".parse::<FilterVariant>().unwrap_err().to_string();
        assert!(
            e.contains("unknown value 'fancy', expected one of constant, varying, discrete"),
            "{e}"
        );
        let e = "fancy".parse::<Method>().unwrap_err().to_string();
        assert!(e.contains("unknown method 'fancy'"), "{e}");
    }
}
