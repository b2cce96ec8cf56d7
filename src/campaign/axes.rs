//! The typed grid axes of a campaign group: each key's values parsed and checked once
//! (errors name the key path and index), in expansion order, each knowing where its
//! value goes in a cell's [`Combo`].

use super::spec::spec_err;
use super::spec::{IntegratorSection, OperatingPoint, TurbulenceSection};
use crate::error::{Error, Result};
use crate::fixed::FixedStates;
use crate::integrate::{Method, MinStepPolicy};
use crate::sim::{FilterVariant, InitialCondition, ModelKind, NoiseMode, Spectrum, StartSetting};
use crate::turbulence::{LengthConvention, Preset};

/// What a numeric grid value must be.
#[derive(Clone, Copy)]
enum Range {
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
    /// Finite.
    Finite,
}

/// The value of every grid key for one cell, before resolution.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Combo {
    /// speed, altitude, flaps, rpm, gamma.
    pub(super) op: [f64; 5],
    pub(super) preset: Option<Preset>,
    pub(super) sigma: [f64; 3],
    pub(super) length: [f64; 3],
    pub(super) convention: Option<LengthConvention>,
    pub(super) filter: Option<FilterVariant>,
    pub(super) noise: Option<NoiseMode>,
    pub(super) noise_dt: f64,
    pub(super) start: Option<StartSetting>,
    pub(super) spectrum: Option<Spectrum>,
    pub(super) rotational: bool,
    pub(super) method: Option<Method>,
    pub(super) rtol: f64,
    pub(super) atol: f64,
    pub(super) min_step: f64,
    pub(super) max_step: f64,
    pub(super) step: f64,
    pub(super) policy: Option<MinStepPolicy>,
    pub(super) fix: FixedStates,
    pub(super) model: Option<ModelKind>,
    pub(super) initial: Option<InitialCondition>,
    /// The controller variant ([`super::controller::variants`]), if any.
    pub(super) controller: Option<usize>,
}

/// One typed grid axis: its key path, its values, and where a value goes in a [`Combo`].
pub(super) trait GridAxis {
    fn key(&self) -> &'static str;
    fn len(&self) -> usize;
    fn apply(&self, i: usize, c: &mut Combo);
}

/// A numeric axis (its values checked by [`num`]).
struct NumAxis {
    key: &'static str,
    values: Vec<f64>,
    set: fn(&mut Combo, f64),
}

/// An enumerated axis, its names parsed once ([`crate::names`]).
struct EnumAxis<T> {
    key: &'static str,
    values: Vec<T>,
    set: fn(&mut Combo, T),
}

impl GridAxis for NumAxis {
    fn key(&self) -> &'static str {
        self.key
    }
    fn len(&self) -> usize {
        self.values.len()
    }
    fn apply(&self, i: usize, c: &mut Combo) {
        (self.set)(c, self.values[i])
    }
}

impl<T: Copy> GridAxis for EnumAxis<T> {
    fn key(&self) -> &'static str {
        self.key
    }
    fn len(&self) -> usize {
        self.values.len()
    }
    fn apply(&self, i: usize, c: &mut Combo) {
        (self.set)(c, self.values[i])
    }
}

/// `key` or `key[i]` (lists only) under `prefix`.
pub(super) fn key_at(prefix: &str, key: &str, i: usize, len: usize) -> String {
    if len > 1 {
        format!("{prefix}{key}[{i}]")
    } else {
        format!("{prefix}{key}")
    }
}

/// A numeric axis, every value checked against `range` (errors name the key and index).
fn num(
    file: &str,
    prefix: &str,
    key: &'static str,
    values: Vec<f64>,
    range: Range,
    set: fn(&mut Combo, f64),
) -> Result<Box<dyn GridAxis>> {
    for (i, x) in values.iter().enumerate() {
        let (ok, need) = match range {
            Range::Positive => (*x > 0.0, "must be > 0"),
            Range::NonNegative => (*x >= 0.0, "must be >= 0"),
            Range::Finite => (true, ""),
        };
        if !x.is_finite() || !ok {
            let why = if x.is_finite() {
                need
            } else {
                "must be a finite number"
            };
            let at = key_at(prefix, key, i, values.len());
            return Err(spec_err(
                file,
                &at,
                format!("{why}, got {}", crate::sim::limits::num(*x)),
            ));
        }
    }
    Ok(Box::new(NumAxis { key, values, set }))
}

