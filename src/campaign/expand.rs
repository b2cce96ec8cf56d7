//! Expansion of a campaign spec into cells (one resolved combination of settings each).
//!
//! Order (documented, stable): the base sections, or each `[[cells]]` entry in turn,
//! expand as the Cartesian product of their lists with the *last* key below varying
//! fastest: operating_point.{speed, altitude, flaps, rpm, gamma}, turbulence.{preset,
//! sigma_u, sigma_v, sigma_w, length_u, length_v, length_w, length_convention, filter,
//! noise, noise_dt, start}, integrator.{method, rtol, atol, min_step, max_step, step,
//! min_step_policy}.

use super::spec::{CampaignSpec, IntegratorSection, OperatingPoint, TurbulenceSection};
use crate::error::{Error, Result};
use crate::integrate::{Method, MinStepPolicy, Settings};
use crate::sim::{FilterStart, FilterVariant, NoiseMode, RunSpec, TurbulenceSpec};
use crate::trim::{TrimSpec, Vertical};
use crate::turbulence::{DrydenParams, LengthConvention, Severity};
use serde::Serialize;

/// One resolved combination of settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// Position in the expansion.
    pub cell_index: u64,
    /// True airspeed [m/s].
    pub speed_mps: f64,
    /// Altitude [m].
    pub altitude_m: f64,
    /// Flaps [rad].
    pub flaps_rad: f64,
    /// Engine speed [RPM].
    pub rpm: f64,
    /// Flight-path angle [rad].
    pub gamma_rad: f64,
    /// Turbulence preset (`none`, `oloop2`, `custom`, `light`, `moderate`, `severe`).
    pub turbulence: String,
    /// Resolved σu [m/s].
    pub sigma_u_mps: f64,
    /// Resolved σv [m/s].
    pub sigma_v_mps: f64,
    /// Resolved σw [m/s].
    pub sigma_w_mps: f64,
    /// Resolved Lu [m] (MIL-F-8785C).
    pub length_u_m: f64,
    /// Resolved Lv [m] (MIL-F-8785C).
    pub length_v_m: f64,
    /// Resolved Lw [m] (MIL-F-8785C).
    pub length_w_m: f64,
    /// Convention the lengths were given in.
    pub length_convention: String,
    /// Filter variant.
    pub filter: String,
    /// Noise mode.
    pub noise: String,
    /// Noise sample time [s].
    pub noise_dt_s: f64,
    /// Filter start.
    pub start: String,
    /// Integrator.
    pub integrator: String,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Minimum step [s].
    pub min_step_s: f64,
    /// Maximum step [s].
    pub max_step_s: f64,
    /// Fixed step [s] (fixed-step methods; NaN otherwise).
    pub step_s: f64,
    /// Policy at min_step.
    pub min_step_policy: String,
    /// The run spec of replicate 0 (seed and replicate are set per run).
    #[serde(skip)]
    pub run: RunSpec,
}

fn spec_err(file: &str, path: &str, why: impl std::fmt::Display) -> Error {
    Error::Spec(format!("{file}: {path}: {why}"))
}

