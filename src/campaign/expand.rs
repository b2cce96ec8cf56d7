//! Expansion of a campaign spec into cells (one resolved combination of settings each).
//!
//! Order (documented, stable): the base sections, or each `[[cells]]` entry in turn,
//! expand as the Cartesian product of their lists with the *last* key below varying
//! fastest: operating_point.{speed, altitude, flaps, rpm, gamma, fix_states, model},
//! turbulence.{preset,
//! sigma_u, sigma_v, sigma_w, length_u, length_v, length_w, length_convention, filter,
//! noise, noise_dt, start}, integrator.{method, rtol, atol, min_step, max_step, step,
//! min_step_policy}.

use super::axes::{axes, key_at, Combo};
use super::spec::spec_err;
use super::spec::{CampaignSpec, IntegratorSection, OperatingPoint, TurbulenceSection};
use crate::error::{Error, Result};
use crate::fixed::FixedStates;
use crate::integrate::{Method, MinStepPolicy, Settings};
use crate::sim::{
    FilterStart, FilterVariant, ModelKind, NoiseMode, RunBuilder, RunSpec, Spectrum,
    TurbulenceRequest,
};
use crate::trim::{TrimSpec, Vertical};
use crate::turbulence::{DrydenParams, LengthConvention, Preset};
use serde::Serialize;

/// One resolved combination of settings. Its JSON (a manifest's `spec_resolved.cells`)
/// writes a setting that does not apply (NaN) as null and reads null back as NaN.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Cell {
    /// Position in the expansion.
    pub cell_index: u64,
    /// True airspeed [m/s].
    #[serde(deserialize_with = "f64_or_nan")]
    pub speed_mps: f64,
    /// Altitude \[m\].
    #[serde(deserialize_with = "f64_or_nan")]
    pub altitude_m: f64,
    /// Flaps \[rad\].
    #[serde(deserialize_with = "f64_or_nan")]
    pub flaps_rad: f64,
    /// Engine speed \[RPM\].
    #[serde(deserialize_with = "f64_or_nan")]
    pub rpm: f64,
    /// Flight-path angle \[rad\].
    #[serde(deserialize_with = "f64_or_nan")]
    pub gamma_rad: f64,
    /// Turbulence preset (`none`, `oloop2`, `custom`, `light`, `moderate`, `severe`).
    pub turbulence: Preset,
    /// Resolved σu [m/s].
    #[serde(deserialize_with = "f64_or_nan")]
    pub sigma_u_mps: f64,
    /// Resolved σv [m/s].
    #[serde(deserialize_with = "f64_or_nan")]
    pub sigma_v_mps: f64,
    /// Resolved σw [m/s].
    #[serde(deserialize_with = "f64_or_nan")]
    pub sigma_w_mps: f64,
    /// Resolved Lu \[m\] (MIL-F-8785C).
    #[serde(deserialize_with = "f64_or_nan")]
    pub length_u_m: f64,
    /// Resolved Lv \[m\] (MIL-F-8785C).
    #[serde(deserialize_with = "f64_or_nan")]
    pub length_v_m: f64,
    /// Resolved Lw \[m\] (MIL-F-8785C).
    #[serde(deserialize_with = "f64_or_nan")]
    pub length_w_m: f64,
    /// Convention the lengths were given in.
    pub length_convention: LengthConvention,
    /// Filter variant.
    pub filter: FilterVariant,
    /// Noise mode.
    pub noise: NoiseMode,
    /// Noise sample time \[s\].
    #[serde(deserialize_with = "f64_or_nan")]
    pub noise_dt_s: f64,
    /// Filter start.
    pub start: FilterStart,
    /// Spectrum (Dryden: not serialised, so manifests of earlier campaigns are unchanged).
    #[serde(default, skip_serializing_if = "Spectrum::is_dryden")]
    pub spectrum: Spectrum,
    /// Rotational gusts (off: not serialised, so manifests of earlier campaigns are
    /// unchanged).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub rotational: bool,
    /// Integrator.
    pub integrator: Method,
    /// Relative tolerance.
    #[serde(deserialize_with = "f64_or_nan")]
    pub rtol: f64,
    /// Absolute tolerance.
    #[serde(deserialize_with = "f64_or_nan")]
    pub atol: f64,
    /// Minimum step \[s\].
    #[serde(deserialize_with = "f64_or_nan")]
    pub min_step_s: f64,
    /// Maximum step \[s\].
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_step_s: f64,
    /// Fixed step \[s\] (fixed-step methods; NaN otherwise).
    #[serde(deserialize_with = "f64_or_nan")]
    pub step_s: f64,
    /// Policy at min_step.
    pub min_step_policy: MinStepPolicy,
    /// Fixed states (none: not serialised).
    #[serde(default, skip_serializing_if = "FixedStates::is_empty")]
    pub fix_states: FixedStates,
    /// Aircraft model (nonlinear: not serialised).
    #[serde(default, skip_serializing_if = "ModelKind::is_nonlinear")]
    pub model: ModelKind,
    /// The controller variant's label (the swept gains; none in open loop: not
    /// serialised).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<String>,
    /// The run spec of replicate 0 (seed and replicate are set per run).
    #[serde(skip)]
    pub run: RunSpec,
}

