//! One run's settings by the names of `beaver-mc simulate`'s flags (`--noise-dt` is
//! `noise_dt`), with the same defaults: what the command line and the Python package's
//! `simulate(**settings)` both turn into a [`RunSpec`] through [`SimSettings::run_spec`],
//! so the two make the same run, bit for bit.

use super::build::{RunBuilder, TurbulenceRequest};
use super::initial::InitialCondition;
use super::signals::{ControlInput, DiscreteGust};
use super::spec::{FilterVariant, ModelKind, NoiseMode, RunSpec, Spectrum, StartSetting};
use crate::error::{Error, Result};
use crate::fixed::FixedStates;
use crate::integrate::{Method, MinStepPolicy, Settings};
use crate::names::Named;
use crate::trim::{TrimSpec, Vertical};
use crate::turbulence::{LengthConvention, Preset};
use std::path::PathBuf;

/// An operating point by the names of the trim flags (`trim`, `linearize`, `simulate`),
/// with their defaults: CR4520 (45 m/s, 609.6 m, level).
#[derive(Debug, Clone, PartialEq)]
pub struct OpSettings {
    /// Airspeed V [m/s].
    pub speed: f64,
    /// Altitude H \[m\].
    pub altitude: f64,
    /// Flight-path angle γ \[rad\] (with `pz` unset; neither: level flight).
    pub gamma: Option<f64>,
    /// Manifold pressure \[inHg\] given, γ solved.
    pub pz: Option<f64>,
    /// Flap deflection \[rad\].
    pub flaps: f64,
    /// Engine speed \[RPM\].
    pub rpm: f64,
    /// Heading ψ \[rad\].
    pub heading: f64,
    /// Turn rate ψ̇ \[rad/s\] (0: wings level).
    pub turn_rate: f64,
    /// β = 0 with a small bank, instead of wings level with β ≠ 0.
    pub zero_sideslip: bool,
}

impl Default for OpSettings {
    fn default() -> Self {
        OpSettings {
            speed: 45.0,
            altitude: 609.6,
            gamma: None,
            pz: None,
            flaps: 0.0,
            rpm: 1800.0,
            heading: 0.0,
            turn_rate: 0.0,
            zero_sideslip: false,
        }
    }
}

impl OpSettings {
    /// The trim request (`pz` given: γ solved).
    pub fn spec(&self) -> TrimSpec {
        TrimSpec {
            v_mps: self.speed,
            h_m: self.altitude,
            psi_rad: self.heading,
            df_rad: self.flaps,
            n_rpm: self.rpm,
            vertical: match (self.gamma, self.pz) {
                (_, Some(pz)) => Vertical::Pz(pz),
                (g, None) => Vertical::Gamma(g.unwrap_or(0.0)),
            },
            turn_rate_radps: self.turn_rate,
            zero_sideslip: self.zero_sideslip,
        }
    }

    /// The operating point of `settings`, a JSON object of trim flags by name (the
    /// Python package's `trim(**settings)`); `caller` names the call in errors.
    pub fn from_json(settings: &serde_json::Value, caller: &str) -> Result<Self> {
        let mut op = OpSettings::default();
        for (key, value) in object(settings, caller)? {
            if !op.set(key, value, caller)? {
                return Err(unknown(caller, key, OP_KEYS));
            }
        }
        op.check(caller)?;
        Ok(op)
    }

    /// Set `key` to `value`; false when `key` is not an operating-point setting.
    fn set(&mut self, key: &str, v: &serde_json::Value, caller: &str) -> Result<bool> {
        match key {
            "speed" => self.speed = number(caller, key, v)?,
            "altitude" => self.altitude = number(caller, key, v)?,
            "gamma" => self.gamma = optional(caller, key, v, number)?,
            "pz" => self.pz = optional(caller, key, v, number)?,
            "flaps" => self.flaps = number(caller, key, v)?,
            "rpm" => self.rpm = number(caller, key, v)?,
            "heading" => self.heading = number(caller, key, v)?,
            "turn_rate" => self.turn_rate = number(caller, key, v)?,
            "zero_sideslip" => self.zero_sideslip = boolean(caller, key, v)?,
            _ => return Ok(false),
        }
        Ok(true)
    }

    fn check(&self, caller: &str) -> Result<()> {
        if self.gamma.is_some() && self.pz.is_some() {
            return Err(setting(
                caller,
                "gamma",
                "not with pz: give the flight-path angle or the manifold pressure (γ is then solved)",
            ));
        }
        Ok(())
    }
}