/// A grid axis: key path and its values.
enum Axis {
    F(&'static str, Vec<f64>),
    S(&'static str, Vec<String>),
}

impl Axis {
    fn len(&self) -> usize {
        match self {
            Axis::F(_, v) => v.len(),
            Axis::S(_, v) => v.len(),
        }
    }
    fn key(&self) -> &'static str {
        match self {
            Axis::F(k, _) | Axis::S(k, _) => k,
        }
    }
}

fn axes(op: &OperatingPoint, tu: &TurbulenceSection, it: &IntegratorSection) -> Vec<Axis> {
    use Axis::{F, S};
    vec![
        F("operating_point.speed", op.speed.values()),
        F("operating_point.altitude", op.altitude.values()),
        F("operating_point.flaps", op.flaps.values()),
        F("operating_point.rpm", op.rpm.values()),
        F("operating_point.gamma", op.gamma.values()),
        S("turbulence.preset", tu.preset.values()),
        F("turbulence.sigma_u", tu.sigma_u.values()),
        F("turbulence.sigma_v", tu.sigma_v.values()),
        F("turbulence.sigma_w", tu.sigma_w.values()),
        F("turbulence.length_u", tu.length_u.values()),
        F("turbulence.length_v", tu.length_v.values()),
        F("turbulence.length_w", tu.length_w.values()),
        S(
            "turbulence.length_convention",
            tu.length_convention.values(),
        ),
        S("turbulence.filter", tu.filter.values()),
        S("turbulence.noise", tu.noise.values()),
        F("turbulence.noise_dt", tu.noise_dt.values()),
        S("turbulence.start", tu.start.values()),
        S("integrator.method", it.method.values()),
        F("integrator.rtol", it.rtol.values()),
        F("integrator.atol", it.atol.values()),
        F("integrator.min_step", it.min_step.values()),
        F("integrator.max_step", it.max_step.values()),
        F("integrator.step", it.step.values()),
        S("integrator.min_step_policy", it.min_step_policy.values()),
    ]
}

/// Per-value checks with the key path and index in the message.
fn check_values(file: &str, prefix: &str, axes: &[Axis]) -> Result<()> {
    for a in axes {
        let path = format!("{prefix}{}", a.key());
        if a.len() == 0 {
            return Err(spec_err(
                file,
                &path,
                "empty list (give at least one value)",
            ));
        }
        if let Axis::F(k, v) = a {
            for (i, x) in v.iter().enumerate() {
                let at = if v.len() > 1 {
                    format!("{path}[{i}]")
                } else {
                    path.clone()
                };
                let (ok, need) = match *k {
                    "operating_point.speed"
                    | "operating_point.rpm"
                    | "turbulence.length_u"
                    | "turbulence.length_v"
                    | "turbulence.length_w"
                    | "turbulence.noise_dt"
                    | "integrator.rtol"
                    | "integrator.atol"
                    | "integrator.max_step"
                    | "integrator.step" => (*x > 0.0, "must be > 0"),
                    "turbulence.sigma_u"
                    | "turbulence.sigma_v"
                    | "turbulence.sigma_w"
                    | "integrator.min_step"
                    | "operating_point.altitude" => (*x >= 0.0, "must be >= 0"),
                    _ => (true, ""),
                };
                if !x.is_finite() || !ok {
                    return Err(spec_err(
                        file,
                        &at,
                        format!(
                            "{}, got {x}",
                            if x.is_finite() {
                                need
                            } else {
                                "must be a finite number"
                            }
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

fn merged<T: serde::de::DeserializeOwned + Serialize>(
    file: &str,
    path: &str,
    base: &T,
    over: &Option<toml::Table>,
) -> Result<T> {
    let Some(over) = over else {
        return Ok(
            serde_json::from_value(serde_json::to_value(base).expect("serialisable"))
                .expect("round trip"),
        );
    };
    let mut t = toml::Table::try_from(base).map_err(|e| spec_err(file, path, e))?;
    for (k, v) in over {
        t.insert(k.clone(), v.clone());
    }
    t.try_into::<T>()
        .map_err(|e| spec_err(file, path, e.to_string().trim()))
}

/// Expand `spec` (read from `file`, for messages) into cells, validating every value.
pub fn expand(spec: &CampaignSpec, file: &str) -> Result<Vec<Cell>> {
    let c = &spec.campaign;
    if c.replicates == 0 {
        return Err(spec_err(file, "campaign.replicates", "must be >= 1, got 0"));
    }
    if !(c.duration.is_finite() && c.duration > 0.0) {
        return Err(spec_err(
            file,
            "campaign.duration",
            format!("must be > 0, got {}", c.duration),
        ));
    }
    if !(c.output_rate.is_finite() && c.output_rate > 0.0) {
        return Err(spec_err(
            file,
            "campaign.output_rate",
            format!("must be > 0, got {}", c.output_rate),
        ));
    }
    if !(c.warmup.is_finite() && c.warmup >= 0.0 && c.warmup < c.duration) {
        return Err(spec_err(
            file,
            "campaign.warmup",
            format!("must be in [0, duration), got {}", c.warmup),
        ));
    }
    if c.block_size == 0 {
        return Err(spec_err(file, "campaign.block_size", "must be >= 1, got 0"));
    }
    if c.psd.window != "hann" {
        return Err(spec_err(
            file,
            "campaign.psd.window",
            format!("only \"hann\" is supported, got \"{}\"", c.psd.window),
        ));
    }
    if !(0.0..1.0).contains(&c.psd.overlap) {
        return Err(spec_err(
            file,
            "campaign.psd.overlap",
            format!("must be in [0, 1), got {}", c.psd.overlap),
        ));
    }
    if c.psd.nperseg < 8 {
        return Err(spec_err(
            file,
            "campaign.psd.nperseg",
            format!("must be >= 8, got {}", c.psd.nperseg),
        ));
    }
    for (i, ch) in c.psd.channels.iter().enumerate() {
        if crate::sim::channel_index(ch).is_none() || ch == "time_s" {
            return Err(spec_err(
                file,
                &format!("campaign.psd.channels[{i}]"),
                format!("unknown channel \"{ch}\""),
            ));
        }
    }
    if let super::spec::TimeseriesSetting::Word(w) = &c.timeseries {
        if w != "off" && w != "all" {
            return Err(spec_err(
                file,
                "campaign.timeseries",
                format!("expected \"off\", \"all\" or a table, got \"{w}\""),
            ));
        }
    }
    if let super::spec::TimeseriesSetting::Table(t) = &c.timeseries {
        if t.decimate == 0 {
            return Err(spec_err(
                file,
                "campaign.timeseries.decimate",
                "must be >= 1, got 0",
            ));
        }
        for (i, ch) in t.channels.iter().flatten().enumerate() {
            if crate::sim::channel_index(ch).is_none() {
                return Err(spec_err(
                    file,
                    &format!("campaign.timeseries.channels[{i}]"),
                    format!("unknown channel \"{ch}\""),
                ));
            }
        }
    }
    let groups: Vec<(String, OperatingPoint, TurbulenceSection, IntegratorSection)> =
        if spec.cells.is_empty() {
            vec![(
                String::new(),
                spec.operating_point.clone(),
                spec.turbulence.clone(),
                spec.integrator.clone(),
            )]
        } else {
            spec.cells
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    let p = format!("cells[{i}]");
                    Ok((
                        format!("{p}."),
                        merged(
                            file,
                            &format!("{p}.operating_point"),
                            &spec.operating_point,
                            &o.operating_point,
                        )?,
                        merged(
                            file,
                            &format!("{p}.turbulence"),
                            &spec.turbulence,
                            &o.turbulence,
                        )?,
                        merged(
                            file,
                            &format!("{p}.integrator"),
                            &spec.integrator,
                            &o.integrator,
                        )?,
                    ))
                })
                .collect::<Result<_>>()?
        };
    let mut cells = Vec::new();
    for (prefix, op, tu, it) in &groups {
        let ax = axes(op, tu, it);
        check_values(file, prefix, &ax)?;
        let sizes: Vec<usize> = ax.iter().map(|a| a.len()).collect();
        let total: usize = sizes.iter().product();
        let mut idx = vec![0usize; ax.len()];
        for flat in 0..total {
            // Mixed-radix decode, last axis fastest.
            let mut rem = flat;
            for k in (0..ax.len()).rev() {
                idx[k] = rem % sizes[k];
                rem /= sizes[k];
            }
            let f = |k: usize| match &ax[k] {
                Axis::F(_, v) => v[idx[k]],
                Axis::S(..) => f64::NAN,
            };
            let s = |k: usize| match &ax[k] {
                Axis::S(_, v) => v[idx[k]].clone(),
                Axis::F(..) => String::new(),
            };
            let at = |k: usize| {
                if ax[k].len() > 1 {
                    format!("{prefix}{}[{}]", ax[k].key(), idx[k])
                } else {
                    format!("{prefix}{}", ax[k].key())
                }
            };
            let turb = (
                s(5),
                [f(6), f(7), f(8)],
                [f(9), f(10), f(11)],
                s(12),
                s(13),
                s(14),
                f(15),
                s(16),
            );
            let integ = (s(17), f(18), f(19), f(20), f(21), f(22), s(23));
            cells.push(resolve(
                file,
                cells.len() as u64,
                spec,
                [f(0), f(1), f(2), f(3), f(4)],
                turb,
                integ,
                &at,
            )?);
        }
    }
    Ok(cells)
}

type TurbTuple = (
    String,
    [f64; 3],
    [f64; 3],
    String,
    String,
    String,
    f64,
    String,
);
type IntTuple = (String, f64, f64, f64, f64, f64, String);

#[allow(clippy::too_many_arguments)]
fn resolve(
    file: &str,
    cell_index: u64,
    spec: &CampaignSpec,
    op: [f64; 5],
    tu: TurbTuple,
    it: IntTuple,
    at: &dyn Fn(usize) -> String,
) -> Result<Cell> {
    let (preset, sigma, length, conv, filter, noise, noise_dt, start) = tu;
    let (method_s, rtol, atol, min_step, max_step, step, policy_s) = it;
    let map = |k: usize, e: Error| match e {
        Error::InvalidInput { why, .. } => spec_err(file, &at(k), why),
        other => spec_err(file, &at(k), other),
    };
    let method: Method = method_s.parse().map_err(|e| map(17, e))?;
    let policy = match policy_s.as_str() {
        "accept" => MinStepPolicy::Accept,
        "fail" => MinStepPolicy::Fail,
        o => {
            return Err(spec_err(
                file,
                &at(23),
                format!("unknown value \"{o}\", expected \"accept\" or \"fail\""),
            ))
        }
    };
    let convention = match conv.as_str() {
        "mil-f-8785c" => LengthConvention::Mil8785c,
        "mil-hdbk-1797" => LengthConvention::Mil1797,
        o => {
            return Err(spec_err(
                file,
                &at(12),
                format!("unknown value \"{o}\", expected \"mil-f-8785c\" or \"mil-hdbk-1797\""),
            ))
        }
    };
    let filter_v: FilterVariant = filter.parse().map_err(|e| map(13, e))?;
    let noise_v: NoiseMode = noise.parse().map_err(|e| map(14, e))?;
    let start_v: FilterStart = start.parse().map_err(|e| map(16, e))?;
    let params = match preset.as_str() {
        "none" => None,
        "oloop2" => Some((DrydenParams::OLOOP2, LengthConvention::Mil8785c)),
        "custom" => Some((
            DrydenParams::new(sigma, length, convention).map_err(|e| map(6, e))?,
            convention,
        )),
        "light" | "moderate" | "severe" => {
            let sev = match preset.as_str() {
                "light" => Severity::Light,
                "moderate" => Severity::Moderate,
                _ => Severity::Severe,
            };
            Some((
                DrydenParams::mil_8785c(op[1], sev).map_err(|e| map(1, e))?,
                LengthConvention::Mil8785c,
            ))
        }
        o => {
            return Err(spec_err(
                file,
                &at(5),
                format!(
                "unknown preset \"{o}\", expected none, oloop2, custom, light, moderate or severe"
            ),
            ))
        }
    };
    let step_opt = method.is_fixed_step().then_some(step);
    let settings = Settings {
        method,
        step: step_opt,
        rtol,
        atol,
        min_step,
        max_step,
        initial_step: None,
        min_step_policy: policy,
    };
    let c = &spec.campaign;
    let run = RunSpec {
        trim: TrimSpec {
            v_mps: op[0],
            h_m: op[1],
            df_rad: op[2],
            n_rpm: op[3],
            vertical: Vertical::Gamma(op[4]),
            ..TrimSpec::default()
        },
        duration_s: c.duration,
        output_rate_hz: c.output_rate,
        integrator: settings,
        turbulence: params.map(|(p, conv)| TurbulenceSpec {
            params: p,
            source: if preset == "light" || preset == "moderate" || preset == "severe" {
                format!("mil-f-8785c/{preset}")
            } else {
                preset.clone()
            },
            convention: conv,
            filter: filter_v,
            noise: noise_v,
            noise_dt_s: noise_dt,
            start: start_v,
        }),
        seed: c.seed,
        ..RunSpec::default()
    };
    run.validate().map_err(|e| match e {
        Error::InvalidInput { what, why } => {
            let k = match what.as_str() {
                "integrator.min_step" => 20,
                "integrator.max_step" => 21,
                "integrator.step" => 22,
                "integrator.rtol" => 18,
                "integrator.atol" => 19,
                "turbulence.noise" => 14,
                _ => 17,
            };
            spec_err(file, &at(k), why)
        }
        other => spec_err(file, &format!("cell {cell_index}"), other),
    })?;
    let p = run.turbulence.as_ref().map(|t| t.params);
    let g = |f: fn(&DrydenParams) -> f64| p.as_ref().map_or(0.0, f);
    Ok(Cell {
        cell_index,
        speed_mps: op[0],
        altitude_m: op[1],
        flaps_rad: op[2],
        rpm: op[3],
        gamma_rad: op[4],
        turbulence: preset,
        sigma_u_mps: g(|p| p.sigma_u_mps),
        sigma_v_mps: g(|p| p.sigma_v_mps),
        sigma_w_mps: g(|p| p.sigma_w_mps),
        length_u_m: g(|p| p.l_u_m),
        length_v_m: g(|p| p.l_v_m),
        length_w_m: g(|p| p.l_w_m),
        length_convention: conv,
        filter,
        noise,
        noise_dt_s: noise_dt,
        start,
        integrator: method_s,
        rtol,
        atol,
        min_step_s: min_step,
        max_step_s: max_step,
        step_s: step_opt.unwrap_or(f64::NAN),
        min_step_policy: policy_s,
        run,
    })
}
