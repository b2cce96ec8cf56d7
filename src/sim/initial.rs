//! Saved initial conditions (FDC's INCOLOAD): a run that starts from the states and
//! inputs of a file instead of a trim.
//!
//! The file is the JSON object `beaver-mc trim --json` prints, or one edited by hand. It
//! is read as follows:
//! - `x` (12 numbers, FDC order [V α β p q r ψ θ φ xe ye H]) and/or the named states
//!   `v h psi alpha beta theta phi p q r` (and `xe`, `ye`);
//! - `u` (12 numbers, [δe δa δr δf n pz uw vw ww u̇w v̇w ẇw]; 6 are accepted, the wind
//!   inputs then zero) and/or the named inputs `de da dr df n pz`;
//! - where both an array entry and its named key are given they must agree (an edit of
//!   one without the other is refused, naming both), so an edited value is never
//!   silently overridden; the other keys of the trim output are ignored.
//!
//! The inputs are held at these values as a trim's would be (control inputs and gusts
//! are added to them); the state starts exactly at `x`, not trimmed, so an edited state
//! (q = 0.02 rad/s) starts the run there.

use crate::error::{Error, Result};
use crate::model::{Beaver, Input, State, Vec12};
use crate::trim::{TrimPoint, TrimSpec, Vertical};
use serde_json::value::RawValue;

/// The states and inputs a run starts from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InitialCondition {
    /// State, FDC order.
    pub x: [f64; 12],
    /// Input, FDC order.
    pub u: [f64; 12],
}

/// Named keys of the trim output and their index in x.
const X_KEYS: [(&str, usize); 12] = [
    ("v", 0),
    ("alpha", 1),
    ("beta", 2),
    ("p", 3),
    ("q", 4),
    ("r", 5),
    ("psi", 6),
    ("theta", 7),
    ("phi", 8),
    ("xe", 9),
    ("ye", 10),
    ("h", 11),
];
/// Named keys of the trim output and their index in u.
const U_KEYS: [(&str, usize); 6] = [
    ("de", 0),
    ("da", 1),
    ("dr", 2),
    ("df", 3),
    ("n", 4),
    ("pz", 5),
];

fn bad(file: &str, why: impl std::fmt::Display) -> Error {
    Error::invalid("initial", format!("{file}: {why}"))
}

/// The object of an initial-condition file, its values as written (numbers are read
/// from their text, correctly rounded, so a file of `trim --json` gives back the exact
/// bits of the trim).
type Obj = std::collections::BTreeMap<String, Box<RawValue>>;

/// The finite number written as `raw`, if it is one.
fn number(raw: &RawValue) -> Option<f64> {
    let t = raw.get().trim();
    t.starts_with(|c: char| c == '-' || c.is_ascii_digit())
        .then(|| t.parse::<f64>().ok())
        .flatten()
        .filter(|x| x.is_finite())
}