/// A number as a manifest writes it: null (JSON has no NaN) read as NaN.
fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn merged<T: serde::de::DeserializeOwned + Serialize + Clone>(
    file: &str,
    path: &str,
    base: &T,
    over: &Option<toml::Table>,
) -> Result<T> {
    let Some(over) = over else {
        return Ok(base.clone());
    };
    let mut t = toml::Table::try_from(base).map_err(|e| spec_err(file, path, e))?;
    for (k, v) in over {
        t.insert(k.clone(), v.clone());
    }
    t.try_into::<T>()
        .map_err(|e| spec_err(file, path, e.to_string().trim()))
}

/// Expand `spec` (read from `file`, for messages) into cells, validating every value.
/// The `[campaign]` section's own values: counts, times, PSD and time-series settings.
fn check_section(c: &super::spec::CampaignSection, file: &str) -> Result<()> {
    if c.name.chars().count() > super::MAX_NAME_CHARS || c.name.chars().any(char::is_control) {
        return Err(spec_err(
            file,
            "campaign.name",
            format!(
                "at most {} characters and no control characters (it names the campaign in every output), got {} characters",
                super::MAX_NAME_CHARS,
                c.name.chars().count()
            ),
        ));
    }
    if c.block_size > super::MAX_BLOCK_SIZE {
        return Err(spec_err(
            file,
            "campaign.block_size",
            format!(
                "at most {} runs per block (a block's runs are held in memory until it is written), got {}",
                super::MAX_BLOCK_SIZE,
                c.block_size
            ),
        ));
    }
    if c.replicates > super::MAX_RUNS {
        return Err(spec_err(
            file,
            "campaign.replicates",
            format!(
                "at most {} runs in a campaign, got {}",
                super::MAX_RUNS,
                c.replicates
            ),
        ));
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
    check_outputs(c, file)
}

/// The PSD and time-series settings.
fn check_outputs(c: &super::spec::CampaignSection, file: &str) -> Result<()> {
    check_unique(file, "campaign.psd.channels", &c.psd.channels)?;
    if (0.0..1.0).contains(&c.psd.overlap)
        && (c.psd.overlap * c.psd.nperseg as f64).round() as usize >= c.psd.nperseg
    {
        return Err(spec_err(
            file,
            "campaign.psd.overlap",
            format!(
                "{} of {} samples rounds to a whole segment; use a smaller overlap",
                c.psd.overlap, c.psd.nperseg
            ),
        ));
    }
    if let super::spec::TimeseriesSetting::Table(t) = &c.timeseries {
        if let Some(chans) = &t.channels {
            check_unique(file, "campaign.timeseries.channels", chans)?;
        }
    }
    if c.replicates == 0 {
        return Err(spec_err(file, "campaign.replicates", "must be >= 1, got 0"));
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
    check_crossings(&c.crossings, file)?;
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
    Ok(())
}

/// The crossing channels (gusts, each once) and levels (1 … 64, finite, |a| ≤ 10,
/// strictly ascending).
fn check_crossings(c: &super::spec::CrossingsSection, file: &str) -> Result<()> {
    check_unique(file, "campaign.crossings.channels", &c.channels)?;
    for (i, ch) in c.channels.iter().enumerate() {
        if !crate::sim::GUST_CHANNELS.contains(&ch.as_str()) {
            return Err(spec_err(
                file,
                &format!("campaign.crossings.channels[{i}]"),
                format!("\"{ch}\" is not a gust channel (ug_mps, vg_mps, wg_mps): levels are in units of the cell's gust σ"),
            ));
        }
    }
    let l = &c.levels_sigma;
    if l.is_empty() || l.len() > 64 {
        return Err(spec_err(
            file,
            "campaign.crossings.levels_sigma",
            format!("needs 1 to 64 levels, got {}", l.len()),
        ));
    }
    for (i, a) in l.iter().enumerate() {
        let ok = a.is_finite() && a.abs() <= 10.0 && (i == 0 || *a > l[i - 1]);
        if !ok {
            return Err(spec_err(
                file,
                &format!("campaign.crossings.levels_sigma[{i}]"),
                format!("{a}: levels must be finite, within ±10 σ and strictly ascending"),
            ));
        }
    }
    Ok(())
}

/// Each name once in a channel list (a repeated name makes a Parquet table readers
/// refuse).
fn check_unique(file: &str, key: &str, names: &[String]) -> Result<()> {
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(spec_err(
                file,
                &format!("{key}[{i}]"),
                format!("channel \"{n}\" is listed twice"),
            ));
        }
    }
    Ok(())
}

