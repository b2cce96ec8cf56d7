//! A single run's file (`beaver-mc simulate --out FILE`): one row per output time,
//! one column per channel of [`crate::sim::CHANNELS`], the spec, status and solver statistics as
//! key-value metadata (docs/dataset.md "Single-run files").

use crate::error::Result;
use crate::sim::{RunOutput, RunSpec};

/// Write a run's time series to `path` (one row per output time, one column per
/// channel of [`crate::sim::CHANNELS`]), with the spec, status and solver statistics as metadata.
pub fn write_run(path: &std::path::Path, spec: &RunSpec, out: &RunOutput) -> Result<()> {
    let names = crate::sim::written_channels(spec.rotational());
    let mut cols: Vec<&[f64]> = out.channels[..names.len()]
        .iter()
        .map(|c| c.as_slice())
        .collect();
    // A closed-loop run's controller channels follow the others.
    let mut names: Vec<&str> = names.to_vec();
    if let Some(c) = &out.control {
        names.extend(c.names.iter().map(String::as_str));
        cols.extend(c.channels.iter().map(Vec::as_slice));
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
    super::parquet::write_f64_table(path, &names, &cols, &meta)
}
