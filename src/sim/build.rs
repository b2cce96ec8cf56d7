//! The one way a [`RunSpec`] is made from what a user asks for — the `simulate` command's
//! flags, a campaign cell's settings, a Python call: the turbulence preset resolved at
//! the run's altitude ([`TurbulenceRequest::resolve`]), the filters' start for the
//! integrator, then the whole spec validated ([`RunBuilder::build`]).

use super::initial::InitialCondition;
use super::signals::{ControlInput, DiscreteGust};
use super::spec::{
    FilterVariant, ModelKind, NoiseMode, RunSpec, Spectrum, StartSetting, TurbulenceSpec,
};
use crate::control::ControllerSpec;
use crate::error::{Error, Result};
use crate::fixed::FixedStates;
use crate::integrate::Settings;
use crate::trim::TrimSpec;
use crate::turbulence::{DrydenParams, LengthConvention, Preset};

/// Turbulence as a user asks for it: a preset and the settings it takes.
#[derive(Debug, Clone, PartialEq)]
pub struct TurbulenceRequest {
    /// The preset (`custom` takes `sigma_mps` and `length_m`).
    pub preset: Preset,
    /// σu, σv, σw [m/s] of `custom`.
    pub sigma_mps: [f64; 3],
    /// Lu, Lv, Lw \[m\] of `custom`, in `convention`.
    pub length_m: [f64; 3],
    /// The convention the lengths are given in.
    pub convention: LengthConvention,
    /// Dryden or von Kármán.
    pub spectrum: Spectrum,
    /// Filter variant.
    pub filter: FilterVariant,
    /// Noise mode.
    pub noise: NoiseMode,
    /// Noise sample time \[s\] (held noise, sampled filters).
    pub noise_dt_s: f64,
    /// The filters' start (`auto`: decided by the noise and the integrator).
    pub start: StartSetting,
    /// Rotational gusts p_g, q_g, r_g.
    pub rotational: bool,
}

impl Default for TurbulenceRequest {
    /// OLOOP2's turbulence (σ = 1 m/s, L = 150 m), constant filters, held noise at 0.01 s.
    fn default() -> Self {
        let p = DrydenParams::OLOOP2;
        TurbulenceRequest {
            preset: Preset::Oloop2,
            sigma_mps: p.sigma(),
            length_m: [p.l_u_m, p.l_v_m, p.l_w_m],
            convention: LengthConvention::Mil8785c,
            spectrum: Spectrum::Dryden,
            filter: FilterVariant::Constant,
            noise: NoiseMode::Held,
            noise_dt_s: 0.01,
            start: StartSetting::Auto,
            rotational: false,
        }
    }
}

impl TurbulenceRequest {
    /// The turbulence of a run at `altitude_m` (the severities' table and cs25-design
    /// depend on it) integrated with a fixed step or not (the `auto` start depends on
    /// it); `None` for calm air.
    pub fn resolve(&self, altitude_m: f64, fixed_step: bool) -> Result<Option<TurbulenceSpec>> {
        let resolved = self.preset.resolve(
            self.sigma_mps,
            self.length_m,
            self.convention,
            altitude_m,
            self.spectrum,
        )?;
        Ok(resolved.map(|(params, convention, source)| TurbulenceSpec {
            params,
            source,
            convention,
            filter: self.filter,
            noise: self.noise,
            noise_dt_s: self.noise_dt_s,
            start: self.start.resolve(self.noise, fixed_step),
            spectrum: self.spectrum,
            rotational: self.rotational,
        }))
    }
}

/// Builds a [`RunSpec`] from the defaults of OLOOP2 ([`RunSpec::default`]) and the
/// settings given; [`RunBuilder::build`] validates it.
///
/// ```
/// use beaver_mc::integrate::{Method, Settings};
/// use beaver_mc::sim::{RunBuilder, TurbulenceRequest};
///
/// let spec = RunBuilder::new()
///     .duration_s(5.0)
///     .integrator(Settings::fixed(Method::Rk4, 0.01))
///     .turbulence_request(&TurbulenceRequest::default(), 609.6)?
///     .build()?;
/// assert_eq!(spec.duration_s, 5.0);
/// assert!(RunBuilder::new().duration_s(-1.0).build().is_err());
/// # Ok::<(), beaver_mc::Error>(())
/// ```
#[derive(Debug, Clone, Default)]
pub struct RunBuilder {
    spec: RunSpec,
}

