//! `check_series(records, ...)`: records made elsewhere judged as the `check-series`
//! command judges them. numpy records are read in place (each run's record a borrowed
//! slice of the caller's buffer, judged with the GIL released); Arrow and polars
//! tables are split by their run column as a file's rows are.

use crate::errors::OrPy;
use crate::{json_text, settings_value};
use beaver_mc::check_series::{
    check_slices, records_from_batches, CheckOptions, Sampling, SeriesCheck, SeriesSpec,
};
use beaver_mc::names::Named;
use beaver_mc::turbulence::{Axis, LengthConvention, Spectrum};
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use pyo3_arrow::input::AnyRecordBatch;

/// One verdict of records.
#[pyclass(frozen, module = "beaver_mc._native")]
pub struct NativeCheck {
    check: SeriesCheck,
}

#[pymethods]
impl NativeCheck {
    /// Every verdict passed.
    #[getter]
    fn passed(&self) -> bool {
        self.check.pass
    }

    /// The check as JSON, as `beaver-mc check-series --json` prints it.
    fn json(&self) -> PyResult<String> {
        json_text(&self.check)
    }

    /// Write the check's report (PSD against theory per series) into `dir`.
    fn report(&self, py: Python<'_>, dir: std::path::PathBuf, title: &str) -> PyResult<usize> {
        py.detach(|| beaver_mc::check_series::plot::write_report(&self.check, title, &dir))
            .map(|f| f.len())
            .or_py()
    }
}

fn bad(what: &str, why: String) -> PyErr {
    crate::errors::to_py(beaver_mc::Error::invalid(what, why))
}

/// The check's options from the call's settings (JSON: fs, speed, spectrum,
/// sampling, noise_dt, length_convention, nperseg, run_column).
fn options(settings: &serde_json::Value) -> PyResult<CheckOptions> {
    let num = |k: &str| -> PyResult<Option<f64>> {
        match settings.get(k) {
            None | Some(serde_json::Value::Null) => Ok(None),
            Some(v) => v
                .as_f64()
                .map(Some)
                .ok_or_else(|| bad(k, format!("expected a number, got {v}"))),
        }
    };
    let text = |k: &str, default: &str| -> PyResult<String> {
        match settings.get(k) {
            None | Some(serde_json::Value::Null) => Ok(default.to_string()),
            Some(v) => v
                .as_str()
                .map(str::to_string)
                .ok_or_else(|| bad(k, format!("expected a string, got {v}"))),
        }
    };
    let fs = num("fs")?.ok_or_else(|| bad("fs", "the sample rate [Hz] is required".into()))?;
    let speed =
        num("speed")?.ok_or_else(|| bad("speed", "the airspeed [m/s] is required".into()))?;
    let sampling = match (text("sampling", "exact")?.as_str(), num("noise_dt")?) {
        ("exact", None) => Sampling::Exact,
        ("exact", Some(_)) => return Err(bad("noise_dt", "applies to sampling='zoh' only".into())),
        ("zoh", Some(noise_dt_s)) => Sampling::Zoh { noise_dt_s },
        ("zoh", None) => return Err(bad("noise_dt", "sampling='zoh' needs noise_dt [s]".into())),
        (other, _) => {
            return Err(bad(
                "sampling",
                format!("expected exact or zoh, got '{other}'"),
            ))
        }
    };
    let nperseg = match settings.get("nperseg") {
        None | Some(serde_json::Value::Null) => None,
        Some(v) => Some(
            v.as_u64()
                .ok_or_else(|| bad("nperseg", format!("expected a whole number, got {v}")))?
                as usize,
        ),
    };
    Ok(CheckOptions::new(fs, speed)
        .spectrum(text("spectrum", "dryden")?.parse::<Spectrum>().or_py()?)
        .sampling(sampling)
        .length_convention(
            LengthConvention::from_name(
                "length_convention",
                &text("length_convention", "mil-f-8785c")?,
            )
            .or_py()?,
        )
        .run_column(&text("run_column", "run_index")?)
        .nperseg(nperseg))
}

/// A series spec from (column, component, sigma, length).
fn series_spec(
    (column, component, sigma_mps, length_m): (String, String, f64, f64),
) -> PyResult<SeriesSpec> {
    let axis = match component.as_str() {
        "u" => Axis::U,
        "v" => Axis::V,
        "w" => Axis::W,
        other => {
            return Err(bad(
                "component",
                format!("expected u, v or w, got '{other}'"),
            ))
        }
    };
    Ok(SeriesSpec {
        column,
        axis,
        sigma_mps,
        length_m,
    })
}

/// `check_arrays(records, runs, spec, settings)`: one series given as one float64
/// array per run, read without a copy.
#[pyfunction]
pub fn check_arrays(
    py: Python<'_>,
    records: Vec<PyReadonlyArray1<'_, f64>>,
    runs: Vec<String>,
    spec: (String, String, f64, f64),
    settings: &str,
) -> PyResult<NativeCheck> {
    let opts = options(&settings_value(settings)?)?;
    let spec = series_spec(spec)?;
    let slices: Vec<&[f64]> = records
        .iter()
        .map(|a| {
            a.as_slice().map_err(|_| {
                bad(
                    "records",
                    "a record is not a contiguous float64 array".into(),
                )
            })
        })
        .collect::<PyResult<_>>()?;
    let check = py
        .detach(|| check_slices(&runs, &[slices], std::slice::from_ref(&spec), &opts))
        .or_py()?;
    Ok(NativeCheck { check })
}

/// `check_table(table, specs, settings)`: the series of an Arrow or polars table (one
/// row per sample, a run column), as the command reads them from a file.
#[pyfunction]
pub fn check_table(
    py: Python<'_>,
    table: AnyRecordBatch,
    specs: Vec<(String, String, f64, f64)>,
    settings: &str,
) -> PyResult<NativeCheck> {
    let opts = options(&settings_value(settings)?)?;
    let specs: Vec<SeriesSpec> = specs
        .into_iter()
        .map(series_spec)
        .collect::<PyResult<_>>()?;
    let reader = table.into_reader()?;
    let batches = reader
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| bad("records", format!("reading the table: {e}")))?;
    let columns: Vec<&str> = specs.iter().map(|s| s.column.as_str()).collect();
    let check = py
        .detach(|| {
            let records = records_from_batches(
                std::path::Path::new("<table>"),
                &batches,
                &opts.run_column,
                &columns,
            )?;
            beaver_mc::check_series::check_records(&records, &specs, &opts)
        })
        .or_py()?;
    Ok(NativeCheck { check })
}
