//! The one-shot calls: trim, linearize, bode and one run (`simulate`), whose time
//! series is handed to Python as Arrow buffers that it reads in place.

use crate::errors::OrPy;
use crate::{json_text, settings_value};
use arrow_array::{ArrayRef, Float64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use beaver_mc::bode::{BodeModel, BodeRequest};
use beaver_mc::fixed::FixedStates;
use beaver_mc::sim::{OpSettings, RunOutput, RunSpec, SimSettings};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3_arrow::PyTable;
use std::path::PathBuf;
use std::sync::Arc;

/// `trim(**settings)`: the trim's JSON, as `beaver-mc trim --json` prints it.
#[pyfunction]
pub fn trim(py: Python<'_>, settings: &str) -> PyResult<String> {
    let op = OpSettings::from_json(&settings_value(settings)?, "trim()").or_py()?;
    let t = py.detach(|| beaver_mc::trim(&op.spec())).or_py()?;
    json_text(&t.to_json())
}

fn matrix<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    at: impl Fn(usize, usize) -> f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let v: Vec<f64> = (0..rows)
        .flat_map(|i| (0..cols).map(move |j| (i, j)))
        .map(|(i, j)| at(i, j))
        .collect();
    PyArray1::from_vec(py, v).reshape([rows, cols])
}

/// `linearize(**settings, fix=...)`: a dict of the trim's JSON (`trim`), A, B, C, D as
/// numpy arrays (of the reduced model when states are fixed), the state, input and
/// output names, the modes' JSON and the eigenvalues of A.
#[pyfunction]
#[pyo3(signature = (settings, fix=None))]
pub fn linearize<'py>(
    py: Python<'py>,
    settings: &str,
    fix: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    use beaver_mc::linearize::{N_OUTPUTS, OUTPUT_NAMES};
    use beaver_mc::model::{INPUT_NAMES, STATE_NAMES};
    let op = OpSettings::from_json(&settings_value(settings)?, "linearize()").or_py()?;
    let fixed = FixedStates::parse_list("fix", fix.unwrap_or("")).or_py()?;
    let lin = py
        .detach(|| beaver_mc::linearize(&op.spec(), fixed))
        .or_py()?;
    let r = beaver_mc::fixed::reduce(&lin.model, fixed);
    let n = r.states.len();
    let out = PyDict::new(py);
    out.set_item("trim", json_text(&lin.trim.to_json())?)?;
    out.set_item("A", matrix(py, n, n, |i, j| r.a[(i, j)])?)?;
    out.set_item("B", matrix(py, n, 12, |i, j| r.b[(i, j)])?)?;
    out.set_item("C", matrix(py, N_OUTPUTS, n, |i, j| r.c[(i, j)])?)?;
    out.set_item("D", matrix(py, N_OUTPUTS, 12, |i, j| r.d[(i, j)])?)?;
    let names: Vec<&str> = r.states.iter().map(|&i| STATE_NAMES[i]).collect();
    out.set_item("state_names", names)?;
    out.set_item("input_names", INPUT_NAMES.to_vec())?;
    out.set_item("output_names", OUTPUT_NAMES.to_vec())?;
    out.set_item("fixed", fixed.names())?;
    out.set_item("modes", json_text(&lin.modes)?)?;
    let eig: Vec<[f64; 2]> = r.eigenvalues().iter().map(|l| [l.re, l.im]).collect();
    out.set_item("eigenvalues", eig)?;
    Ok(out)
}

/// `bode(input, **settings, ...)`: the frequencies, and per output its magnitude and
/// phase, as numpy arrays, plus `beaver-mc bode --json`'s JSON.
#[pyfunction]
#[pyo3(signature = (settings, input, model="lon", outputs=None, fix=None, from_radps=0.01, to_radps=100.0, points=200))]
#[allow(clippy::too_many_arguments)]
pub fn bode<'py>(
    py: Python<'py>,
    settings: &str,
    input: &str,
    model: &str,
    outputs: Option<Vec<String>>,
    fix: Option<&str>,
    from_radps: f64,
    to_radps: f64,
    points: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let op = OpSettings::from_json(&settings_value(settings)?, "bode()").or_py()?;
    let req = BodeRequest::new(input)
        .model(BodeModel::from_name(model).or_py()?)
        .outputs(outputs.unwrap_or_default())
        .fixed(FixedStates::parse_list("fix", fix.unwrap_or("")).or_py()?)
        .frequencies(from_radps, to_radps, points);
    let b = py.detach(|| beaver_mc::bode(&op.spec(), &req)).or_py()?;
    let out = PyDict::new(py);
    out.set_item(
        "frequency_radps",
        PyArray1::from_slice(py, &b.frequency_radps),
    )?;
    let per = PyDict::new(py);
    for (name, unit, r) in &b.outputs {
        let d = PyDict::new(py);
        d.set_item("unit", *unit)?;
        d.set_item("magnitude_db", PyArray1::from_slice(py, &r.magnitude_db))?;
        d.set_item("phase_deg", PyArray1::from_slice(py, &r.phase_deg))?;
        per.set_item(name, d)?;
    }
    out.set_item("outputs", per)?;
    out.set_item("json", json_text(&b.to_json())?)?;
    Ok(out)
}

