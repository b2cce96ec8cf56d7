//! A dataset from Python: `open(dir)`, its tables as Arrow streams that read the
//! committed parts only (each part checked against its marker before it is decoded),
//! `verify()` and `analyze()` with the verdict tables as Arrow.

use crate::errors::OrPy;
use crate::json_text;
use arrow_array::{RecordBatch, RecordBatchReader};
use arrow_schema::{ArrowError, Schema, SchemaRef};
use beaver_mc::analysis::{Analysis, AnalyzeOptions};
use beaver_mc::dataset::reader::Dataset;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3_arrow::{PyRecordBatchReader, PyTable};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// `open(dir)`.
#[pyfunction]
pub fn open(dir: PathBuf) -> PyResult<NativeDataset> {
    Ok(NativeDataset {
        ds: beaver_mc::open(&dir).or_py()?,
    })
}

/// An opened dataset.
#[pyclass(frozen, module = "beaver_mc._native")]
pub struct NativeDataset {
    ds: Dataset,
}

/// The schema of `b` without its key-value metadata (which differs from part to part).
fn bare(schema: &Schema) -> SchemaRef {
    Arc::new(Schema::new(schema.fields().clone()))
}

/// A table's committed parts, read lazily, a part at a time in block order.
struct PartsReader {
    ds: Dataset,
    parts: VecDeque<(u64, PathBuf)>,
    pending: VecDeque<RecordBatch>,
    schema: SchemaRef,
}

impl PartsReader {
    fn new(ds: Dataset, table: &str) -> beaver_mc::error::Result<Self> {
        let mut parts: VecDeque<_> = ds.part_list(table).into();
        let mut pending = VecDeque::new();
        let mut schema = Arc::new(Schema::empty());
        // The first part gives the schema (and its damage is raised here, as a
        // DatasetDamaged of the package, before any row is handed over).
        if let Some((block, path)) = parts.pop_front() {
            let batches = ds.read_part(block, &path)?;
            if let Some(b) = batches.first() {
                schema = bare(&b.schema());
            }
            pending.extend(batches);
        }
        Ok(PartsReader {
            ds,
            parts,
            pending,
            schema,
        })
    }
}

impl Iterator for PartsReader {
    type Item = Result<RecordBatch, ArrowError>;
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(b) = self.pending.pop_front() {
                return Some(RecordBatch::try_new(
                    self.schema.clone(),
                    b.columns().to_vec(),
                ));
            }
            let (block, path) = self.parts.pop_front()?;
            match self.ds.read_part(block, &path) {
                Ok(batches) => self.pending.extend(batches),
                Err(e) => return Some(Err(ArrowError::ExternalError(Box::new(e)))),
            }
        }
    }
}

impl RecordBatchReader for PartsReader {
    fn schema(&self) -> SchemaRef {
        self.schema.clone()
    }
}

#[pymethods]
impl NativeDataset {
    /// The manifest as written, JSON.
    fn manifest_json(&self) -> PyResult<String> {
        json_text(&self.ds.manifest)
    }

    /// Blocks of the campaign.
    #[getter]
    fn n_blocks(&self) -> u64 {
        self.ds.n_blocks
    }

    /// Committed blocks.
    #[getter]
    fn blocks_committed(&self) -> u64 {
        self.ds.markers.len() as u64
    }

    /// The folder.
    #[getter]
    fn dir(&self) -> PathBuf {
        self.ds.dir.clone()
    }