/// The operating-point settings' names.
pub const OP_KEYS: &[&str] = &[
    "speed",
    "altitude",
    "gamma",
    "pz",
    "flaps",
    "rpm",
    "heading",
    "turn_rate",
    "zero_sideslip",
];

/// The other settings' names of [`SimSettings`].
pub const RUN_KEYS: &[&str] = &[
    "duration",
    "integrator",
    "rtol",
    "atol",
    "min_step",
    "max_step",
    "step",
    "initial_step",
    "min_step_policy",
    "turbulence",
    "sigma_u",
    "sigma_v",
    "sigma_w",
    "length_u",
    "length_v",
    "length_w",
    "length_convention",
    "filter",
    "noise",
    "noise_dt",
    "spectrum",
    "rotational",
    "start",
    "seed",
    "replicate",
    "inputs",
    "gusts",
    "output_rate",
    "fix",
    "initial",
    "model",
    "controller",
];

/// One run's settings by flag name (`beaver-mc simulate --help` describes each), with
/// the command's defaults: OLOOP2 at CR4520 for 60 s, rk45 at rtol = atol = 1e-7,
/// held noise every 0.01 s, 50 Hz output.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SimSettings {
    /// The operating point trimmed (not with `initial`).
    pub op: OpSettings,
    /// Simulated time \[s\].
    pub duration: f64,
    /// Integrator by name (euler, rk4, rk23, rk45, rk45-fehlberg, adams, gear).
    pub integrator: String,
    /// Relative tolerance (adaptive methods).
    pub rtol: f64,
    /// Absolute tolerance (adaptive methods).
    pub atol: f64,
    /// Minimum step \[s\] (0: none).
    pub min_step: f64,
    /// Maximum step \[s\].
    pub max_step: f64,
    /// Fixed step \[s\].
    pub step: Option<f64>,
    /// First step \[s\] (adaptive methods).
    pub initial_step: Option<f64>,
    /// What to do below `min_step`: accept or fail.
    pub min_step_policy: String,
    /// Turbulence preset by name (none, oloop2, custom, light, moderate, severe, …).
    pub turbulence: String,
    /// σu, σv, σw [m/s] of `custom`.
    pub sigma_mps: [f64; 3],
    /// Lu, Lv, Lw \[m\] of `custom`.
    pub length_m: [f64; 3],
    /// Convention of the custom lengths by name.
    pub length_convention: String,
    /// Filter variant by name.
    pub filter: String,
    /// Noise mode by name.
    pub noise: String,
    /// Noise sample time \[s\].
    pub noise_dt: f64,
    /// Spectrum by name (dryden, von-karman).
    pub spectrum: String,
    /// Rotational gusts.
    pub rotational: bool,
    /// Filter initial state by name (auto, stationary, zero).
    pub start: String,
    /// Seed of the noise streams.
    pub seed: u64,
    /// Replicate index.
    pub replicate: u64,
    /// Control inputs, each as `--input` takes it.
    pub inputs: Vec<String>,
    /// Discrete gusts, each as `--gust` takes it.
    pub gusts: Vec<String>,
    /// Output rate \[Hz\].
    pub output_rate: f64,
    /// Fixed states, comma-separated.
    pub fix: Option<String>,
    /// A saved initial condition to start from without trimming.
    pub initial: Option<PathBuf>,
    /// Aircraft model by name (nonlinear, linear).
    pub model: String,
    /// A controller file (a `[controller]` table) closing the loop.
    pub controller: Option<PathBuf>,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            op: OpSettings::default(),
            duration: 60.0,
            integrator: "rk45".into(),
            rtol: 1e-7,
            atol: 1e-7,
            min_step: 0.0,
            max_step: 1.0,
            step: None,
            initial_step: None,
            min_step_policy: "accept".into(),
            turbulence: "oloop2".into(),
            sigma_mps: [1.0; 3],
            length_m: [150.0; 3],
            length_convention: "mil-f-8785c".into(),
            filter: "constant".into(),
            noise: "held".into(),
            noise_dt: 0.01,
            spectrum: "dryden".into(),
            rotational: false,
            start: "auto".into(),
            seed: 1,
            replicate: 0,
            inputs: vec![],
            gusts: vec![],
            output_rate: 50.0,
            fix: None,
            initial: None,
            model: "nonlinear".into(),
            controller: None,
        }
    }
}

