//! Command-line layer: parse, call the library, print. No physics here.

pub mod advice;
pub mod analyze;
pub mod bode;
pub mod check_series;
pub mod oppoint;
pub mod report;
pub mod run;
pub mod simulate;
pub mod slurm;
pub mod trim;
pub mod verify;
