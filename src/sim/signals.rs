//! Open-loop input signals (OLOOP1): block and ramp changes of the controls, and the
//! deterministic 1 − cos discrete gust.

use crate::error::{Error, Result};
use crate::turbulence::Axis;

/// Control an input signal acts on (added to its trim value).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Control {
    /// δe \[rad\].
    Elevator,
    /// δa \[rad\].
    Aileron,
    /// δr \[rad\].
    Rudder,
    /// δf \[rad\].
    Flaps,
    /// n \[RPM\].
    Rpm,
    /// pz \[inHg\].
    Pz,
}

impl Control {
    /// Index into the FDC input vector.
    pub fn index(self) -> usize {
        match self {
            Control::Elevator => 0,
            Control::Aileron => 1,
            Control::Rudder => 2,
            Control::Flaps => 3,
            Control::Rpm => 4,
            Control::Pz => 5,
        }
    }
}

/// Shape of a control input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// Δ = A for start ≤ t < start + duration, else 0.
    Block,
    /// Δ = A·clamp((t − start)/duration, 0, 1): reaches A after `duration`, then holds.
    Ramp,
}

/// An open-loop control input.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ControlInput {
    /// Which control.
    pub control: Control,
    /// Block or ramp.
    pub shape: Shape,
    /// Amplitude (units of the control).
    pub amplitude: f64,
    /// Start time \[s\].
    pub start_s: f64,
    /// Duration \[s\].
    pub duration_s: f64,
}

impl ControlInput {
    /// Value at t (right-continuous at the block edges).
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        match self.shape {
            Shape::Block => {
                if t >= self.start_s && t < self.start_s + self.duration_s {
                    self.amplitude
                } else {
                    0.0
                }
            }
            Shape::Ramp => self.amplitude * ((t - self.start_s) / self.duration_s).clamp(0.0, 1.0),
        }
    }
    /// Times where the signal or its slope jumps.
    pub fn events(&self) -> [f64; 2] {
        [self.start_s, self.start_s + self.duration_s]
    }
}

/// Deterministic 1 − cos gust on one body axis:
/// w = (A/2)(1 − cos(2π(t − t0)/T)) for t0 ≤ t ≤ t0 + T, with its exact rate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DiscreteGust {
    /// Body axis.
    pub axis: Axis,
    /// Peak velocity A [m/s].
    pub amplitude_mps: f64,
    /// Start t0 \[s\].
    pub start_s: f64,
    /// Duration T \[s\].
    pub duration_s: f64,
}

impl DiscreteGust {
    /// (velocity [m/s], rate [m/s²]) at t.
    #[inline]
    pub fn value(&self, t: f64) -> (f64, f64) {
        let s = t - self.start_s;
        if s < 0.0 || s > self.duration_s {
            return (0.0, 0.0);
        }
        let w = std::f64::consts::TAU / self.duration_s;
        let (sn, cs) = (w * s).sin_cos();
        (
            0.5 * self.amplitude_mps * (1.0 - cs),
            0.5 * self.amplitude_mps * w * sn,
        )
    }
    /// Start and end (kinks in the rate's derivative).
    pub fn events(&self) -> [f64; 2] {
        [self.start_s, self.start_s + self.duration_s]
    }
}

fn kv(spec: &str, what: &str, body: &str) -> Result<(f64, f64, f64)> {
    let (mut a, mut s, mut d) = (None, None, None);
    for part in body.split(',') {
        if part.trim().is_empty() {
            return Err(Error::invalid(
                what,
                format!("'{spec}': an empty item (a stray comma?); expected amplitude=A,start=T0,duration=T"),
            ));
        }
        let (k, v) = part.split_once('=').ok_or_else(|| {
            Error::invalid(what, format!("'{spec}': expected key=value, got '{part}'"))
        })?;
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| Error::invalid(what, format!("'{spec}': {k} is not a number: '{v}'")))?;
        if !v.is_finite() {
            return Err(Error::invalid(
                what,
                format!("'{spec}': {k} must be finite"),
            ));
        }
        let slot = match k.trim() {
            "amplitude" => &mut a,
            "start" => &mut s,
            "duration" => &mut d,
            other => {
                return Err(Error::invalid(
                    what,
                    format!(
                        "'{spec}': unknown key '{other}' (expected amplitude, start, duration)"
                    ),
                ))
            }
        };
        if slot.replace(v).is_some() {
            return Err(Error::invalid(
                what,
                format!("'{spec}': key '{}' given twice", k.trim()),
            ));
        }
    }
    let a = a.ok_or_else(|| Error::invalid(what, format!("'{spec}': amplitude missing")))?;
    let s = s.unwrap_or(0.0);
    let d = d.ok_or_else(|| Error::invalid(what, format!("'{spec}': duration missing")))?;
    if s < 0.0 {
        return Err(Error::invalid(
            what,
            format!("'{spec}': start must be >= 0, got {s}"),
        ));
    }
    if d <= 0.0 {
        return Err(Error::invalid(
            what,
            format!("'{spec}': duration must be > 0, got {d}"),
        ));
    }
    Ok((a, s, d))
}