    /// Table `name` (`runs`, `psd`, `timeseries`, `crossings`) as an Arrow stream over
    /// the committed parts.
    fn table(&self, name: &str) -> PyResult<PyRecordBatchReader> {
        if !["runs", "psd", "timeseries", "crossings"].contains(&name) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "no table {name}: the tables are runs, psd, timeseries and crossings"
            )));
        }
        let r = PartsReader::new(self.ds.clone(), name).or_py()?;
        Ok(PyRecordBatchReader::new(Box::new(r)))
    }

    /// The `stats/` tables written by `analyze` (name → Arrow table); empty when none.
    fn stats(&self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        let out = PyDict::new(py);
        let dir = self.ds.dir.join("stats");
        let Ok(entries) = std::fs::read_dir(&dir) else {
            return Ok(out.unbind());
        };
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
            .collect();
        files.sort();
        for f in files {
            let (batches, _) = beaver_mc::dataset::parquet::read_parquet(&f).or_py()?;
            let schema = batches
                .first()
                .map_or_else(|| Arc::new(Schema::empty()), |b| bare(&b.schema()));
            let batches = rebatch(&schema, batches)?;
            let stem = f
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            out.set_item(stem, PyTable::try_new(batches, schema)?)?;
        }
        Ok(out.unbind())
    }

    /// `verify()`: the integrity check as JSON (blocks, problems by block).
    fn verify_json(&self, py: Python<'_>) -> PyResult<String> {
        let dir = self.ds.dir.clone();
        let v = py.detach(|| beaver_mc::verify(&dir)).or_py()?;
        let problems: Vec<serde_json::Value> = v
            .problems
            .iter()
            .map(|(b, d)| {
                serde_json::json!({
                    "block": if *b == u64::MAX { None } else { Some(*b) },
                    "problems": d.iter().map(|x| x.to_string()).collect::<Vec<_>>(),
                    "fatal": d.iter().any(beaver_mc::error::Damage::is_fatal),
                })
            })
            .collect();
        json_text(&serde_json::json!({
            "intact": v.intact(),
            "blocks_committed": v.blocks_committed,
            "blocks_total": v.blocks_total,
            "problems": problems,
        }))
    }

    /// `analyze(...)`.
    #[pyo3(signature = (allow_partial=false, gate_response=false, verify=true))]
    fn analyze(
        &self,
        py: Python<'_>,
        allow_partial: bool,
        gate_response: bool,
        verify: bool,
    ) -> PyResult<NativeAnalysis> {
        let opts = AnalyzeOptions::default()
            .allow_partial(allow_partial)
            .gate_response(gate_response)
            .no_verify(!verify);
        let dir = self.ds.dir.clone();
        let an = py.detach(|| beaver_mc::analyze(&dir, &opts)).or_py()?;
        Ok(NativeAnalysis { an, dir })
    }
}

fn rebatch(schema: &SchemaRef, batches: Vec<RecordBatch>) -> PyResult<Vec<RecordBatch>> {
    batches
        .into_iter()
        .map(|b| RecordBatch::try_new(schema.clone(), b.columns().to_vec()))
        .collect::<Result<_, _>>()
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}

/// What `analyze` found.
#[pyclass(frozen, module = "beaver_mc._native")]
pub struct NativeAnalysis {
    an: Analysis,
    dir: PathBuf,
}

#[pymethods]
impl NativeAnalysis {
    /// Every gating verdict passed (and the evidence suffices).
    #[getter]
    fn passed(&self) -> bool {
        self.an.pass
    }

    /// The whole analysis as JSON, as `beaver-mc analyze --json` prints it.
    fn json(&self) -> PyResult<String> {
        json_text(&self.an)
    }

    /// The verdict tables (`verdicts`, `ensemble_psd`, `departures`) as Arrow tables.
    fn tables(&self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        let out = PyDict::new(py);
        for (name, schema, batch) in beaver_mc::analysis::stats_tables(&self.an).or_py()? {
            out.set_item(name, PyTable::try_new(vec![batch], schema)?)?;
        }
        Ok(out.unbind())
    }

    /// Write the `stats/` tables into `dir` (refused inside the dataset's own folders).
    fn write_stats(&self, py: Python<'_>, dir: PathBuf) -> PyResult<()> {
        beaver_mc::dataset::integrity::refuse_output_inside(&self.dir, &dir, "stats").or_py()?;
        py.detach(|| {
            std::fs::create_dir_all(&dir).map_err(|e| beaver_mc::Error::Io {
                path: dir.display().to_string(),
                source: Arc::new(e),
            })?;
            beaver_mc::analysis::write_stats(&dir, &self.an)
        })
        .or_py()
    }

    /// Write the report (pictures and index.html) into `dir`; the files written.
    fn report(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<PathBuf>> {
        beaver_mc::dataset::integrity::refuse_output_inside(&self.dir, &dir, "out").or_py()?;
        py.detach(|| beaver_mc::analysis::report::write_report(&self.an, Path::new(&dir)))
            .or_py()
    }
}