/// An enumerated axis: every name parsed (errors name the key and index).
fn named<T: std::str::FromStr<Err = Error> + Copy + 'static>(
    file: &str,
    prefix: &str,
    key: &'static str,
    names: Vec<String>,
    set: fn(&mut Combo, T),
) -> Result<Box<dyn GridAxis>> {
    let n = names.len();
    let values = names
        .iter()
        .enumerate()
        .map(|(i, s)| {
            s.parse::<T>().map_err(|e| match e {
                Error::InvalidInput { why, .. } => spec_err(file, &key_at(prefix, key, i, n), why),
                other => spec_err(file, &key_at(prefix, key, i, n), other),
            })
        })
        .collect::<Result<Vec<T>>>()?;
    Ok(Box::new(EnumAxis { key, values, set }))
}

/// The typed axes of one group, in expansion order (the last varies fastest).
pub(super) fn axes(
    file: &str,
    prefix: &str,
    op: &OperatingPoint,
    tu: &TurbulenceSection,
    it: &IntegratorSection,
    n_controllers: usize,
) -> Result<Vec<Box<dyn GridAxis>>> {
    use Range::{Finite, NonNegative, Positive};
    super::initial::refuse_op_keys(file, prefix, op)?;
    // One line per key: path, values, rule (numbers) and where the value goes.
    macro_rules! f {
        ($key:literal, $v:expr, $range:expr, |$c:ident, $x:ident| $set:expr) => {
            num(file, prefix, $key, $v.values(), $range, |$c, $x| $set)?
        };
    }
    macro_rules! e {
        ($key:literal, $v:expr, |$c:ident, $x:ident| $set:expr) => {
            named(file, prefix, $key, $v.values(), |$c, $x| $set)?
        };
    }
    #[rustfmt::skip]
    let axes = vec![
        f!("operating_point.speed", op.speed, Positive, |c, v| c.op[0] = v),
        f!("operating_point.altitude", op.altitude, NonNegative, |c, v| c.op[1] = v),
        f!("operating_point.flaps", op.flaps, Finite, |c, v| c.op[2] = v),
        f!("operating_point.rpm", op.rpm, Positive, |c, v| c.op[3] = v),
        f!("operating_point.gamma", op.gamma, Finite, |c, v| c.op[4] = v),
        e!("operating_point.fix_states", op.fix_states, |c, v| c.fix = v),
        e!("operating_point.model", op.model, |c, v| c.model = Some(v)),
        Box::new(EnumAxis {
            key: "operating_point.initial",
            values: vec![super::initial::load(file, prefix, op)?],
            set: |c, v| c.initial = v,
        }),
        e!("turbulence.spectrum", tu.spectrum, |c, v| c.spectrum = Some(v)),
        Box::new(EnumAxis {
            key: "turbulence.rotational",
            values: tu.rotational.values(),
            set: |c, v| c.rotational = v,
        }),
        e!("turbulence.preset", tu.preset, |c, v| c.preset = Some(v)),
        f!("turbulence.sigma_u", tu.sigma_u, NonNegative, |c, v| c.sigma[0] = v),
        f!("turbulence.sigma_v", tu.sigma_v, NonNegative, |c, v| c.sigma[1] = v),
        f!("turbulence.sigma_w", tu.sigma_w, NonNegative, |c, v| c.sigma[2] = v),
        f!("turbulence.length_u", tu.length_u, Positive, |c, v| c.length[0] = v),
        f!("turbulence.length_v", tu.length_v, Positive, |c, v| c.length[1] = v),
        f!("turbulence.length_w", tu.length_w, Positive, |c, v| c.length[2] = v),
        e!("turbulence.length_convention", tu.length_convention, |c, v| c.convention = Some(v)),
        e!("turbulence.filter", tu.filter, |c, v| c.filter = Some(v)),
        e!("turbulence.noise", tu.noise, |c, v| c.noise = Some(v)),
        f!("turbulence.noise_dt", tu.noise_dt, Positive, |c, v| c.noise_dt = v),
        e!("turbulence.start", tu.start, |c, v| c.start = Some(v)),
        e!("integrator.method", it.method, |c, v| c.method = Some(v)),
        f!("integrator.rtol", it.rtol, Positive, |c, v| c.rtol = v),
        f!("integrator.atol", it.atol, Positive, |c, v| c.atol = v),
        f!("integrator.min_step", it.min_step, NonNegative, |c, v| c.min_step = v),
        f!("integrator.max_step", it.max_step, Positive, |c, v| c.max_step = v),
        f!("integrator.step", it.step, Positive, |c, v| c.step = v),
        e!("integrator.min_step_policy", it.min_step_policy, |c, v| c.policy = Some(v)),
        Box::new(EnumAxis {
            key: "controller",
            values: if n_controllers == 0 { vec![None] } else { (0..n_controllers).map(Some).collect() },
            set: |c, v| c.controller = v,
        }),
    ];
    if let Some(a) = axes.iter().find(|a| a.len() == 0) {
        return Err(spec_err(
            file,
            &format!("{prefix}{}", a.key()),
            "empty list (give at least one value)",
        ));
    }
    Ok(axes)
}
