//! A single run's file (`beaver-mc simulate --out FILE`): one row per output time,
//! one column per channel of [`crate::sim::CHANNELS`], the spec, status and solver statistics as
//! key-value metadata (docs/dataset.md "Single-run files").

use crate::error::Result;
use crate::sim::{RunOutput, RunSpec};

/// Write a run's time series to `path` (one row per output time, one column per
/// channel of [`crate::sim::CHANNELS`], then a closed-loop run's controller channels),
/// with the spec, status and solver statistics as metadata.
pub fn write_run(path: &std::path::Path, spec: &RunSpec, out: &RunOutput) -> Result<()> {
    let names = crate::sim::written_channels(spec.rotational());
    let mut cols: Vec<&[f64]> = out.channels[..names.len()]
        .iter()
        .map(|c| c.as_slice())
        .collect();
    if let Some(c) = &out.control {
        cols.extend(c.channels.iter().map(Vec::as_slice));
    }
    write_run_channels(path, spec, out, &cols)
}

/// The names of the columns [`write_run`] writes: [`crate::sim::written_channels`], then
/// a closed-loop run's controller channels (`de_cmd_rad` …, `xc1` …).
pub fn run_columns<'a>(spec: &RunSpec, out: &'a RunOutput) -> Vec<&'a str> {
    let mut names: Vec<&str> = crate::sim::written_channels(spec.rotational()).to_vec();
    if let Some(c) = &out.control {
        names.extend(c.names.iter().map(String::as_str));
    }
    names
}

/// As [`write_run`], the columns of [`run_columns`] given as slices held elsewhere
/// (`out`'s own channels are not read, its status, statistics and controller names
/// are): the Python package writes a run from its Arrow buffers, the same file as
/// `simulate` writes.
pub fn write_run_channels(
    path: &std::path::Path,
    spec: &RunSpec,
    out: &RunOutput,
    cols: &[&[f64]],
) -> Result<()> {
    let names = run_columns(spec, out);
    if cols.len() != names.len() {
        return Err(crate::error::Error::invalid(
            "channels",
            format!("{} given, {} written", cols.len(), names.len()),
        ));
    }
    let mut meta = vec![
        (
            "beaver_mc.run_spec".to_string(),
            serde_json::to_string(spec).unwrap_or_default(),
        ),
        (
            "beaver_mc.status".to_string(),
            out.status.name().to_string(),
        ),
        ("beaver_mc.message".to_string(), out.message.clone()),
        (
            "beaver_mc.stats".to_string(),
            serde_json::to_string(&out.stats).unwrap_or_default(),
        ),
    ];
    if let Some(t) = &spec.turbulence {
        meta.push((
            "beaver_mc.turbulence.convention".into(),
            t.convention.label().into(),
        ));
        meta.push(("beaver_mc.turbulence.source".into(), t.source.clone()));
        meta.push((
            "beaver_mc.turbulence.lengths_in_convention_m".into(),
            format!("{:?}", t.params.length_in(t.convention)),
        ));
    }
    if let Some(c) = &out.control {
        meta.push((
            "beaver_mc.saturated_fraction".into(),
            c.saturated_fraction.to_string(),
        ));
    }
    super::parquet::write_f64_table(path, &names, cols, &meta)
}
