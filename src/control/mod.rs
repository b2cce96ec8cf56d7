//! Closed-loop control laws (issue 34): a linear state-space controller
//! ẋc = A_c xc + B_c e, uc = C_c xc + D_c e with e = r − Δy (or Δy), the measured
//! channels y any of the aircraft's states, the commands uc added to the trim values of
//! the inputs they drive, through actuators with position and rate limits and an
//! optional first-order lag; the classic loops by name expand to that form.
//!
//! # Files
//! [`spec`] the controller as written (TOML, JSON); `loops` the classic loops expanded;
//! [`law`] the law a run evaluates (generic over [`crate::numerics::Real`]); [`closed`]
//! the closed loop linearised at the trim (eigenvalues, the stability verdict, the loop
//! broken at an input); [`mod@margins`] gain and phase margins.
//!
//! A run carries the controller's states after the aircraft's and the filters' ones
//! (`sim::NZC`): at most [`NC_MAX`] of them, the loops' then the actuators' lags.

pub mod closed;
pub mod law;
mod loops;
pub mod margins;
pub mod spec;

use crate::error::{ControllerFault, Error};

pub use closed::ClosedLoop;
pub use law::Law;
pub use margins::{margins, Margins};
pub use spec::{ActuatorSpec, ControllerSpec, Feedback, LoopSpec, RefShape, RefSignal, Reference};

/// The most controller states a run carries (loops and lags).
pub const NC_MAX: usize = 6;

/// The channels a controller may measure: the aircraft's states.
pub const MEASURABLE: [&str; 12] = crate::model::STATE_NAMES;

/// The inputs a controller may drive.
pub const ACTUATED: [&str; 6] = ["de_rad", "da_rad", "dr_rad", "df_rad", "n_rpm", "pz_inhg"];

/// A controller error whose loop name the builder fills in.
pub(crate) fn fault(fault: ControllerFault) -> Error {
    Error::Controller {
        loop_name: String::new(),
        fault,
    }
}
