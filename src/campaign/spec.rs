//! The campaign file (TOML), as written: every grid setting is a value or a list.
//!
//! Unknown keys are rejected (`deny_unknown_fields`); type errors come from the TOML
//! parser with line and column; value errors name the key path and index
//! (`turbulence.sigma_u[2]: must be > 0, got -1`).

use crate::error::Error;
use serde::de::{self, Deserializer, IntoDeserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::marker::PhantomData;

/// A setting given once or as a list (a grid axis).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum OneOrMany<T> {
    /// One value.
    One(T),
    /// A grid axis.
    Many(Vec<T>),
}

impl<T: Clone> OneOrMany<T> {
    /// The values (one or many).
    pub fn values(&self) -> Vec<T> {
        match self {
            OneOrMany::One(v) => vec![v.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for OneOrMany<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(PhantomData<T>);
        macro_rules! scalar {
            ($($f:ident: $t:ty),*) => {$(
                fn $f<E: de::Error>(self, v: $t) -> Result<Self::Value, E> {
                    T::deserialize(v.into_deserializer()).map(OneOrMany::One)
                }
            )*};
        }
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = OneOrMany<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a value or a list of values")
            }
            scalar!(visit_i64: i64, visit_u64: u64, visit_f64: f64, visit_bool: bool);
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                T::deserialize(v.into_deserializer()).map(OneOrMany::One)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(x) = seq.next_element()? {
                    out.push(x);
                }
                Ok(OneOrMany::Many(out))
            }
        }
        d.deserialize_any(V(PhantomData))
    }
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSpec {
    /// `[campaign]`: name, seed, replicates, durations, outputs.
    pub campaign: CampaignSection,
    /// `[operating_point]`.
    #[serde(default)]
    pub operating_point: OperatingPoint,
    /// `[turbulence]`.
    #[serde(default)]
    pub turbulence: TurbulenceSection,
    /// `[integrator]`.
    #[serde(default)]
    pub integrator: IntegratorSection,
    /// `[[cells]]`: explicit combinations; each overrides keys of the sections above.
    #[serde(default)]
    pub cells: Vec<CellOverride>,
    /// `[controller]`: the closed loop of every cell ([`crate::control`]); a classic
    /// loop's gain given as a list is a grid axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<toml::Table>,
}

/// `[campaign]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSection {
    /// Campaign name.
    pub name: String,
    /// Master seed of every noise stream.
    #[serde(default = "d_seed")]
    pub seed: u64,
    /// Replicates per cell.
    pub replicates: u64,
    /// Simulated time per run \[s\].
    pub duration: f64,
    /// Output (recording) rate \[Hz\].
    #[serde(default = "d_rate")]
    pub output_rate: f64,
    /// Initial time discarded from the statistics \[s\].
    #[serde(default)]
    pub warmup: f64,
    /// Same turbulence for every cell's replicate r (true) or independent cells.
    #[serde(default = "d_true")]
    pub common_random_numbers: bool,
    /// Runs per block (the unit of commit, resume and sharding).
    #[serde(default = "d_block")]
    pub block_size: u64,
    /// Time series output: `"off"` (default), or a table.
    #[serde(default)]
    pub timeseries: TimeseriesSetting,
    /// PSD settings.
    #[serde(default)]
    pub psd: PsdSection,
    /// Level-crossing and moment statistics (`crossings/`; issue 33).
    #[serde(default)]
    pub crossings: CrossingsSection,
}

fn d_seed() -> u64 {
    1
}
fn d_rate() -> f64 {
    50.0
}
fn d_true() -> bool {
    true
}
fn d_block() -> u64 {
    32
}

/// `timeseries = "off"` or `timeseries = { decimate = 5, channels = [...] }`.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
#[serde(untagged)]
pub enum TimeseriesSetting {
    /// No time series.
    #[default]
    Off,
    /// `"off"` or `"all"`.
    Word(String),
    /// Decimation factor and channel list.
    Table(TimeseriesTable),
}

impl<'de> Deserialize<'de> for TimeseriesSetting {
    /// A word or a table; anything else is refused with what is expected (an untagged
    /// enum would only say that no variant matched).
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = TimeseriesSetting;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"off\", \"all\" or a table { decimate = N, channels = [...] }")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                Ok(TimeseriesSetting::Word(v.to_string()))
            }
            // `Off` as a manifest writes it (JSON null); TOML has no null.
            fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
                Ok(TimeseriesSetting::Off)
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                TimeseriesTable::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(TimeseriesSetting::Table)
            }
        }
        d.deserialize_any(V)
    }
}

/// Time series options.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TimeseriesTable {
    /// Keep every n-th output sample.
    #[serde(default = "d_one")]
    pub decimate: u64,
    /// Channels (default: all).
    #[serde(default)]
    pub channels: Option<Vec<String>>,
}

fn d_one() -> u64 {
    1
}

