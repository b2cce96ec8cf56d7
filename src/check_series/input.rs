//! Reading the records of `check-series`: a Parquet or CSV table in long form, one row
//! per sample, a run column and the series columns. A run's rows, in row order, are its
//! record; runs are numbered in the order of their first row.
//!
//! Every failure to read the input is bad input ([`Error::InvalidInput`], exit status 2):
//! the file is the user's, nothing of the engine's is at stake.

use crate::error::{Error, Result};
use arrow_array::{Array, RecordBatch};
use arrow_schema::DataType;
use std::collections::HashMap;
use std::path::Path;

/// The records of one file: per requested column, one series per run.
#[derive(Debug, Clone, PartialEq)]
pub struct Records {
    /// Each run's value in the run column, as text, in the order of first appearance.
    pub runs: Vec<String>,
    /// Per requested column (in the order asked): per run, its samples in row order.
    pub series: Vec<Vec<Vec<f64>>>,
}

/// Table formats read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Parquet,
    Csv,
}

fn bad(path: &Path, why: impl std::fmt::Display) -> Error {
    Error::invalid("FILE", format!("{}: {why}", path.display()))
}

/// Parquet by the magic bytes `PAR1` (whatever the name) or the extension
/// `.parquet`/`.pq`, CSV otherwise. Only a regular file is read (a FIFO or a device is
/// refused before anything is read from it).
fn format_of(path: &Path) -> Result<Format> {
    use crate::sim::limits::{open_regular, ReadRefusal};
    use std::io::Read;
    let f = open_regular(path).map_err(|r| match r {
        ReadRefusal::Io(e) => bad(path, e),
        ReadRefusal::Refused(why) => bad(path, why),
    })?;
    let mut magic = Vec::with_capacity(4);
    f.take(4)
        .read_to_end(&mut magic)
        .map_err(|e| bad(path, e))?;
    if magic == b"PAR1" {
        return Ok(Format::Parquet);
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    Ok(match ext.as_deref() {
        Some("parquet" | "pq") => Format::Parquet,
        _ => Format::Csv,
    })
}

/// Longest CSV line read \[bytes\]: a line longer than this (a file of NUL bytes, a
/// binary file) is refused as soon as it is seen, before it fills memory.
pub const MAX_CSV_LINE_BYTES: usize = 1 << 20;

/// A reader that fails once a line exceeds [`MAX_CSV_LINE_BYTES`].
struct LineBound<R> {
    inner: R,
    since_newline: usize,
}

impl<R: std::io::Read> std::io::Read for LineBound<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            if b == b'\n' {
                self.since_newline = 0;
            } else {
                self.since_newline += 1;
                if self.since_newline > MAX_CSV_LINE_BYTES {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidData,
                        format!(
                            "a line longer than {} MiB: not a CSV table",
                            MAX_CSV_LINE_BYTES >> 20
                        ),
                    ));
                }
            }
        }
        Ok(n)
    }
}

/// Read `columns` of the file at `path`, split into records by `run_column`.
pub fn read_records(path: &Path, run_column: &str, columns: &[&str]) -> Result<Records> {
    let (runs, values) = match format_of(path)? {
        Format::Parquet => read_parquet_columns(path, run_column, columns)?,
        Format::Csv => read_csv_columns(path, run_column, columns)?,
    };
    Ok(split_by_run(&runs, &values))
}

/// Rows grouped by run (order of first appearance), row order kept within a run.
fn split_by_run(runs: &[String], values: &[Vec<f64>]) -> Records {
    let mut index: HashMap<&str, usize> = HashMap::new();
    let mut order: Vec<String> = vec![];
    let mut of_row = Vec::with_capacity(runs.len());
    for r in runs {
        let next = order.len();
        let k = *index.entry(r.as_str()).or_insert(next);
        if k == next {
            order.push(r.clone());
        }
        of_row.push(k);
    }
    let series = values
        .iter()
        .map(|col| {
            let mut per_run = vec![vec![]; order.len()];
            for (&k, &x) in of_row.iter().zip(col) {
                per_run[k].push(x);
            }
            per_run
        })
        .collect();
    Records {
        runs: order,
        series,
    }
}

type Columns = (Vec<String>, Vec<Vec<f64>>);

fn read_parquet_columns(path: &Path, run_column: &str, columns: &[&str]) -> Result<Columns> {
    let (batches, _) = crate::dataset::parquet::read_parquet(path).map_err(|e| match e {
        Error::Io { source, .. } => bad(path, source),
        e @ (Error::Format { .. } | Error::Content { .. }) => {
            let m = e.output_detail().unwrap_or_default();
            if let Some(codec) = m.rsplit("Disabled feature at compile time: ").next().filter(|_| m.contains("Disabled feature at compile time: ")) {
                let codec = codec.trim();
                Error::invalid(
                    "FILE",
                    format!(
                        "{}: compressed with {codec}, which this build does not read (it reads uncompressed, snappy, gzip, lz4 and brotli Parquet; zstd would need a C library: rewrite the file with one of those, e.g. polars' write_parquet(compression=\"lz4\"))",
                        path.display()
                    ),
                )
            } else {
                Error::invalid("FILE", format!("not a readable Parquet file: {m}"))
            }
        }
        other => other,
    })?;
    columns_of_batches(path, &batches, run_column, columns)
}

