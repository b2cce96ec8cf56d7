//! The nonlinear DHC-2 Beaver model of the FDC toolbox (Rauw), aerodynamic data of
//! Tjee & Mulder (LR-556). State and input vectors follow FDC order and units.

pub mod atmosphere;
pub mod beaver;
pub mod params;

pub mod state;

pub use beaver::{Beaver, BetaDotMode, Coefficients, Evaluation};
pub use state::{Input, State, Vec12, INPUT_NAMES, STATE_NAMES};