/// The numbers of array `key` (None when absent).
fn array(file: &str, o: &Obj, key: &str) -> Result<Option<Vec<f64>>> {
    let Some(v) = o.get(key) else { return Ok(None) };
    let a: Vec<Box<RawValue>> = serde_json::from_str(v.get())
        .map_err(|_| bad(file, format!("'{key}' must be an array of numbers")))?;
    a.iter()
        .enumerate()
        .map(|(i, e)| {
            number(e).ok_or_else(|| {
                bad(
                    file,
                    format!("{key}[{i}] must be a finite number, got {}", e.get()),
                )
            })
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

/// Fill `out` from array `key` and the named keys, refusing disagreements and gaps.
fn fill(
    file: &str,
    o: &Obj,
    key: &str,
    named: &[(&str, usize)],
    lens: &[usize],
    out: &mut [f64; 12],
) -> Result<()> {
    let mut set = [false; 12];
    if let Some(a) = array(file, o, key)? {
        if !lens.contains(&a.len()) {
            return Err(bad(
                file,
                format!("'{key}' has {} numbers, expected {lens:?}", a.len()),
            ));
        }
        out[..a.len()].copy_from_slice(&a);
        set[..a.len()].iter_mut().for_each(|s| *s = true);
        set[a.len()..].iter_mut().for_each(|s| *s = true); // wind inputs: zero
    }
    for &(k, i) in named {
        let Some(v) = o.get(k) else { continue };
        let x = number(v).ok_or_else(|| {
            bad(
                file,
                format!("'{k}' must be a finite number, got {}", v.get()),
            )
        })?;
        if set[i] && out[i] != x {
            return Err(bad(
                file,
                format!(
                    "'{k}' = {x} but {key}[{i}] = {} (edit both, or remove one of them)",
                    out[i]
                ),
            ));
        }
        out[i] = x;
        set[i] = true;
    }
    if let Some(i) = (0..12).find(|&i| !set[i] && (key == "x" || i < 6)) {
        let name = named.iter().find(|(_, j)| *j == i).map_or("?", |(k, _)| k);
        return Err(bad(file, format!("no value for {key}[{i}] ('{name}')")));
    }
    Ok(())
}

impl InitialCondition {
    /// Parse the text of an initial-condition file (`file` names it in errors).
    pub fn parse(text: &str, file: &str) -> Result<Self> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(file, format!("not JSON: {e}")))?;
        if !v.is_object() {
            return Err(bad(
                file,
                "expected a JSON object as `beaver-mc trim --json` prints",
            ));
        }
        let o: Obj = serde_json::from_str(text).map_err(|e| bad(file, format!("not JSON: {e}")))?;
        let o = &o;
        let mut x = [0.0; 12];
        let mut u = [0.0; 12];
        fill(file, o, "x", &X_KEYS, &[12], &mut x)?;
        fill(file, o, "u", &U_KEYS, &[6, 12], &mut u)?;
        if x[0] <= 0.0 {
            return Err(bad(file, format!("airspeed V must be > 0, got {}", x[0])));
        }
        if !(0.0..=11_000.0).contains(&x[11]) {
            return Err(bad(
                file,
                format!("altitude H must be within 0..11000 m, got {}", x[11]),
            ));
        }
        Ok(InitialCondition { x, u })
    }

    /// Read and parse an initial-condition file (an unreadable file is bad input: the
    /// user named it).
    pub fn read(path: &std::path::Path) -> Result<Self> {
        let text = super::limits::read_text_file(path).map_err(|e| {
            let why = match e {
                super::limits::ReadRefusal::Io(e) => format!("cannot read: {e}"),
                super::limits::ReadRefusal::Refused(why) => why,
            };
            bad(&path.display().to_string(), why)
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The operating point this condition describes (for labels and presets): its V,
    /// H, ψ, δf, n and pz.
    pub fn trim_spec(&self) -> TrimSpec {
        TrimSpec {
            v_mps: self.x[0],
            h_m: self.x[11],
            psi_rad: self.x[6],
            df_rad: self.u[3],
            n_rpm: self.u[4],
            vertical: Vertical::Pz(self.u[5]),
            ..TrimSpec::default()
        }
    }

    /// The start of a run: a [`TrimPoint`] with x and u exactly as given (no Newton
    /// iterations; the residual is the max-norm of [V̇ α̇ β̇ ṗ q̇ ṙ] there).
    pub fn start_point(&self, model: &Beaver, spec: TrimSpec) -> TrimPoint {
        let (x, u) = (Vec12::from(self.x), Vec12::from(self.u));
        let e = model.evaluate(&x, &u);
        TrimPoint {
            spec,
            x: State::from_vector(&x),
            u: Input::from_vector(&u),
            gamma_rad: e.gamma_rad,
            residual: e.xdot[..6].iter().fold(0.0f64, |m, v| m.max(v.abs())),
            iterations: 0,
            warnings: vec![],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_arrays_names_and_conflicts() {
        let x: Vec<f64> = (0..12)
            .map(|i| if i == 0 { 45.0 } else { i as f64 * 0.01 })
            .collect();
        let t = serde_json::json!({"x": x, "u": [0.1, 0.0, 0.0, 0.0, 1800.0, 20.0], "q": 0.04});
        let ic = InitialCondition::parse(&t.to_string(), "f").unwrap();
        assert_eq!(ic.x[4], 0.04);
        assert_eq!(ic.u[4], 1800.0);
        assert_eq!(ic.u[6..], [0.0; 6]);
        let t = serde_json::json!({"x": x, "u": vec![0.0; 6], "q": 0.02});
        let e = InitialCondition::parse(&t.to_string(), "f")
            .unwrap_err()
            .to_string();
        assert!(e.contains("'q' = 0.02 but x[4] = 0.04"), "{e}");
        let e = InitialCondition::parse(r#"{"u": [0,0,0,0,1800,20]}"#, "f")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no value for x[0] ('v')"), "{e}");
        assert!(InitialCondition::parse("[1]", "f").is_err());
        assert!(InitialCondition::parse(r#"{"x": [1, "a"]}"#, "f").is_err());
    }
}