/// Expand `spec` (read from `file`, for messages) into cells, validating every value.
pub fn expand(spec: &CampaignSpec, file: &str) -> Result<Vec<Cell>> {
    check_section(&spec.campaign, file)?;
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
    let controllers = match &spec.controller {
        Some(t) => super::controller::variants(file, t)?,
        None => vec![],
    };
    let mut cells = Vec::new();
    for (prefix, op, tu, it) in &groups {
        let ax = axes(file, prefix, op, tu, it, controllers.len())?;
        let sizes: Vec<usize> = ax.iter().map(|a| a.len()).collect();
        let total = sizes
            .iter()
            .try_fold(1usize, |n, &k| n.checked_mul(k))
            .filter(|&n| n <= super::MAX_CELLS - cells.len())
            .ok_or_else(|| {
                spec_err(
                    file,
                    prefix.trim_end_matches('.').trim_end_matches('.'),
                    format!(
                        "the grid has more than {} cells ({}); use fewer values per key",
                        super::MAX_CELLS,
                        sizes
                            .iter()
                            .zip(&ax)
                            .filter(|(&n, _)| n > 1)
                            .map(|(n, a)| format!("{} {n}", a.key()))
                            .collect::<Vec<_>>()
                            .join(" x ")
                    ),
                )
            })?;
        let mut idx = vec![0usize; ax.len()];
        for flat in 0..total {
            // Mixed-radix decode, last axis fastest.
            let mut rem = flat;
            for k in (0..ax.len()).rev() {
                idx[k] = rem % sizes[k];
                rem /= sizes[k];
            }
            let mut combo = Combo::default();
            for (a, &i) in ax.iter().zip(&idx) {
                a.apply(i, &mut combo);
            }
            // The key path (with the index of this cell's value) of a grid key.
            let at = |key: &str| {
                let k = ax.iter().position(|a| a.key() == key).expect("a grid key");
                key_at(prefix, key, idx[k], sizes[k])
            };
            let ctrl = combo.controller.map(|i| &controllers[i]);
            cells.push(resolve(
                file,
                cells.len() as u64,
                spec,
                (&combo, ctrl),
                &at,
            )?);
        }
    }
    refuse_ignored(spec, file, &cells)?;
    Ok(cells)
}