/// `[campaign.psd]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PsdSection {
    /// Segment length (samples at the output rate).
    #[serde(default = "d_nperseg")]
    pub nperseg: usize,
    /// Overlap fraction of a segment, 0 ≤ overlap < 1.
    #[serde(default = "d_overlap")]
    pub overlap: f64,
    /// Window (only "hann").
    #[serde(default = "d_window")]
    pub window: String,
    /// Channels whose per-run PSD is stored.
    #[serde(default = "d_psd_channels")]
    pub channels: Vec<String>,
}

fn d_nperseg() -> usize {
    512
}
fn d_overlap() -> f64 {
    0.5
}
fn d_window() -> String {
    "hann".into()
}
/// Default PSD channels: the gusts and the aircraft response.
pub fn d_psd_channels() -> Vec<String> {
    crate::stats::response::THEORY_CHANNELS
        .iter()
        .map(|c| c.to_string())
        .collect()
}

impl Default for PsdSection {
    fn default() -> Self {
        PsdSection {
            nperseg: d_nperseg(),
            overlap: d_overlap(),
            window: d_window(),
            channels: d_psd_channels(),
        }
    }
}

/// `[campaign.crossings]`: the channels whose up-crossings, maxima and third and fourth
/// moments every completed run keeps (`crossings/`), and the levels.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CrossingsSection {
    /// Gust channels (`ug_mps`, `vg_mps`, `wg_mps`; none: no `crossings/` rows).
    #[serde(default = "d_crossing_channels")]
    pub channels: Vec<String>,
    /// Levels in units of the cell's σ of the channel about its theoretical mean 0,
    /// strictly ascending (default −4 … +4 in steps of 0.5; 0 gives N₀).
    #[serde(default = "crate::stats::crossings::default_levels_sigma")]
    pub levels_sigma: Vec<f64>,
}

fn d_crossing_channels() -> Vec<String> {
    crate::sim::GUST_CHANNELS
        .iter()
        .map(|c| c.to_string())
        .collect()
}

impl Default for CrossingsSection {
    fn default() -> Self {
        CrossingsSection {
            channels: d_crossing_channels(),
            levels_sigma: crate::stats::crossings::default_levels_sigma(),
        }
    }
}

// Defaults of the grid settings (serde needs functions).
fn d0() -> OneOrMany<f64> {
    OneOrMany::One(45.0)
}
fn d1() -> OneOrMany<f64> {
    OneOrMany::One(609.6)
}
fn d2() -> OneOrMany<f64> {
    OneOrMany::One(0.0)
}
fn d3() -> OneOrMany<f64> {
    OneOrMany::One(1800.0)
}
fn d4() -> OneOrMany<String> {
    OneOrMany::One("oloop2".to_string())
}
fn d5() -> OneOrMany<f64> {
    OneOrMany::One(1.0)
}
fn d6() -> OneOrMany<f64> {
    OneOrMany::One(150.0)
}
fn d7() -> OneOrMany<String> {
    OneOrMany::One("mil-f-8785c".to_string())
}
fn d8() -> OneOrMany<String> {
    OneOrMany::One("constant".to_string())
}
fn d9() -> OneOrMany<String> {
    OneOrMany::One("held".to_string())
}
fn d10() -> OneOrMany<f64> {
    OneOrMany::One(0.01)
}
fn d11() -> OneOrMany<String> {
    OneOrMany::One("auto".to_string())
}
fn d12() -> OneOrMany<String> {
    OneOrMany::One("rk45".to_string())
}
fn d13() -> OneOrMany<f64> {
    OneOrMany::One(1e-7)
}
fn d14() -> OneOrMany<String> {
    OneOrMany::One("accept".to_string())
}

/// `[operating_point]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingPoint {
    /// True airspeed [m/s].
    #[serde(default = "d0")]
    pub speed: OneOrMany<f64>,
    /// Altitude \[m\].
    #[serde(default = "d1")]
    pub altitude: OneOrMany<f64>,
    /// Flaps \[rad\].
    #[serde(default = "d2")]
    pub flaps: OneOrMany<f64>,
    /// Engine speed \[RPM\].
    #[serde(default = "d3")]
    pub rpm: OneOrMany<f64>,
    /// Flight-path angle \[rad\] (pz solved).
    #[serde(default = "d2")]
    pub gamma: OneOrMany<f64>,
    /// Fixed states (docs/linear.md): one comma-separated string (`"beta,p,r,phi,psi,ye"`;
    /// `""` = none, the default), or a list of such strings, a grid axis
    /// (`["", "beta,p,r,phi,psi,ye"]`).
    #[serde(default = "d_fix", skip_serializing_if = "is_d_fix")]
    pub fix_states: OneOrMany<String>,
    /// `nonlinear` (default) or `linear` (OLOOP1-L), a grid axis.
    #[serde(default = "d_model", skip_serializing_if = "is_d_model")]
    pub model: OneOrMany<String>,
    /// Start every run from this initial-condition file (`beaver-mc trim --json`'s
    /// output; path relative to the campaign file) instead of a trim; then speed,
    /// altitude, flaps, rpm and gamma are not given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<String>,
}

