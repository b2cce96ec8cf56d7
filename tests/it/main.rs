//! Integration tests: one binary, one module per area (ripgrep style).

mod analyze;
mod architecture;
mod batch;
mod campaign;
mod check_series;
mod cli;
mod common;
mod departure;
mod fdc_reference;
mod generators;
mod hostile;
mod hostile_dataset;
mod hostile_inputs;
mod hostile_io;
mod integrators;
mod integrity;
mod linear;
mod model_props;
mod per_step;
mod python;
mod rotational;
mod slurm;
mod turbulence;
mod von_karman;
mod von_karman_modes;