/// Refuse what a user wrote that would be ignored: two cells that run the same (a key
/// varies where it does not apply, e.g. `noise_dt` under per-step noise, `step` of an
/// adaptive method, `sigma_u` under a preset), and intensities or lengths given when
/// no cell uses the `custom` preset.
fn refuse_ignored(spec: &CampaignSpec, file: &str, cells: &[Cell]) -> Result<()> {
    if cells.iter().all(|c| c.turbulence != Preset::Custom) {
        let written = explicit_turbulence_keys(spec);
        if let Some(k) = written.first() {
            return Err(spec_err(
                file,
                k,
                "is used only by turbulence preset \"custom\" and no cell has it (the preset's own values would apply); remove it or set preset = \"custom\"",
            ));
        }
    }
    // One pass with a map (a campaign may have 100 000 cells): the key is the effective
    // run's `Debug` text, which spells every f64 exactly (as the trim cache's key does).
    let mut first: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for (j, b) in cells.iter().enumerate() {
        let i = *first.entry(format!("{:?}", effective(&b.run))).or_insert(j);
        if i != j {
            let a = &cells[i];
            let keys = differing_keys(a, b);
            return Err(spec_err(
                file,
                &format!("cell {}", b.cell_index),
                format!(
                    "runs exactly as cell {} ({} differ only where the setting does not apply); remove the duplicate values",
                    a.cell_index,
                    if keys.is_empty() { "the cells".to_string() } else { keys.join(", ") }
                ),
            ));
        }
    }
    Ok(())
}

/// What a run does, with the settings that do not apply to it set to their defaults:
/// the tolerances and step limits of a fixed-step method, the noise sample time of
/// per-step noise. Two cells with equal effective runs run the same.
fn effective(run: &RunSpec) -> RunSpec {
    let mut r = run.clone();
    if r.integrator.method.is_fixed_step() {
        let d = Settings::default();
        let i = &mut r.integrator;
        (i.rtol, i.atol, i.min_step, i.max_step, i.min_step_policy) =
            (d.rtol, d.atol, d.min_step, d.max_step, d.min_step_policy);
    }
    if let Some(t) = r.turbulence.as_mut() {
        if t.noise != NoiseMode::Held {
            t.noise_dt_s = 0.0;
        }
    }
    r
}

/// The settings in which two cells' columns differ.
fn differing_keys(a: &Cell, b: &Cell) -> Vec<String> {
    let (va, vb) = (
        serde_json::to_value(a).expect("serialisable"),
        serde_json::to_value(b).expect("serialisable"),
    );
    let (Some(ma), Some(mb)) = (va.as_object(), vb.as_object()) else {
        return vec![];
    };
    ma.iter()
        .filter(|(k, v)| k.as_str() != "cell_index" && mb.get(*k) != Some(v))
        .map(|(k, _)| k.clone())
        .collect()
}

/// The intensity and length keys written in the spec (base section or any cell).
fn explicit_turbulence_keys(spec: &CampaignSpec) -> Vec<String> {
    const KEYS: [&str; 6] = [
        "sigma_u", "sigma_v", "sigma_w", "length_u", "length_v", "length_w",
    ];
    let mut out = vec![];
    for (i, c) in spec.cells.iter().enumerate() {
        if let Some(t) = &c.turbulence {
            out.extend(
                KEYS.iter()
                    .filter(|k| t.contains_key(**k))
                    .map(|k| format!("cells[{i}].turbulence.{k}")),
            );
        }
    }
    let d = super::spec::TurbulenceSection::default();
    let t = &spec.turbulence;
    let base = [
        (&t.sigma_u, &d.sigma_u, "sigma_u"),
        (&t.sigma_v, &d.sigma_v, "sigma_v"),
        (&t.sigma_w, &d.sigma_w, "sigma_w"),
        (&t.length_u, &d.length_u, "length_u"),
        (&t.length_v, &d.length_v, "length_v"),
        (&t.length_w, &d.length_w, "length_w"),
    ];
    out.extend(
        base.iter()
            .filter(|(v, dv, _)| v != dv)
            .map(|(_, _, k)| format!("turbulence.{k}")),
    );
    out
}