fn d_fix() -> OneOrMany<String> {
    OneOrMany::One(String::new())
}
fn is_d_fix(v: &OneOrMany<String>) -> bool {
    *v == d_fix()
}
fn d_model() -> OneOrMany<String> {
    OneOrMany::One("nonlinear".to_string())
}
fn is_d_model(v: &OneOrMany<String>) -> bool {
    *v == d_model()
}

impl Default for OperatingPoint {
    fn default() -> Self {
        OperatingPoint {
            speed: OneOrMany::One(45.0),
            altitude: OneOrMany::One(609.6),
            flaps: OneOrMany::One(0.0),
            rpm: OneOrMany::One(1800.0),
            gamma: OneOrMany::One(0.0),
            fix_states: d_fix(),
            model: d_model(),
            initial: None,
        }
    }
}

/// `[turbulence]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TurbulenceSection {
    /// `none`, `oloop2`, `custom` (σ, L below), or MIL-F-8785C `light`, `moderate`, `severe`.
    #[serde(default = "d4")]
    pub preset: OneOrMany<String>,
    /// σu [m/s] (custom).
    #[serde(default = "d5")]
    pub sigma_u: OneOrMany<f64>,
    /// σv [m/s] (custom).
    #[serde(default = "d5")]
    pub sigma_v: OneOrMany<f64>,
    /// σw [m/s] (custom).
    #[serde(default = "d5")]
    pub sigma_w: OneOrMany<f64>,
    /// Lu \[m\] (custom).
    #[serde(default = "d6")]
    pub length_u: OneOrMany<f64>,
    /// Lv \[m\] (custom).
    #[serde(default = "d6")]
    pub length_v: OneOrMany<f64>,
    /// Lw \[m\] (custom).
    #[serde(default = "d6")]
    pub length_w: OneOrMany<f64>,
    /// Convention of the custom lengths: `mil-f-8785c` or `mil-hdbk-1797`.
    #[serde(default = "d7")]
    pub length_convention: OneOrMany<String>,
    /// `constant`, `varying`, `discrete`.
    #[serde(default = "d8")]
    pub filter: OneOrMany<String>,
    /// `held`, `per-step`, `per-step-scaled`.
    #[serde(default = "d9")]
    pub noise: OneOrMany<String>,
    /// Noise sample time \[s\].
    #[serde(default = "d10")]
    pub noise_dt: OneOrMany<f64>,
    /// `stationary` or `zero`.
    #[serde(default = "d11")]
    pub start: OneOrMany<String>,
    /// `dryden` (default) or `von-karman`, a grid axis.
    #[serde(default = "d_spectrum", skip_serializing_if = "is_d_spectrum")]
    pub spectrum: OneOrMany<String>,
    /// Rotational gusts p_g, q_g, r_g (default false), a grid axis.
    #[serde(default = "d_rotational", skip_serializing_if = "is_d_rotational")]
    pub rotational: OneOrMany<bool>,
}

fn d_rotational() -> OneOrMany<bool> {
    OneOrMany::One(false)
}
fn is_d_rotational(v: &OneOrMany<bool>) -> bool {
    *v == d_rotational()
}

fn d_spectrum() -> OneOrMany<String> {
    OneOrMany::One("dryden".to_string())
}
fn is_d_spectrum(v: &OneOrMany<String>) -> bool {
    *v == d_spectrum()
}

impl Default for TurbulenceSection {
    fn default() -> Self {
        toml::from_str("").expect("all defaults")
    }
}

/// `[integrator]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSection {
    /// euler, rk4, rk23, rk45, rk45-fehlberg, adams, gear.
    #[serde(default = "d12")]
    pub method: OneOrMany<String>,
    /// Relative tolerance.
    #[serde(default = "d13")]
    pub rtol: OneOrMany<f64>,
    /// Absolute tolerance.
    #[serde(default = "d13")]
    pub atol: OneOrMany<f64>,
    /// Minimum step \[s\].
    #[serde(default = "d2")]
    pub min_step: OneOrMany<f64>,
    /// Maximum step \[s\].
    #[serde(default = "d5")]
    pub max_step: OneOrMany<f64>,
    /// Step of the fixed-step methods (euler, rk4) \[s\]; ignored by adaptive methods.
    #[serde(default = "d10")]
    pub step: OneOrMany<f64>,
    /// `accept` or `fail`.
    #[serde(default = "d14")]
    pub min_step_policy: OneOrMany<String>,
}

impl Default for IntegratorSection {
    fn default() -> Self {
        toml::from_str("").expect("all defaults")
    }
}

/// One `[[cells]]` entry: any key of the grid sections, overriding the base.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct CellOverride {
    /// Overrides of `[operating_point]`.
    #[serde(default)]
    pub operating_point: Option<toml::Table>,
    /// Overrides of `[turbulence]`.
    #[serde(default)]
    pub turbulence: Option<toml::Table>,
    /// Overrides of `[integrator]`.
    #[serde(default)]
    pub integrator: Option<toml::Table>,
}

/// The campaign file's error at key `path` of `file`.
pub(super) fn spec_err(file: &str, path: &str, why: impl std::fmt::Display) -> Error {
    Error::spec(file, Some(path), why.to_string())
}