/// The records of a table already in memory (`source` names it in errors): `columns`
/// split by `run_column`, as [`read_records`] splits a file's (the Python package's
/// Arrow and polars tables).
pub fn records_from_batches(
    source: &Path,
    batches: &[RecordBatch],
    run_column: &str,
    columns: &[&str],
) -> Result<Records> {
    let (runs, values) = columns_of_batches(source, batches, run_column, columns)?;
    Ok(split_by_run(&runs, &values))
}

fn columns_of_batches(
    path: &Path,
    batches: &[RecordBatch],
    run_column: &str,
    columns: &[&str],
) -> Result<Columns> {
    let names: Vec<String> = batches.first().map_or(vec![], |b| {
        b.schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect()
    });
    let require = |name: &str| -> Result<()> {
        if names.iter().any(|n| n == name) {
            Ok(())
        } else {
            Err(missing(path, name, &names))
        }
    };
    if batches.is_empty() {
        return Ok((vec![], vec![vec![]; columns.len()]));
    }
    require(run_column)?;
    columns.iter().try_for_each(|c| require(c))?;
    let mut runs = vec![];
    let mut values = vec![vec![]; columns.len()];
    for b in batches {
        run_labels(path, b, run_column, &mut runs)?;
        for (c, out) in columns.iter().zip(values.iter_mut()) {
            numeric_values(path, b, c, out)?;
        }
    }
    Ok((runs, values))
}

fn missing(path: &Path, name: &str, names: &[String]) -> Error {
    Error::invalid(
        "column",
        format!(
            "{} has no column '{name}' (columns: {})",
            path.display(),
            names.join(", ")
        ),
    )
}

/// Apply `$body` to the column downcast to the primitive array type matching its
/// numeric data type; `$other` for any other type.
macro_rules! with_numeric {
    ($col:expr, |$a:ident| $body:expr, $other:expr) => {{
        use arrow_array::types::*;
        use arrow_array::PrimitiveArray;
        macro_rules! arm {
            ($t:ty) => {{
                let $a = $col
                    .as_any()
                    .downcast_ref::<PrimitiveArray<$t>>()
                    .expect("data type checked");
                $body
            }};
        }
        match $col.data_type() {
            DataType::Float64 => arm!(Float64Type),
            DataType::Float32 => arm!(Float32Type),
            DataType::Int8 => arm!(Int8Type),
            DataType::Int16 => arm!(Int16Type),
            DataType::Int32 => arm!(Int32Type),
            DataType::Int64 => arm!(Int64Type),
            DataType::UInt8 => arm!(UInt8Type),
            DataType::UInt16 => arm!(UInt16Type),
            DataType::UInt32 => arm!(UInt32Type),
            DataType::UInt64 => arm!(UInt64Type),
            _ => $other,
        }
    }};
}

/// The values of a numeric column as f64 (a null read as NaN, refused later with its
/// record and sample).
fn numeric_values(path: &Path, b: &RecordBatch, name: &str, out: &mut Vec<f64>) -> Result<()> {
    numeric_array(
        path,
        name,
        b.column_by_name(name).expect("column checked"),
        out,
    )
}

/// [`numeric_values`] of one array: any integer or float type (Float16 too), plain or
/// dictionary-encoded.
fn numeric_array(path: &Path, name: &str, col: &dyn Array, out: &mut Vec<f64>) -> Result<()> {
    use arrow_array::cast::AsArray;
    if let Some(d) = col.as_any_dictionary_opt() {
        let mut values = vec![];
        numeric_array(path, name, d.values().as_ref(), &mut values)?;
        let keys = d.normalized_keys();
        out.extend((0..col.len()).map(|i| {
            if col.is_null(i) {
                f64::NAN
            } else {
                values.get(keys[i]).copied().unwrap_or(f64::NAN)
            }
        }));
        return Ok(());
    }
    if let Some(a) = col.as_primitive_opt::<arrow_array::types::Float16Type>() {
        out.extend((0..a.len()).map(|i| {
            if a.is_null(i) {
                f64::NAN
            } else {
                a.value(i).to_f64()
            }
        }));
        return Ok(());
    }
    with_numeric!(
        col,
        |a| {
            out.extend((0..a.len()).map(|i| {
                if a.is_null(i) {
                    f64::NAN
                } else {
                    a.value(i) as f64
                }
            }));
            Ok(())
        },
        Err(Error::invalid(
            "column",
            format!(
                "{}: column '{name}' is {}, not numeric",
                path.display(),
                col.data_type()
            )
        ))
    )
}