/// The campaign file's error for a preset that cannot be resolved, at the key to fix:
/// the preset, the custom intensities or the altitude (the severities' table).
fn preset_err(file: &str, at: &dyn Fn(&str) -> String, preset: Preset, e: Error) -> Error {
    let key = match &e {
        Error::InvalidInput { what, .. } if what == "turbulence.preset" => "turbulence.preset",
        _ if preset == Preset::Custom => "turbulence.sigma_u",
        _ => "operating_point.altitude",
    };
    match e {
        Error::InvalidInput { why, .. } => spec_err(file, &at(key), why),
        other => spec_err(file, &at(key), other),
    }
}

/// The campaign file's error for a cell whose run spec is invalid, at the key to fix.
fn validation_err(file: &str, at: &dyn Fn(&str) -> String, cell_index: u64, e: Error) -> Error {
    match e {
        Error::InvalidInput { what, why } => {
            let key = match what.as_str() {
                k @ ("integrator.min_step"
                | "integrator.max_step"
                | "integrator.step"
                | "integrator.rtol"
                | "integrator.atol"
                | "turbulence.noise"
                | "turbulence.start"
                | "turbulence.spectrum") => k,
                _ => "integrator.method",
            };
            spec_err(file, &at(key), why)
        }
        other => Error::spec(file, None, format!("cell {cell_index}: {other}")),
    }
}

/// The cell of `combo`: the run spec resolved (preset, integrator settings) and validated.
fn resolve(
    file: &str,
    cell_index: u64,
    spec: &CampaignSpec,
    (combo, ctrl): (&Combo, Option<&super::controller::Variant>),
    at: &dyn Fn(&str) -> String,
) -> Result<Cell> {
    let Combo {
        mut op,
        sigma,
        length,
        ..
    } = *combo;
    if let Some(ic) = &combo.initial {
        // The cell's columns describe the file's point (γ from the model there).
        let (x, u) = (ic.x.into(), ic.u.into());
        let gamma = crate::model::Beaver::fdc().evaluate(&x, &u).gamma_rad;
        op = [ic.x[0], ic.x[11], ic.u[3], ic.u[4], gamma];
    }
    let need = "every axis applied";
    let preset = combo.preset.expect(need);
    let convention = combo.convention.expect(need);
    let method = combo.method.expect(need);
    let step_opt = method.is_fixed_step().then_some(combo.step);
    let settings = Settings {
        method,
        step: step_opt,
        rtol: combo.rtol,
        atol: combo.atol,
        min_step: combo.min_step,
        max_step: combo.max_step,
        initial_step: None,
        min_step_policy: combo.policy.expect(need),
    };
    let c = &spec.campaign;
    let (filter, noise, start) = (
        combo.filter.expect(need),
        combo.noise.expect(need),
        combo
            .start
            .expect(need)
            .resolve(combo.noise.expect(need), step_opt.is_some()),
    );
    let request = TurbulenceRequest {
        preset,
        sigma_mps: sigma,
        length_m: length,
        convention,
        spectrum: combo.spectrum.expect(need),
        filter,
        noise,
        noise_dt_s: combo.noise_dt,
        start: combo.start.expect(need),
        rotational: combo.rotational,
    };
    let turbulence = request
        .resolve(op[1], step_opt.is_some())
        .map_err(|e| preset_err(file, at, preset, e))?;
    let run = RunBuilder::new()
        .trim(TrimSpec {
            v_mps: op[0],
            h_m: op[1],
            df_rad: op[2],
            n_rpm: op[3],
            vertical: Vertical::Gamma(op[4]),
            ..TrimSpec::default()
        })
        .duration_s(c.duration)
        .output_rate_hz(c.output_rate)
        .integrator(settings)
        .turbulence(turbulence)
        .seed(c.seed)
        .fix_states(combo.fix)
        .model(combo.model.expect(need))
        .initial(combo.initial)
        .controller(ctrl.map(|v| v.spec.clone()))
        .build()
        .map_err(|e| validation_err(file, at, cell_index, e))?;
    let mut cell = cell_of(
        cell_index,
        op,
        combo,
        (preset, convention),
        (filter, noise, start),
        run,
    );
    cell.controller = ctrl.map(|v| v.label.clone());
    Ok(cell)
}