/// One run: its spec and output (channels moved into Arrow buffers, not copied).
#[pyclass(frozen, module = "beaver_mc._native")]
pub struct NativeRun {
    spec: RunSpec,
    out: RunOutput,
    batch: RecordBatch,
}

/// `simulate(**settings)`: one run, as `beaver-mc simulate` makes it.
#[pyfunction]
pub fn simulate(py: Python<'_>, settings: &str) -> PyResult<NativeRun> {
    let s = SimSettings::from_json(&settings_value(settings)?, "simulate()").or_py()?;
    let spec = s.run_spec().or_py()?;
    let mut out = py.detach(|| beaver_mc::simulate(&spec)).or_py()?;
    if out.status == beaver_mc::sim::Status::TrimFailed {
        // As the command says of the same point: bad input, no run.
        return Err(crate::errors::trim_failed(&out.message));
    }
    // The columns `simulate --out` writes: the channels, then a closed-loop run's
    // controller channels (their names stay in `out` for `write`).
    let names: Vec<String> = beaver_mc::dataset::run_columns(&spec, &out)
        .into_iter()
        .map(str::to_string)
        .collect();
    let mut channels = std::mem::take(&mut out.channels);
    channels.truncate(beaver_mc::sim::written_channels(spec.rotational()).len());
    if let Some(c) = out.control.as_mut() {
        channels.extend(std::mem::take(&mut c.channels));
    }
    let fields: Vec<Field> = names
        .iter()
        .map(|n| Field::new(n, DataType::Float64, false))
        .collect();
    // Float64Array::from(Vec) takes the Vec's allocation as its buffer: no copy.
    let arrays: Vec<ArrayRef> = channels
        .into_iter()
        .map(|c| Arc::new(Float64Array::from(c)) as ArrayRef)
        .collect();
    let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(NativeRun { spec, out, batch })
}

#[pymethods]
impl NativeRun {
    /// How the run ended (`completed`, `failed`, …).
    #[getter]
    fn status(&self) -> &'static str {
        self.out.status.name()
    }

    /// Why, when not completed.
    #[getter]
    fn message(&self) -> &str {
        &self.out.message
    }

    /// The summary as JSON: status, message, t_end_s, the solver's statistics.
    fn summary_json(&self) -> PyResult<String> {
        json_text(&serde_json::json!({
            "status": self.out.status.name(),
            "message": self.out.message,
            "t_end_s": self.out.t_end_s,
            "stats": self.out.stats,
            "rows": self.batch.num_rows(),
        }))
    }

    /// The run spec as JSON (as the single-run file's metadata holds it).
    fn spec_json(&self) -> PyResult<String> {
        json_text(&self.spec)
    }

    /// The time series: an Arrow table over the run's own buffers.
    fn timeseries(&self) -> PyResult<PyTable> {
        PyTable::try_new(vec![self.batch.clone()], self.batch.schema())
    }

    /// Address of channel `name`'s values (to check that readers share the buffer).
    fn buffer_address(&self, name: &str) -> PyResult<usize> {
        let c = self
            .batch
            .column_by_name(name)
            .ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(format!("no channel {name}")))?;
        let a = c
            .as_any()
            .downcast_ref::<Float64Array>()
            .expect("channels are Float64");
        Ok(a.values().as_ptr() as usize)
    }

    /// Write the run's Parquet file, the same file as `beaver-mc simulate --out PATH`.
    fn write(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let cols: Vec<&[f64]> = self
            .batch
            .columns()
            .iter()
            .map(|c| {
                c.as_any()
                    .downcast_ref::<Float64Array>()
                    .expect("channels are Float64")
                    .values()
                    .as_ref()
            })
            .collect();
        py.detach(|| beaver_mc::dataset::write_run_channels(&path, &self.spec, &self.out, &cols))
            .or_py()
    }
}
