//! The single run: trim → initial state → integrate aircraft + Dryden filter states
//! with the chosen integrator → channels recorded at a fixed output rate.
//!
//! # How noise meets the integrator (docs/design/architecture.md "Noise and step size")
//! - `held`: a new sample every `noise_dt`, N(0, 1/noise_dt) (unit intensity); every
//!   sample boundary is a breakpoint and a restart (discontinuity) of the solver; inside a
//!   segment all stages see the same sample (left-continuous evaluation).
//! - `per-step`: a new unscaled N(0, 1) sample after every accepted step (FDC/Simulink's
//!   RandomNumber block): the gust intensity becomes σ·√h and depends on the integrator.
//! - `per-step-scaled`: as `per-step`, scaled by 1/√h with h the solver's next step.
//! - filter `discrete`: the exact discretisation at `noise_dt` outside the integrator;
//!   the aircraft sees the gust linearly interpolated between samples, and its slope as
//!   the rate, so ∫ rate = velocity.
//!
//! After a per-step draw the solver is restarted too (FSAL dropped, multistep methods at
//! order 1): every step is then its own smooth segment.

//!
//! # Files
//! [`spec`] what a run is; [`channels`] the recorded channels (one typed table);
//! `turb` the turbulence filters (Dryden; von Kármán in `turb::modal`; the rotational
//! gusts in `turb::rot`) and their noise; `aircraft` the aircraft + filters as one
//! ODE system; `driver` the integration loop and the recorder; [`batch`] four runs in
//! SIMD lanes; [`signals`] control inputs and discrete gusts; [`variant`] fixed states
//! and the linear model; [`initial`] saved initial conditions; [`settings`] a run's settings by flag name.

mod aircraft;
pub mod batch;
pub mod build;
pub mod channels;
mod driver;
pub mod initial;
pub mod limits;
mod run;
pub mod settings;
pub mod signals;
pub mod spec;
#[cfg(test)]
mod tests;
mod turb;
pub mod variant;

use crate::model::state::ix;
use nalgebra::SVector;

pub use build::{read_controller, RunBuilder, TurbulenceRequest};
pub use channels::{
    channel_index, written_channels, ChannelKind, CHANNELS, CHANNEL_TABLE, GUST_CHANNELS,
    ROT_CHANNELS, STARTUP_CHANNELS,
};
pub use initial::InitialCondition;
pub use run::{closed_loop_law, simulate, simulate_from};
pub use settings::{OpSettings, SimSettings};
pub use signals::{Control, ControlInput, DiscreteGust, Shape};
pub use spec::{
    status_counts_text, ControlRecord, Envelope, FilterStart, FilterVariant, ModelKind, NoiseMode,
    RunOutput, RunSpec, Spectrum, StartSetting, Status, TurbulenceSpec,
};

/// Dimension of the simulated system: 12 aircraft states + 5 filter states
/// [x_u, x_v1, x_v2, x_w1, x_w2].
pub const NZ: usize = 17;
/// Dimension with the rotational gusts: [`NZ`] + [p_g, q_g, r_g].
pub const NZR: usize = 20;
/// Dimension of a closed-loop run: [`NZ`] + the controller's states (up to
/// [`crate::control::NC_MAX`]; the unused ones stay zero).
pub const NZC: usize = NZ + crate::control::NC_MAX;
type Z = SVector<f64, NZ>;