/// The cell's columns (the settings as the runs/ table records them) and its run spec.
fn cell_of(
    cell_index: u64,
    op: [f64; 5],
    combo: &Combo,
    (preset, convention): (Preset, LengthConvention),
    (filter, noise, start): (FilterVariant, NoiseMode, FilterStart),
    run: RunSpec,
) -> Cell {
    let need = "every axis applied";
    let p = run.turbulence.as_ref().map(|t| t.params);
    let g = |f: fn(&DrydenParams) -> f64| p.as_ref().map_or(0.0, f);
    Cell {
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
        length_convention: convention,
        filter,
        noise,
        noise_dt_s: combo.noise_dt,
        start,
        spectrum: combo.spectrum.expect(need),
        rotational: combo.rotational,
        integrator: run.integrator.method,
        rtol: combo.rtol,
        atol: combo.atol,
        min_step_s: combo.min_step,
        max_step_s: combo.max_step,
        step_s: run.integrator.step.unwrap_or(f64::NAN),
        min_step_policy: combo.policy.expect(need),
        fix_states: combo.fix,
        model: combo.model.expect(need),
        controller: None,
        run,
    }
}

/// Refuse, by their presence in the file (whatever their value, the default too), the
/// keys that no cell would use: a trim key beside `initial` in the same table; the
/// custom intensities, lengths and their convention when no cell has preset "custom";
/// any other turbulence key when every cell has preset "none" (or in a table that sets
/// it).
pub(super) fn refuse_ignored_keys(written: &toml::Table, cells: &[Cell], file: &str) -> Result<()> {
    const TRIM_KEYS: [&str; 5] = ["speed", "altitude", "flaps", "rpm", "gamma"];
    const CUSTOM_KEYS: [&str; 7] = [
        "sigma_u",
        "sigma_v",
        "sigma_w",
        "length_u",
        "length_v",
        "length_w",
        "length_convention",
    ];
    let table = |t: &toml::Table, name: &str| t.get(name).and_then(|v| v.as_table()).cloned();
    // (prefix, operating_point, turbulence) of the base and of every [[cells]] table.
    let mut tables = vec![(
        String::new(),
        table(written, "operating_point"),
        table(written, "turbulence"),
    )];
    if let Some(list) = written.get("cells").and_then(|v| v.as_array()) {
        for (i, c) in list.iter().enumerate() {
            if let Some(c) = c.as_table() {
                tables.push((
                    format!("cells[{i}]."),
                    table(c, "operating_point"),
                    table(c, "turbulence"),
                ));
            }
        }
    }
    let refuse = |key: String, why: &str| Err(spec_err(file, &key, why));
    let any_custom = cells.iter().any(|c| c.turbulence == Preset::Custom);
    let all_none = cells.iter().all(|c| c.turbulence == Preset::None);
    for (prefix, op, tu) in &tables {
        if let Some(op) = op.as_ref().filter(|op| op.contains_key("initial")) {
            if let Some(k) = TRIM_KEYS.iter().find(|k| op.contains_key(**k)) {
                return refuse(
                    format!("{prefix}operating_point.{k}"),
                    "is not used with operating_point.initial (the file gives the operating point); remove one of them",
                );
            }
        }
        let Some(tu) = tu else { continue };
        if !any_custom {
            if let Some(k) = CUSTOM_KEYS.iter().find(|k| tu.contains_key(**k)) {
                return refuse(
                    format!("{prefix}turbulence.{k}"),
                    "is used only by turbulence preset \"custom\" and no cell has it (the preset's own values would apply); remove it or set preset = \"custom\"",
                );
            }
        }
        // A cell's own table setting preset "none" (the base section's keys may still
        // apply to other cells).
        let sets_none =
            !prefix.is_empty() && tu.get("preset").and_then(|p| p.as_str()) == Some("none");
        if all_none || sets_none {
            if let Some(k) = tu.keys().find(|k| k.as_str() != "preset") {
                return refuse(
                    format!("{prefix}turbulence.{k}"),
                    "has no effect under turbulence preset \"none\" (no turbulence is flown); remove it",
                );
            }
        }
    }
    Ok(())
}
