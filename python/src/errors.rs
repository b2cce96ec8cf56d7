//! Library errors as the exceptions of `beaver_mc.errors`: the class by the error's
//! kind, the library's one-line message (the CLI's without its command-line advice),
//! and the error's fields as attributes (`key`, `file`, `filename`, `errno`, …).

use beaver_mc::error::{Error, ErrorKind};
use pyo3::prelude::*;
use pyo3::types::PyList;

/// The Python exception of `e`.
pub fn to_py(e: Error) -> PyErr {
    Python::attach(|py| build(py, &e).unwrap_or_else(|err| err))
}

/// `Result` of the library into `PyResult`.
pub trait OrPy<T> {
    /// The library's error as its Python exception.
    fn or_py(self) -> PyResult<T>;
}

impl<T> OrPy<T> for beaver_mc::error::Result<T> {
    fn or_py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

fn class_of(e: &Error) -> &'static str {
    match e.kind() {
        ErrorKind::Spec | ErrorKind::InvalidInput => "SpecError",
        ErrorKind::TrimImpossible | ErrorKind::TrimNoConvergence => "TrimError",
        ErrorKind::Damaged | ErrorKind::NumericsMismatch => "DatasetDamaged",
        ErrorKind::DatasetIncomplete => "DatasetIncomplete",
        ErrorKind::DatasetExists => "DatasetExists",
        ErrorKind::OtherCampaign => "DatasetConflict",
        ErrorKind::Format => "FormatError",
        ErrorKind::Io => "BeaverOSError",
        _ => "BeaverError",
    }
}

fn build(py: Python<'_>, e: &Error) -> PyResult<PyErr> {
    let module = py.import("beaver_mc.errors")?;
    let class = module.getattr(class_of(e))?;
    let exc = class.call1((e.to_string(),))?;
    exc.setattr("kind", format!("{:?}", e.kind()))?;
    match e {
        Error::Spec { file, key, .. } => {
            exc.setattr("file", file)?;
            exc.setattr("key", key.clone())?;
        }
        Error::InvalidInput { what, .. } => {
            exc.setattr("key", what)?;
        }
        Error::RecordsTooShort { column, .. } => {
            exc.setattr("key", format!("records.{column}"))?;
        }
        Error::TheoryTooLong { .. } => exc.setattr("key", "noise_dt")?,
        Error::CellTrim { file, cell, .. } => {
            exc.setattr("file", file)?;
            exc.setattr("cell", cell)?;
        }
        Error::Damaged { dir, problems, .. } => {
            exc.setattr("dir", dir)?;
            let p: Vec<String> = problems.iter().map(|d| d.to_string()).collect();
            exc.setattr("problems", PyList::new(py, p)?)?;
        }
        Error::DatasetIncomplete {
            dir,
            committed,
            total,
        } => {
            exc.setattr("dir", dir)?;
            exc.setattr("committed", committed)?;
            exc.setattr("total", total)?;
        }
        Error::DatasetExists { dir } => exc.setattr("filename", dir)?,
        Error::Io { path, source } => {
            exc.setattr("filename", path)?;
            if let Some(n) = source.raw_os_error() {
                exc.setattr("errno", n)?;
            }
            exc.setattr("strerror", source.to_string())?;
        }
        _ => {}
    }
    Ok(PyErr::from_value(exc))
}

/// A run whose trim failed: bad input, as `beaver-mc simulate` says of it.
pub fn trim_failed(message: &str) -> PyErr {
    Python::attach(|py| {
        let exc = py
            .import("beaver_mc.errors")?
            .getattr("TrimError")?
            .call1((message,))?;
        exc.setattr("kind", "TrimFailed")?;
        Ok::<_, PyErr>(PyErr::from_value(exc))
    })
    .unwrap_or_else(|e| e)
}

/// A `SpecError` of the bindings' own checks (a setting of the Python call).
pub fn spec_error(file: &str, key: Option<&str>, message: &str) -> PyErr {
    to_py(Error::Spec {
        file: file.to_string(),
        key: key.map(str::to_string),
        message: message.to_string(),
    })
}
