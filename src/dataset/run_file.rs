//! A single run's file (`beaver-mc simulate --out FILE`): one row per output time,
//! one column per channel of [`crate::sim::CHANNELS`], the spec, status and solver statistics as
//! key-value metadata (docs/dataset.md "Single-run files").

use crate::error::Result;
use crate::sim::{RunOutput, RunSpec};

/// Write a run's time series to `path` (one row per output time, one column per
/// channel of [`crate::sim::CHANNELS`]), with the spec, status and solver statistics as metadata.
pub fn write_run(path: &std::path::Path, spec: &RunSpec, out: &RunOutput) -> Result<()> {
    let names = crate::sim::written_channels(spec.rotational());
    let cols: Vec<&[f64]> = out.channels[..names.len()]
        .iter()
        .map(|c| c.as_slice())
        .collect();
    write_run_channels(path, spec, out, &cols)
}

/// As [`write_run`], the written channels ([`crate::sim::written_channels`], in order)
/// given as slices held elsewhere (`out`'s own channels are not read): the Python
/// package writes a run from its Arrow buffers, the same file as `simulate` writes.
pub fn write_run_channels(
    path: &std::path::Path,
    spec: &RunSpec,
    out: &RunOutput,
    cols: &[&[f64]],
) -> Result<()> {
    let names = crate::sim::written_channels(spec.rotational());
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
    super::parquet::write_f64_table(path, names, cols, &meta)
}
