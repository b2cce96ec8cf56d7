//! The Python bindings of beaver-mc: the native module `beaver_mc._native`, which the
//! pure-Python package `beaver_mc` (python/beaver_mc/) wraps into its documented API.
//!
//! Every function calls the library's front door ([`beaver_mc::trim`],
//! [`beaver_mc::simulate`], [`beaver_mc::execute`], …), never the CLI. Settings arrive
//! as JSON text of keyword arguments (so the library's own parsers and their messages
//! apply, as on the command line); results leave as JSON text, numpy arrays or Arrow
//! streams (the PyCapsule interface, without copies). Library errors become the
//! exception classes of `beaver_mc.errors` ([`errors::to_py`]). A Rust panic never
//! crosses into Python: PyO3 turns one into `PanicException`, and the package's tests
//! fail on any.

use pyo3::prelude::*;

mod campaign;
mod dataset;
mod errors;
mod oneshot;
mod records;

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(oneshot::trim, m)?)?;
    m.add_function(wrap_pyfunction!(oneshot::linearize, m)?)?;
    m.add_function(wrap_pyfunction!(oneshot::bode, m)?)?;
    m.add_function(wrap_pyfunction!(oneshot::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::run_campaign, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::campaign_info, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::open, m)?)?;
    m.add_function(wrap_pyfunction!(records::check_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(records::check_table, m)?)?;
    m.add_class::<oneshot::NativeRun>()?;
    m.add_class::<dataset::NativeDataset>()?;
    m.add_class::<dataset::NativeAnalysis>()?;
    m.add_class::<records::NativeCheck>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "NUMERICS_VERSION",
        beaver_mc::dataset::blocks::NUMERICS_VERSION,
    )?;
    Ok(())
}

/// JSON text of a serialisable value (the library's own serialisations).
fn json_text<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| {
        pyo3::exceptions::PyRuntimeError::new_err(format!("serialising a result: {e}"))
    })
}

/// Parse keyword arguments passed as JSON text by the Python layer.
fn settings_value(text: &str) -> PyResult<serde_json::Value> {
    serde_json::from_str(text)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("settings: {e}")))
}
