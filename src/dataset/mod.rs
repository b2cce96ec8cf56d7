//! The on-disk format, owned here and nowhere else: a campaign dataset's layout
//! (`runs/`, `psd/`, `timeseries/`, `stats/`, `_blocks/`, `manifest.json`), one declared
//! schema per table from which writers and readers are both made, the block markers and
//! the manifest, the check that a folder holds the campaign about to run in it, a typed
//! reader for `analyze`, `report` and the tests, and the single-run file of `simulate`.
//! docs/dataset.md is the contract in prose.

pub mod blocks;
pub(crate) mod claims;
pub mod digest;
pub mod integrity;
pub mod manifest;
pub mod parquet;
pub mod reader;
pub mod run_file;
pub mod schema;
pub(crate) mod staging;

pub mod table;

pub use blocks::{committed_blocks, BlockMarker, NUMERICS_VERSION};
pub use run_file::{run_columns, write_run, write_run_channels};