impl SimSettings {
    /// Settings from a JSON object of settings by name (the Python package's
    /// `simulate(**settings)`), the rest at their defaults; `caller` names the call in
    /// errors. Unknown names, values of the wrong type, `gamma` with `pz` and `initial`
    /// with an operating-point setting are refused.
    pub fn from_json(settings: &serde_json::Value, caller: &str) -> Result<Self> {
        let mut s = SimSettings::default();
        let mut op_given = None;
        for (key, v) in object(settings, caller)? {
            if s.op.set(key, v, caller)? {
                op_given = Some(key);
                continue;
            }
            s.set(key, v, caller)?;
        }
        s.op.check(caller)?;
        if let (Some(key), Some(_)) = (op_given, &s.initial) {
            return Err(setting(
                caller,
                key,
                "not with initial: the saved initial condition is the operating point",
            ));
        }
        Ok(s)
    }

    fn set(&mut self, key: &str, v: &serde_json::Value, caller: &str) -> Result<()> {
        let text = |v| string(caller, key, v);
        match key {
            "duration" => self.duration = number(caller, key, v)?,
            "integrator" => self.integrator = text(v)?,
            "rtol" => self.rtol = number(caller, key, v)?,
            "atol" => self.atol = number(caller, key, v)?,
            "min_step" => self.min_step = number(caller, key, v)?,
            "max_step" => self.max_step = number(caller, key, v)?,
            "step" => self.step = optional(caller, key, v, number)?,
            "initial_step" => self.initial_step = optional(caller, key, v, number)?,
            "min_step_policy" => self.min_step_policy = text(v)?,
            "turbulence" => self.turbulence = text(v)?,
            "sigma_u" => self.sigma_mps[0] = number(caller, key, v)?,
            "sigma_v" => self.sigma_mps[1] = number(caller, key, v)?,
            "sigma_w" => self.sigma_mps[2] = number(caller, key, v)?,
            "length_u" => self.length_m[0] = number(caller, key, v)?,
            "length_v" => self.length_m[1] = number(caller, key, v)?,
            "length_w" => self.length_m[2] = number(caller, key, v)?,
            "length_convention" => self.length_convention = text(v)?,
            "filter" => self.filter = text(v)?,
            "noise" => self.noise = text(v)?,
            "noise_dt" => self.noise_dt = number(caller, key, v)?,
            "spectrum" => self.spectrum = text(v)?,
            "rotational" => self.rotational = boolean(caller, key, v)?,
            "start" => self.start = text(v)?,
            "seed" => self.seed = whole(caller, key, v)?,
            "replicate" => self.replicate = whole(caller, key, v)?,
            "inputs" => self.inputs = strings(caller, key, v)?,
            "gusts" => self.gusts = strings(caller, key, v)?,
            "output_rate" => self.output_rate = number(caller, key, v)?,
            "fix" => self.fix = optional(caller, key, v, string)?,
            "initial" => self.initial = optional(caller, key, v, string)?.map(PathBuf::from),
            "model" => self.model = text(v)?,
            "controller" => self.controller = optional(caller, key, v, string)?.map(PathBuf::from),
            _ => {
                let all: Vec<&str> = OP_KEYS.iter().chain(RUN_KEYS).copied().collect();
                return Err(unknown(caller, key, &all));
            }
        }
        Ok(())
    }

    /// The run these settings describe: the same [`RunSpec`] as `beaver-mc simulate`
    /// with the same flags (an `initial` file is read here).
    pub fn run_spec(&self) -> Result<RunSpec> {
        let method: Method = self.integrator.parse()?;
        let policy = MinStepPolicy::from_name("min-step-policy", &self.min_step_policy)?;
        let integrator = Settings {
            method,
            step: self.step,
            rtol: self.rtol,
            atol: self.atol,
            min_step: self.min_step,
            max_step: self.max_step,
            initial_step: self.initial_step,
            min_step_policy: policy,
        };
        let initial = self
            .initial
            .as_deref()
            .map(InitialCondition::read)
            .transpose()?;
        let convention = LengthConvention::from_name("length-convention", &self.length_convention)?;
        let request = TurbulenceRequest {
            preset: Preset::from_name("turbulence", &self.turbulence)?,
            sigma_mps: self.sigma_mps,
            length_m: self.length_m,
            convention,
            spectrum: self.spectrum.parse::<Spectrum>()?,
            filter: self.filter.parse::<FilterVariant>()?,
            noise: self.noise.parse::<NoiseMode>()?,
            noise_dt_s: self.noise_dt,
            start: self.start.parse::<StartSetting>()?,
            rotational: self.rotational,
        };
        let altitude = initial.map_or(self.op.altitude, |ic| ic.x[11]);
        let turbulence = request.resolve(altitude, self.step.is_some())?;
        let inputs = self
            .inputs
            .iter()
            .map(|s| s.parse::<ControlInput>())
            .collect::<Result<Vec<_>>>()?;
        let gusts = self
            .gusts
            .iter()
            .map(|s| s.parse::<DiscreteGust>())
            .collect::<Result<Vec<_>>>()?;
        let fixed = self
            .fix
            .as_deref()
            .map(|s| FixedStates::parse_list("fix", s))
            .transpose()?
            .unwrap_or_default();
        RunBuilder::new()
            .trim(initial.map_or_else(|| self.op.spec(), |ic| ic.trim_spec()))
            .duration_s(self.duration)
            .output_rate_hz(self.output_rate)
            .integrator(integrator)
            .turbulence(turbulence)
            .inputs(inputs)
            .gusts(gusts)
            .seed(self.seed)
            .replicate(self.replicate)
            .fix_states(fixed)
            .model(self.model.parse::<ModelKind>()?)
            .initial(initial)
            .controller(
                self.controller
                    .as_deref()
                    .map(super::build::read_controller)
                    .transpose()?,
            )
            .build()
    }
}

