//! The integrator settings: the method, its step or tolerances, and the step limits,
//! validated once when a [`Solver`](super::Solver) is made.

use crate::error::{Error, Result};

/// Integration method (names as in campaign files and on the CLI).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Forward Euler, fixed step.
    Euler,
    /// Classical Runge–Kutta, fixed step.
    Rk4,
    /// Bogacki–Shampine 3(2), adaptive, FSAL.
    Rk23,
    /// Dormand–Prince 5(4), adaptive, FSAL.
    Rk45,
    /// Runge–Kutta–Fehlberg 4(5), adaptive (the historical Simulink RK45 pair).
    Rk45Fehlberg,
    /// Variable-step, variable-order Adams–Bashforth–Moulton PECE, orders 1–12.
    Adams,
    /// Variable-step BDF ("Gear"), orders 1–5, Newton with a reused FD Jacobian.
    Gear,
}

// Methods keep their own `FromStr` ("unknown method …").
crate::names::named!(@no_from_str Method, "integrator" {
    Euler => "euler", Rk4 => "rk4", Rk23 => "rk23", Rk45 => "rk45",
    Rk45Fehlberg => "rk45-fehlberg", Adams => "adams", Gear => "gear",
});

impl Method {
    /// All methods, in documentation order.
    pub const ALL: [Method; 7] = [
        Method::Euler,
        Method::Rk4,
        Method::Rk23,
        Method::Rk45,
        Method::Rk45Fehlberg,
        Method::Adams,
        Method::Gear,
    ];
    /// Fixed-step methods take `step`; the others are adaptive.
    pub fn is_fixed_step(self) -> bool {
        matches!(self, Method::Euler | Method::Rk4)
    }
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                Error::invalid(
                    "integrator",
                    format!(
                        "unknown method '{s}', expected one of {}",
                        Method::ALL.map(|m| m.name()).join(", ")
                    ),
                )
            })
    }
}

/// What to do when the controller wants a step below `min_step`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MinStepPolicy {
    /// Take the step at `min_step` regardless of the error, and count it (Simulink).
    #[default]
    Accept,
    /// Stop with [`super::StepError::StepSizeTooSmall`].
    Fail,
}

crate::names::named!(MinStepPolicy, "min_step_policy" { Accept => "accept", Fail => "fail" });

/// Integrator settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    /// Method.
    pub method: Method,
    /// Step \[s\] for fixed-step methods; for rk23/rk45/rk45-fehlberg a `Some` runs them at
    /// this fixed step without error control.
    pub step: Option<f64>,
    /// Relative tolerance (adaptive methods).
    pub rtol: f64,
    /// Absolute tolerance (adaptive methods).
    pub atol: f64,
    /// Smallest step the controller may choose \[s\] (0 = none).
    pub min_step: f64,
    /// Largest step \[s\].
    pub max_step: f64,
    /// First step \[s\]; `None` = Hairer's starting-step estimate.
    pub initial_step: Option<f64>,
    /// Policy at `min_step`.
    pub min_step_policy: MinStepPolicy,
}

impl Default for Settings {
    /// OLOOP2's solver: RK45 (ode45), RelTol = AbsTol = 1e-7, MaxStep 1 s (docs/design/model.md §7).
    fn default() -> Self {
        Settings {
            method: Method::Rk45,
            step: None,
            rtol: 1e-7,
            atol: 1e-7,
            min_step: 0.0,
            max_step: 1.0,
            initial_step: None,
            min_step_policy: MinStepPolicy::Accept,
        }
    }
}

impl Settings {
    /// Fixed-step settings for `method` at step `h`.
    pub fn fixed(method: Method, h: f64) -> Self {
        Settings {
            method,
            step: Some(h),
            ..Settings::default()
        }
    }
    /// Adaptive settings for `method` with the given tolerances.
    pub fn adaptive(method: Method, rtol: f64, atol: f64) -> Self {
        Settings {
            method,
            rtol,
            atol,
            max_step: f64::INFINITY,
            ..Settings::default()
        }
    }
    /// Check every field; errors name the field (`integrator.<field>`).
    pub fn validate(&self) -> Result<()> {
        let pos = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(
                    format!("integrator.{name}"),
                    format!("must be > 0, got {v}"),
                ))
            }
        };
        if self.method.is_fixed_step() && self.step.is_none() {
            return Err(Error::invalid(
                "integrator.step",
                format!("method '{}' is fixed-step and needs a step", self.method),
            ));
        }
        if let Some(h) = self.step {
            pos("step", h)?;
            if matches!(self.method, Method::Adams | Method::Gear) {
                return Err(Error::invalid(
                    "integrator.step",
                    format!(
                        "method '{}' is adaptive only; use min_step/max_step",
                        self.method
                    ),
                ));
            }
        }
        if !self.method.is_fixed_step() && self.step.is_none() {
            pos("rtol", self.rtol)?;
            pos("atol", self.atol)?;
            if self.rtol < 100.0 * f64::EPSILON {
                return Err(Error::invalid(
                    "integrator.rtol",
                    format!("must be >= {:e}, got {}", 100.0 * f64::EPSILON, self.rtol),
                ));
            }
        }
        if !(self.min_step.is_finite() && self.min_step >= 0.0) {
            return Err(Error::invalid(
                "integrator.min_step",
                format!("must be >= 0, got {}", self.min_step),
            ));
        }
        if self.max_step.is_nan() || self.max_step <= 0.0 {
            return Err(Error::invalid(
                "integrator.max_step",
                format!("must be > 0, got {}", self.max_step),
            ));
        }
        if self.min_step > self.max_step {
            return Err(Error::invalid(
                "integrator.min_step",
                format!(
                    "min_step {} exceeds max_step {}",
                    self.min_step, self.max_step
                ),
            ));
        }
        if let Some(h0) = self.initial_step {
            pos("initial_step", h0)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_round_trip() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>().unwrap(), m);
        }
        let e = "rk5".parse::<Method>().unwrap_err().to_string();
        assert!(
            e.contains("unknown method 'rk5'") && e.contains("gear"),
            "{e}"
        );
    }

    #[test]
    fn settings_validation_names_the_field() {
        let bad = [
            (
                Settings {
                    rtol: -1.0,
                    ..Settings::default()
                },
                "integrator.rtol",
            ),
            (
                Settings {
                    min_step: -0.1,
                    ..Settings::default()
                },
                "integrator.min_step",
            ),
            (
                Settings {
                    min_step: 2.0,
                    max_step: 1.0,
                    ..Settings::default()
                },
                "integrator.min_step",
            ),
            (
                Settings {
                    method: Method::Rk4,
                    ..Settings::default()
                },
                "integrator.step",
            ),
            (Settings::fixed(Method::Rk4, -0.01), "integrator.step"),
            (Settings::fixed(Method::Euler, f64::NAN), "integrator.step"),
            (
                Settings {
                    initial_step: Some(0.0),
                    ..Settings::default()
                },
                "integrator.initial_step",
            ),
        ];
        for (s, field) in bad {
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
        assert!(Settings::default().validate().is_ok());
    }
}
