//! Column builders for the dataset tables (one place where column types live).
//! A float column that can hold "does not apply" is [`Col::F64OrNull`]: NaN is
//! written as null, so Parquet readers see a missing value, as the manifest does.

use crate::error::{Error, Result};
use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use std::sync::Arc;

/// A column under construction.
pub enum Col {
    /// 64-bit floats.
    F64(Vec<f64>),
    /// 64-bit floats, NaN written as null (a setting or statistic that does not apply).
    F64OrNull(Vec<f64>),
    /// Unsigned integers.
    U64(Vec<u64>),
    /// Strings (dictionary-encoded on disk).
    Str(Vec<String>),
}

/// Named columns → a record batch.
#[derive(Default)]
pub struct Table {
    cols: Vec<(String, Col)>,
}

impl Table {
    /// Add a column.
    pub fn push(&mut self, name: impl Into<String>, c: Col) {
        self.cols.push((name.into(), c));
    }
    /// Build the batch (all columns must have equal length).
    pub fn batch(self) -> Result<(Arc<Schema>, RecordBatch)> {
        let fields: Vec<Field> = self
            .cols
            .iter()
            .map(|(n, c)| {
                let (t, nullable) = match c {
                    Col::F64(_) => (DataType::Float64, false),
                    Col::F64OrNull(_) => (DataType::Float64, true),
                    Col::U64(_) => (DataType::UInt64, false),
                    Col::Str(_) => (DataType::Utf8, false),
                };
                Field::new(n, t, nullable)
            })
            .collect();
        let schema = Arc::new(Schema::new(fields));
        let arrays: Vec<ArrayRef> = self
            .cols
            .into_iter()
            .map(|(_, c)| match c {
                Col::F64(v) => Arc::new(Float64Array::from(v)) as ArrayRef,
                Col::F64OrNull(v) => Arc::new(
                    v.into_iter()
                        .map(|x| (!x.is_nan()).then_some(x))
                        .collect::<Float64Array>(),
                ) as ArrayRef,
                Col::U64(v) => Arc::new(UInt64Array::from(v)) as ArrayRef,
                Col::Str(v) => Arc::new(StringArray::from(v)) as ArrayRef,
            })
            .collect();
        let batch =
            RecordBatch::try_new(schema.clone(), arrays).map_err(|e| Error::format(None, e))?;
        Ok((schema, batch))
    }
}
