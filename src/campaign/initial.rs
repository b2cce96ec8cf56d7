//! The campaign key `operating_point.initial` (docs/linear.md): every run of the group
//! starts from a saved initial condition instead of a trim.

use super::spec::spec_err;
use super::spec::OperatingPoint;
use crate::error::{Error, Result};
use crate::sim::InitialCondition;
use std::path::Path;

/// The initial condition of a group, read from its file (relative to the campaign file
/// `file`), if the group names one.
pub(super) fn load(
    file: &str,
    prefix: &str,
    op: &OperatingPoint,
) -> Result<Option<InitialCondition>> {
    let Some(p) = &op.initial else {
        return Ok(None);
    };
    let path = Path::new(p);
    let path = if path.is_absolute() {
        path.to_path_buf()
    } else {
        Path::new(file).parent().unwrap_or(Path::new("")).join(path)
    };
    InitialCondition::read(&path).map(Some).map_err(|e| {
        let why = match e {
            Error::InvalidInput { why, .. } => why,
            other => other.to_string(),
        };
        spec_err(file, &format!("{prefix}operating_point.initial"), why)
    })
}

/// With `initial` the file gives the operating point: the trim keys are refused when
/// written (not their defaults), and so is the linear model (linearised at a trim).
pub(super) fn refuse_op_keys(file: &str, prefix: &str, op: &OperatingPoint) -> Result<()> {
    if op.initial.is_none() {
        return Ok(());
    }
    let d = OperatingPoint::default();
    let written = [
        ("speed", op.speed != d.speed),
        ("altitude", op.altitude != d.altitude),
        ("flaps", op.flaps != d.flaps),
        ("rpm", op.rpm != d.rpm),
        ("gamma", op.gamma != d.gamma),
    ];
    if let Some((k, _)) = written.iter().find(|(_, w)| *w) {
        return Err(spec_err(
            file,
            &format!("{prefix}operating_point.{k}"),
            "is not used with operating_point.initial (the file gives the operating point); remove one of them",
        ));
    }
    if op.model.values().iter().any(|m| m == "linear") {
        return Err(spec_err(
            file,
            &format!("{prefix}operating_point.model"),
            "the linear model is linearised at a trim, and operating_point.initial gives none",
        ));
    }
    Ok(())
}
