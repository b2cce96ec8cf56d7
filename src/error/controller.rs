//! What is wrong with a controller ([`super::Error::Controller`]): the closed loop
//! unstable at the trim, a name the controller cannot use, a matrix of the wrong size,
//! an actuator it cannot build.

/// Why a controller is refused.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ControllerFault {
    /// The closed loop linearised at the trim has an eigenvalue with a positive real
    /// part (the rightmost one).
    Unstable {
        /// Its real part \[1/s\].
        re_per_s: f64,
        /// Its imaginary part \[rad/s\] (≥ 0).
        im_radps: f64,
    },
    /// A measured channel that is not a recorded state.
    UnknownChannel {
        /// The name given.
        name: String,
        /// The names it may be.
        expected: &'static [&'static str],
    },
    /// An input the controller cannot drive.
    UnknownInput {
        /// The name given.
        name: String,
        /// The names it may be.
        expected: &'static [&'static str],
    },
    /// A matrix (or one of its rows) of the wrong size.
    WrongSize {
        /// `a`, `b`, `c`, `d` or `reference`.
        matrix: &'static str,
        /// Rows × columns expected (columns: of the row at fault).
        expected: (usize, usize),
        /// What was given.
        found: (usize, usize),
    },
    /// More states than a run carries.
    TooManyStates {
        /// States asked for (the loops' and the actuators' lags).
        states: usize,
        /// The most a run carries ([`crate::control::NC_MAX`]).
        max: usize,
    },
    /// A setting out of its domain (a gain not finite, a rate limit without a lag).
    Setting {
        /// The key, e.g. `actuator.de_rad.rate`.
        key: String,
        /// Why, with the value.
        why: String,
    },
}

impl std::fmt::Display for ControllerFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ControllerFault::Unstable { re_per_s, im_radps } => write!(
                f,
                "closed loop unstable at the trim: rightmost eigenvalue {re_per_s:.6} {} {im_radps:.6}i 1/s has a positive real part",
                if *im_radps >= 0.0 { "+" } else { "-" }
            ),
            ControllerFault::UnknownChannel { name, expected } => write!(
                f,
                "unknown measured channel '{name}', expected one of {}",
                expected.join(", ")
            ),
            ControllerFault::UnknownInput { name, expected } => write!(
                f,
                "unknown input '{name}', expected one of {}",
                expected.join(", ")
            ),
            ControllerFault::WrongSize {
                matrix,
                expected,
                found,
            } => write!(
                f,
                "matrix {matrix} is {}x{}, expected {}x{}",
                found.0, found.1, expected.0, expected.1
            ),
            ControllerFault::TooManyStates { states, max } => {
                write!(f, "{states} controller states, at most {max}")
            }
            ControllerFault::Setting { key, why } => write!(f, "{key}: {why}"),
        }
    }
}