/// The run column's values as text: integers, floats or strings; no nulls.
fn run_labels(path: &Path, b: &RecordBatch, name: &str, out: &mut Vec<String>) -> Result<()> {
    run_labels_of(
        path,
        name,
        b.column_by_name(name).expect("column checked"),
        out,
    )
}

/// [`run_labels`] of one array: strings or integers, plain or dictionary-encoded.
fn run_labels_of(path: &Path, name: &str, col: &dyn Array, out: &mut Vec<String>) -> Result<()> {
    use arrow_array::cast::AsArray;
    if col.logical_null_count() > 0 {
        return Err(Error::invalid(
            "run column",
            format!("{}: '{name}' has empty values", path.display()),
        ));
    }
    if let Some(d) = col.as_any_dictionary_opt() {
        let mut values = vec![];
        run_labels_of(path, name, d.values().as_ref(), &mut values)?;
        out.extend(d.normalized_keys().into_iter().map(|k| values[k].clone()));
        return Ok(());
    }
    if let Some(s) = col.as_any().downcast_ref::<arrow_array::StringArray>() {
        out.extend((0..s.len()).map(|i| s.value(i).to_string()));
        return Ok(());
    }
    if let Some(s) = col.as_any().downcast_ref::<arrow_array::LargeStringArray>() {
        out.extend((0..s.len()).map(|i| s.value(i).to_string()));
        return Ok(());
    }
    with_numeric!(
        col,
        |a| {
            out.extend((0..a.len()).map(|i| a.value(i).to_string()));
            Ok(())
        },
        Err(Error::invalid(
            "run column",
            format!(
                "{}: '{name}' is {}, expected integers or strings",
                path.display(),
                col.data_type()
            )
        ))
    )
}

fn read_csv_columns(path: &Path, run_column: &str, columns: &[&str]) -> Result<Columns> {
    let file = crate::sim::limits::open_regular(path).map_err(|r| match r {
        crate::sim::limits::ReadRefusal::Io(e) => bad(path, e),
        crate::sim::limits::ReadRefusal::Refused(why) => bad(path, why),
    })?;
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(LineBound {
            inner: std::io::BufReader::new(file),
            since_newline: 0,
        });
    let header: Vec<String> = rd
        .headers()
        .map_err(|e| bad(path, e))?
        .iter()
        .map(str::to_string)
        .collect();
    for (i, h) in header.iter().enumerate() {
        if header[..i].contains(h) {
            return Err(Error::invalid(
                "column",
                format!(
                    "{}: the header names column '{h}' twice (which one is meant?)",
                    path.display()
                ),
            ));
        }
    }
    let find = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| missing(path, name, &header))
    };
    let run_at = find(run_column)?;
    let at: Vec<usize> = columns.iter().map(|c| find(c)).collect::<Result<_>>()?;
    let mut runs = vec![];
    let mut values = vec![vec![]; columns.len()];
    for row in rd.records() {
        let row = row.map_err(|e| bad(path, e))?;
        let line = row.position().map_or(0, |p| p.line());
        let run = row.get(run_at).unwrap_or("");
        if run.is_empty() {
            return Err(Error::invalid(
                "run column",
                format!("{}: line {line}: '{run_column}' is empty", path.display()),
            ));
        }
        runs.push(run.to_string());
        for ((&i, name), out) in at.iter().zip(columns).zip(values.iter_mut()) {
            let text = row.get(i).unwrap_or("");
            // An empty field is a missing sample: NaN, refused with its record later.
            let x = if text.is_empty() {
                f64::NAN
            } else {
                text.parse::<f64>().map_err(|_| {
                    Error::invalid(
                        "column",
                        format!(
                            "{}: line {line}: column '{name}' holds '{text}', not a number",
                            path.display()
                        ),
                    )
                })?
            };
            out.push(x);
        }
    }
    Ok((runs, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_split_in_order_of_first_appearance() {
        let runs: Vec<String> = ["7", "3", "7", "3", "7"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let r = split_by_run(&runs, &[vec![1.0, 2.0, 3.0, 4.0, 5.0]]);
        assert_eq!(r.runs, vec!["7", "3"]);
        assert_eq!(r.series[0], vec![vec![1.0, 3.0, 5.0], vec![2.0, 4.0]]);
    }

    #[test]
    fn csv_reads_numbers_and_names_bad_fields() {
        let dir = std::env::temp_dir().join(format!("beaver-mc-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.csv");
        std::fs::write(&p, "run_index, x ,y\n0,1.5,2\n0,2.5,\n1,3,4\n").unwrap();
        let r = read_records(&p, "run_index", &["x", "y"]).unwrap();
        assert_eq!(r.runs, vec!["0", "1"]);
        assert_eq!(r.series[0], vec![vec![1.5, 2.5], vec![3.0]]);
        assert!(r.series[1][0][1].is_nan());
        std::fs::write(&p, "run_index,x\n0,1\n0,abc\n").unwrap();
        let e = read_records(&p, "run_index", &["x"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("'abc'"), "{e}");
        let e = read_records(&p, "run_index", &["z"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("no column 'z'"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