impl std::str::FromStr for ControlInput {
    type Err = Error;
    /// `elevator:block:amplitude=-0.05,start=1,duration=2`.
    fn from_str(spec: &str) -> Result<Self> {
        let mut it = spec.splitn(3, ':');
        let (c, sh, body) = (
            it.next().unwrap_or(""),
            it.next().unwrap_or(""),
            it.next().unwrap_or(""),
        );
        let control = match c {
            "elevator" => Control::Elevator,
            "aileron" => Control::Aileron,
            "rudder" => Control::Rudder,
            "flaps" => Control::Flaps,
            "rpm" => Control::Rpm,
            "pz" => Control::Pz,
            _ => {
                return Err(Error::invalid(
                    "input",
                    format!(
                    "'{spec}': unknown control '{c}' (elevator, aileron, rudder, flaps, rpm, pz)"
                ),
                ))
            }
        };
        let shape = match sh {
            "block" => Shape::Block,
            "ramp" => Shape::Ramp,
            _ => {
                return Err(Error::invalid(
                    "input",
                    format!("'{spec}': unknown shape '{sh}' (block, ramp)"),
                ))
            }
        };
        let (amplitude, start_s, duration_s) = kv(spec, "input", body)?;
        Ok(ControlInput {
            control,
            shape,
            amplitude,
            start_s,
            duration_s,
        })
    }
}

impl std::str::FromStr for DiscreteGust {
    type Err = Error;
    /// `w:1-cos:amplitude=1,start=1,duration=3`.
    fn from_str(spec: &str) -> Result<Self> {
        let mut it = spec.splitn(3, ':');
        let (ax, sh, body) = (
            it.next().unwrap_or(""),
            it.next().unwrap_or(""),
            it.next().unwrap_or(""),
        );
        let axis = match ax {
            "u" => Axis::U,
            "v" => Axis::V,
            "w" => Axis::W,
            _ => {
                return Err(Error::invalid(
                    "gust",
                    format!("'{spec}': unknown axis '{ax}' (u, v, w)"),
                ))
            }
        };
        if sh != "1-cos" {
            return Err(Error::invalid(
                "gust",
                format!("'{spec}': unknown gust shape '{sh}' (1-cos)"),
            ));
        }
        let (amplitude_mps, start_s, duration_s) = kv(spec, "gust", body)?;
        Ok(DiscreteGust {
            axis,
            amplitude_mps,
            start_s,
            duration_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_evaluate() {
        let i: ControlInput = "elevator:block:amplitude=-0.05,start=1,duration=2"
            .parse()
            .unwrap();
        assert_eq!(
            (i.value(0.99), i.value(1.0), i.value(2.99), i.value(3.0)),
            (0.0, -0.05, -0.05, 0.0)
        );
        let r: ControlInput = "pz:ramp:amplitude=2,start=1,duration=4".parse().unwrap();
        assert_eq!((r.value(0.0), r.value(3.0), r.value(9.0)), (0.0, 1.0, 2.0));
        let g: DiscreteGust = "w:1-cos:amplitude=1,start=1,duration=3".parse().unwrap();
        let (w, wd) = g.value(2.5);
        assert!((w - 1.0).abs() < 1e-15 && wd.abs() < 1e-15);
        // Rate is the derivative of the velocity.
        let h = 1e-6;
        let num = (g.value(1.7 + h).0 - g.value(1.7 - h).0) / (2.0 * h);
        assert!((num - g.value(1.7).1).abs() < 1e-8);
        for bad in [
            "elevator:block:amplitude=1",
            "wing:block:amplitude=1,duration=1",
            "elevator:step:amplitude=1,duration=1",
            "elevator:block:amplitude=x,duration=1",
            "elevator:block:amplitude=1,duration=-1",
            "elevator:block:amplitude=1,duration=1,foo=2",
        ] {
            assert!(bad.parse::<ControlInput>().is_err(), "{bad}");
        }
        assert!("q:1-cos:amplitude=1,duration=1"
            .parse::<DiscreteGust>()
            .is_err());
    }
}