fn setting(caller: &str, key: &str, message: impl Into<String>) -> Error {
    Error::spec(caller, Some(key), message)
}

fn unknown(caller: &str, key: &str, known: &[&str]) -> Error {
    setting(
        caller,
        key,
        format!("unknown setting; the settings are {}", known.join(", ")),
    )
}

fn object<'a>(
    v: &'a serde_json::Value,
    caller: &str,
) -> Result<&'a serde_json::Map<String, serde_json::Value>> {
    v.as_object()
        .ok_or_else(|| Error::spec(caller, None, "settings must be given by name"))
}

fn number(caller: &str, key: &str, v: &serde_json::Value) -> Result<f64> {
    v.as_f64()
        .ok_or_else(|| setting(caller, key, format!("expected a number, got {v}")))
}

fn whole(caller: &str, key: &str, v: &serde_json::Value) -> Result<u64> {
    v.as_u64().ok_or_else(|| {
        setting(
            caller,
            key,
            format!("expected a whole number >= 0, got {v}"),
        )
    })
}

fn boolean(caller: &str, key: &str, v: &serde_json::Value) -> Result<bool> {
    v.as_bool()
        .ok_or_else(|| setting(caller, key, format!("expected true or false, got {v}")))
}

fn string(caller: &str, key: &str, v: &serde_json::Value) -> Result<String> {
    v.as_str()
        .map(str::to_string)
        .ok_or_else(|| setting(caller, key, format!("expected a string, got {v}")))
}

fn strings(caller: &str, key: &str, v: &serde_json::Value) -> Result<Vec<String>> {
    match v {
        serde_json::Value::String(s) => Ok(vec![s.clone()]),
        serde_json::Value::Array(a) => a.iter().map(|x| string(caller, key, x)).collect(),
        _ => Err(setting(
            caller,
            key,
            format!("expected a string or a list of strings, got {v}"),
        )),
    }
}

/// `null` is "not given".
fn optional<T>(
    caller: &str,
    key: &str,
    v: &serde_json::Value,
    f: fn(&str, &str, &serde_json::Value) -> Result<T>,
) -> Result<Option<T>> {
    if v.is_null() {
        Ok(None)
    } else {
        f(caller, key, v).map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_commands() {
        let s = SimSettings::from_json(&serde_json::json!({}), "t").unwrap();
        assert_eq!(s, SimSettings::default());
        let spec = s.run_spec().unwrap();
        assert_eq!(spec.duration_s, 60.0);
        assert_eq!(spec.integrator.method, Method::Rk45);
    }

    #[test]
    fn refusals_name_the_setting() {
        for (v, key) in [
            (serde_json::json!({"spede": 1.0}), "spede"),
            (serde_json::json!({"speed": "fast"}), "speed"),
            (serde_json::json!({"gamma": 0.01, "pz": 20.0}), "gamma"),
            (serde_json::json!({"seed": -1}), "seed"),
            (
                serde_json::json!({"initial": "x.json", "speed": 40.0}),
                "speed",
            ),
        ] {
            match SimSettings::from_json(&v, "simulate()") {
                Err(Error::Spec { key: Some(k), .. }) => assert_eq!(k, key, "{v}"),
                other => panic!("{v}: {other:?}"),
            }
        }
    }
}
