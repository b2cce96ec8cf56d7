//! The loop transfer function of a closed-loop controller broken at one of the inputs
//! it drives ([`crate::control::ClosedLoop::loop_response`]): L(jω) on log-spaced
//! frequencies, magnitude and unwrapped phase, and the gain and phase margins with
//! their frequencies ([`crate::control::margins()`]).

use super::unwrapped_phase_deg;
use crate::control::{margins, ClosedLoop, Law, Margins, ACTUATED};
use crate::error::{ControllerFault, Error, Result};
use crate::linearize::LinearModel;

/// Points of the margins' search grid (each crossover then bisected).
const MARGIN_GRID: usize = 4000;

/// A loop's frequency response and margins.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopBode {
    /// The input the loop is broken at (`de_rad`, …).
    pub input: String,
    /// The loops' name.
    pub controller: String,
    /// Frequencies \[rad/s\].
    pub frequency_radps: Vec<f64>,
    /// 20 log10 |L| \[dB\].
    pub magnitude_db: Vec<f64>,
    /// arg L \[deg\], unwrapped.
    pub phase_deg: Vec<f64>,
    /// Gain and phase margins over [`LoopBode::frequency_radps`]'s band.
    pub margins: Margins,
}

impl LoopBode {
    /// `{"input", "controller", "frequency_radps", "magnitude_db", "phase_deg",
    /// "margins": {...}}`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "input": self.input,
            "controller": self.controller,
            "frequency_radps": self.frequency_radps,
            "magnitude_db": self.magnitude_db,
            "phase_deg": self.phase_deg,
            "margins": self.margins,
        })
    }
}

/// The loop of `law` around `lin` broken at `input` (a name of [`ACTUATED`]) over
/// `points` log-spaced frequencies in [`from_radps`, `to_radps`].
pub fn loop_bode(
    lin: &LinearModel,
    law: &Law,
    input: &str,
    from_radps: f64,
    to_radps: f64,
    points: usize,
) -> Result<LoopBode> {
    if !(from_radps.is_finite() && from_radps > 0.0 && to_radps > from_radps && points >= 2) {
        return Err(Error::invalid(
            "frequencies",
            format!("need 0 < from < to and at least 2 points, got from {from_radps}, to {to_radps}, {points} points"),
        ));
    }
    let Some(j) = ACTUATED.iter().position(|n| *n == input) else {
        return Err(Error::Controller {
            loop_name: law.name.clone(),
            fault: ControllerFault::UnknownInput {
                name: input.into(),
                expected: &ACTUATED,
            },
        });
    };
    let cl = ClosedLoop::new(lin, law);
    let not_driven = || Error::Controller {
        loop_name: law.name.clone(),
        fault: ControllerFault::Setting {
            key: "loop".into(),
            why: format!(
                "no loop drives '{input}' (the loop is broken at an input the controller drives)"
            ),
        },
    };
    let grid = |n: usize| -> Vec<f64> {
        let (a, b) = (from_radps.ln(), to_radps.ln());
        (0..n)
            .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
            .collect()
    };
    let w = grid(points);
    let l = cl.loop_response(lin, j, &w).ok_or_else(not_driven)?;
    let at = |om: f64| {
        cl.loop_response(lin, j, &[om])
            .map_or(f64::NAN.into(), |v| v[0])
    };
    let margins = margins(&at, from_radps, to_radps, MARGIN_GRID);
    Ok(LoopBode {
        input: input.into(),
        controller: law.name.clone(),
        magnitude_db: l.iter().map(|g| 20.0 * g.norm().log10()).collect(),
        phase_deg: unwrapped_phase_deg(&l),
        frequency_radps: w,
        margins,
    })
}