impl RunBuilder {
    /// OLOOP2's run: CR4520 trim, 60 s, rk45 rtol 1e-7, OLOOP2 turbulence, 50 Hz.
    pub fn new() -> Self {
        Self::default()
    }
    /// The operating point to trim at.
    pub fn trim(mut self, trim: TrimSpec) -> Self {
        self.spec.trim = trim;
        self
    }
    /// Start from a saved initial condition instead of a trim.
    pub fn initial(mut self, initial: Option<InitialCondition>) -> Self {
        self.spec.initial = initial;
        self
    }
    /// Simulated time \[s\].
    pub fn duration_s(mut self, t: f64) -> Self {
        self.spec.duration_s = t;
        self
    }
    /// Output rate of the recorded channels \[Hz\].
    pub fn output_rate_hz(mut self, f: f64) -> Self {
        self.spec.output_rate_hz = f;
        self
    }
    /// The integrator and its settings.
    pub fn integrator(mut self, s: Settings) -> Self {
        self.spec.integrator = s;
        self
    }
    /// The turbulence as resolved (`None`: calm air).
    pub fn turbulence(mut self, t: Option<TurbulenceSpec>) -> Self {
        self.spec.turbulence = t;
        self
    }
    /// The turbulence as asked for, resolved at `altitude_m` for this builder's
    /// integrator (set the integrator first).
    pub fn turbulence_request(self, t: &TurbulenceRequest, altitude_m: f64) -> Result<Self> {
        let fixed = self.spec.integrator.step.is_some();
        let resolved = t.resolve(altitude_m, fixed)?;
        Ok(self.turbulence(resolved))
    }
    /// Open-loop control inputs.
    pub fn inputs(mut self, inputs: Vec<ControlInput>) -> Self {
        self.spec.inputs = inputs;
        self
    }
    /// Discrete (1 − cos) gusts.
    pub fn gusts(mut self, gusts: Vec<DiscreteGust>) -> Self {
        self.spec.gusts = gusts;
        self
    }
    /// Campaign seed of the noise streams.
    pub fn seed(mut self, seed: u64) -> Self {
        self.spec.seed = seed;
        self
    }
    /// Replicate (the noise streams' index).
    pub fn replicate(mut self, replicate: u64) -> Self {
        self.spec.replicate = replicate;
        self
    }
    /// States held at their initial values.
    pub fn fix_states(mut self, fixed: FixedStates) -> Self {
        self.spec.fix_states = fixed;
        self
    }
    /// The nonlinear model or its linearisation.
    pub fn model(mut self, model: ModelKind) -> Self {
        self.spec.model = model;
        self
    }
    /// A closed-loop controller ([`crate::control`]).
    pub fn controller(mut self, controller: Option<ControllerSpec>) -> Self {
        self.spec.controller = controller;
        self
    }
    /// The spec, validated ([`RunSpec::validate`]).
    pub fn build(self) -> Result<RunSpec> {
        self.spec.validate()?;
        Ok(self.spec)
    }
}

/// Read a controller file (`simulate --controller`, `linearize --controller`): a
/// `[controller]` table, the keys of a campaign's section. An unreadable or malformed
/// file is bad input ([`Error::Spec`] naming the file).
pub fn read_controller(path: &std::path::Path) -> Result<ControllerSpec> {
    let file = path.display().to_string();
    let text = super::limits::read_text_file(path).map_err(|e| {
        let why = match e {
            super::limits::ReadRefusal::Io(e) => format!("cannot read: {e}"),
            super::limits::ReadRefusal::Refused(why) => why,
        };
        Error::spec(&file, None, why)
    })?;
    ControllerSpec::from_toml(&text).map_err(|why| Error::spec(&file, Some("controller"), why))
}
