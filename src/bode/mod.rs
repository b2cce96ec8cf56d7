//! Bode plots of the linear model (Rauw's thesis, figure 5-12: the longitudinal model,
//! input δe, outputs V, α, q, θ).
//!
//! The frequency response of state i to input j is G_ij(jω) = [(jωI − A)⁻¹ b(jω)]_i,
//! solved directly (complex LU) at every frequency, with A the model's state block
//! ([`BodeModel`]: the decoupled longitudinal [V α q θ], lateral [β p r φ] or the full
//! coupled 12 states, less any fixed states) and b the input's column of B:
//! - a control or engine input (`elevator`, `aileron`, `rudder`, `flaps`, `rpm`, `pz`)
//!   or a raw wind input (`uw`, `vw`, `ww` [m/s], `uwdot`, `vwdot`, `wwdot` [m/s²]):
//!   b = B[:, j];
//! - a gust (`ug`, `vg`, `wg`): the wind velocity along a body axis together with its
//!   rate, as turbulence enters the model (u_w = g, u̇_w = ġ = jω g):
//!   b(jω) = B[:, uw] + jω B[:, u̇w] — the gust-to-response transfer function.
//!
//! Outputs are states of the model or outputs of the linear model's C and D (`nz`,
//! `gamma`, `hdot`, …): y(jω) = C_s G(jω) + D b(jω) over the model's states s (states
//! outside the block, and fixed ones, are zero in it).
//!
//! Magnitudes are of the output in SI units and radians per unit input (per rad of δe,
//! per m/s of gust, per RPM, per inHg), in dB (20·log10|G|); phases in degrees,
//! unwrapped along the frequency axis (no jump above 180° between neighbours) and
//! starting in (−180°, 180°].

pub mod loops;
pub mod plot;

use crate::error::{Error, Result};
use crate::fixed::{FixedStates, SHORT_STATE_NAMES};
use crate::linearize::{LinearModel, LAT_STATES, LONG_STATES};
use crate::model::state::iu;
use nalgebra::{Complex, DMatrix, DVector};

/// Which block of A a Bode plot is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BodeModel {
    /// The decoupled longitudinal [V α q θ].
    #[default]
    Lon,
    /// The decoupled lateral [β p r φ].
    Lat,
    /// The coupled 12 states.
    Full,
}

impl BodeModel {
    /// Its name (`lon`, `lat`, `full`).
    pub fn name(self) -> &'static str {
        match self {
            BodeModel::Lon => "lon",
            BodeModel::Lat => "lat",
            BodeModel::Full => "full",
        }
    }
    /// The model called `s`.
    pub fn from_name(s: &str) -> Result<Self> {
        match s {
            "lon" => Ok(BodeModel::Lon),
            "lat" => Ok(BodeModel::Lat),
            "full" => Ok(BodeModel::Full),
            _ => Err(Error::invalid(
                "model",
                format!("unknown value '{s}', expected one of lon, lat, full"),
            )),
        }
    }
    /// Its states (FDC indices) before fixed states are removed.
    pub fn states(self) -> Vec<usize> {
        match self {
            BodeModel::Lon => LONG_STATES.to_vec(),
            BodeModel::Lat => LAT_STATES.to_vec(),
            BodeModel::Full => (0..12).collect(),
        }
    }
}

/// An input of a Bode plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodeInput {
    /// Column j of B (FDC input order).
    Column(usize),
    /// Gust along body axis k (0 u, 1 v, 2 w): B[:, uw+k] + jω B[:, u̇w+k].
    Gust(usize),
}

/// Input names: (name, input, unit of the input).
pub const INPUTS: [(&str, BodeInput, &str); 15] = [
    ("elevator", BodeInput::Column(iu::DE), "rad"),
    ("aileron", BodeInput::Column(iu::DA), "rad"),
    ("rudder", BodeInput::Column(iu::DR), "rad"),
    ("flaps", BodeInput::Column(iu::DF), "rad"),
    ("rpm", BodeInput::Column(iu::N), "RPM"),
    ("pz", BodeInput::Column(iu::PZ), "inHg"),
    ("uw", BodeInput::Column(iu::UW), "m/s"),
    ("vw", BodeInput::Column(iu::VW), "m/s"),
    ("ww", BodeInput::Column(iu::WW), "m/s"),
    ("uwdot", BodeInput::Column(iu::UWDOT), "m/s²"),
    ("vwdot", BodeInput::Column(iu::VWDOT), "m/s²"),
    ("wwdot", BodeInput::Column(iu::WWDOT), "m/s²"),
    ("ug", BodeInput::Gust(0), "m/s"),
    ("vg", BodeInput::Gust(1), "m/s"),
    ("wg", BodeInput::Gust(2), "m/s"),
];

/// Unit of each state (FDC order), for labels.
pub const STATE_UNITS: [&str; 12] = [
    "m/s", "rad", "rad", "rad/s", "rad/s", "rad/s", "rad", "rad", "rad", "m", "m", "m",
];

impl BodeInput {
    /// The input called `name` (one of [`INPUTS`]).
    pub fn from_name(name: &str) -> Result<Self> {
        INPUTS
            .iter()
            .find(|(n, _, _)| *n == name)
            .map(|(_, i, _)| *i)
            .ok_or_else(|| {
                Error::invalid(
                    "input",
                    format!(
                        "unknown input '{name}', expected one of {}",
                        INPUTS.map(|(n, _, _)| n).join(", ")
                    ),
                )
            })
    }
    /// The unit of the input.
    pub fn unit(self) -> &'static str {
        INPUTS
            .iter()
            .find(|(_, i, _)| *i == self)
            .map_or("", |(_, _, u)| u)
    }
}

/// What to compute ([`BodeRequest::new`] and its setters: fields may be added).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct BodeRequest {
    /// The input's name (as in [`INPUTS`]).
    pub input: String,
    /// The block of A.
    pub model: BodeModel,
    /// Outputs: states (short names) or outputs of the linear model's C and D
    /// ([`OUTPUT_UNITS`]: `nz`, `gamma`, … or `nz_g`, …); empty = every state of the
    /// model.
    pub outputs: Vec<String>,
    /// Fixed states (removed from the model).
    pub fixed: FixedStates,
    /// Lowest frequency [rad/s].
    pub from_radps: f64,
    /// Highest frequency [rad/s].
    pub to_radps: f64,
    /// Number of frequencies, log-spaced.
    pub points: usize,
}

impl BodeRequest {
    /// The response to `input` of every state of the longitudinal block, at 200
    /// log-spaced frequencies from 0.01 to 100 rad/s (the `bode` command's defaults).
    pub fn new(input: &str) -> Self {
        BodeRequest {
            input: input.to_string(),
            model: BodeModel::Lon,
            outputs: vec![],
            fixed: FixedStates::NONE,
            from_radps: 0.01,
            to_radps: 100.0,
            points: 200,
        }
    }
    /// The block of A.
    pub fn model(mut self, model: BodeModel) -> Self {
        self.model = model;
        self
    }
    /// The outputs (empty: every state of the block).
    pub fn outputs(mut self, outputs: Vec<String>) -> Self {
        self.outputs = outputs;
        self
    }
    /// States removed from the model.
    pub fn fixed(mut self, fixed: FixedStates) -> Self {
        self.fixed = fixed;
        self
    }
    /// The frequency range [rad/s] and the number of log-spaced points.
    pub fn frequencies(mut self, from_radps: f64, to_radps: f64, points: usize) -> Self {
        (self.from_radps, self.to_radps, self.points) = (from_radps, to_radps, points);
        self
    }
}

/// One output's response.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OutputResponse {
    /// 20·log10|G| [dB of (output unit)/(input unit)].
    pub magnitude_db: Vec<f64>,
    /// arg G \[deg\], unwrapped.
    pub phase_deg: Vec<f64>,
}

/// A computed frequency response.
#[derive(Debug, Clone, PartialEq)]
pub struct Bode {
    /// The input's name.
    pub input: String,
    /// The model's name.
    pub model: &'static str,
    /// The frequencies [rad/s].
    pub frequency_radps: Vec<f64>,
    /// Per output (its short name, its unit): its response.
    pub outputs: Vec<(String, &'static str, OutputResponse)>,
    /// The complex responses G(jω), per output then frequency.
    pub complex: Vec<Vec<Complex<f64>>>,
}

/// `n` log-spaced frequencies from `a` to `b` (both included).
pub fn log_space(a: f64, b: f64, n: usize) -> Vec<f64> {
    let (la, lb) = (a.log10(), b.log10());
    (0..n)
        .map(|k| {
            if k + 1 == n {
                b
            } else {
                10f64.powf(la + (lb - la) * k as f64 / (n - 1) as f64)
            }
        })
        .collect()
}

/// Phase in degrees of each value, unwrapped (neighbours differ by at most 180°).
pub fn unwrapped_phase_deg(g: &[Complex<f64>]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(g.len());
    for z in g {
        let mut p = z.arg().to_degrees();
        if let Some(&prev) = out.last() {
            p += 360.0 * ((prev - p) / 360.0).round();
        }
        out.push(p);
    }
    out
}

/// G(jω) = (jωI − A)⁻¹ b(ω) at each ω, by a complex LU solve; `None` where jωI − A is
/// singular (an eigenvalue on the imaginary axis at that frequency).
pub fn frequency_response(
    a: &DMatrix<f64>,
    b: &dyn Fn(f64) -> DVector<Complex<f64>>,
    w: &[f64],
) -> Vec<Option<DVector<Complex<f64>>>> {
    let n = a.nrows();
    w.iter()
        .map(|&om| {
            let m = DMatrix::from_fn(n, n, |i, j| {
                let d = if i == j {
                    Complex::new(0.0, om)
                } else {
                    Complex::new(0.0, 0.0)
                };
                d - Complex::new(a[(i, j)], 0.0)
            });
            m.lu().solve(&b(om))
        })
        .collect()
}

/// The outputs of C and D offered (as in [`crate::linearize::OUTPUT_NAMES`]) with
/// their units.
pub const OUTPUT_UNITS: [(&str, &str); crate::linearize::N_OUTPUTS] = [
    ("gamma_rad", "rad"),
    ("nx_g", "g"),
    ("ny_g", "g"),
    ("nz_g", "g"),
    ("qdyn_pa", "Pa"),
    ("power_kw", "kW"),
    ("dpt", "1"),
    ("mach", "1"),
    ("ground_speed_mps", "m/s"),
    ("hdot_mps", "m/s"),
];

/// Where an output's response comes from.
enum OutputRow {
    /// Row of the model's state vector.
    State(usize),
    /// Row of C and D.
    Output(usize),
}

/// One requested output.
struct Output {
    name: String,
    unit: &'static str,
    row: OutputRow,
}

/// The short name of a C/D output: its name without the unit suffix (`nz_g` → `nz`).
fn short_output_name(full: &str) -> &str {
    ["_rad", "_g", "_pa", "_kw", "_mps"]
        .iter()
        .find_map(|u| full.strip_suffix(u))
        .unwrap_or(full)
}

/// The output called `n`: a state of the request's model (`states`), or an output of
/// C and D.
fn output_of(n: &str, r: &BodeRequest, states: &[usize]) -> Result<Output> {
    let k = OUTPUT_UNITS.iter().position(|(full, _)| {
        full.eq_ignore_ascii_case(n.trim())
            || short_output_name(full).eq_ignore_ascii_case(n.trim())
    });
    if let Some(k) = k {
        debug_assert_eq!(OUTPUT_UNITS[k].0, crate::linearize::OUTPUT_NAMES[k]);
        return Ok(Output {
            name: short_output_name(OUTPUT_UNITS[k].0).to_string(),
            unit: OUTPUT_UNITS[k].1,
            row: OutputRow::Output(k),
        });
    }
    let i = FixedStates::state_index("outputs", n).map_err(|_| {
        Error::invalid(
            "outputs",
            format!(
                "unknown output '{}', expected a state ({}) or an output ({})",
                n.trim(),
                SHORT_STATE_NAMES.join(", "),
                OUTPUT_UNITS.map(|(f, _)| short_output_name(f)).join(", ")
            ),
        )
    })?;
    let row = states.iter().position(|&s| s == i).ok_or_else(|| {
        Error::invalid(
            "outputs",
            format!(
                "'{n}' is not a state of the {} model{} (its states: {})",
                r.model.name(),
                if r.fixed.contains(i) {
                    " (it is fixed)"
                } else {
                    ""
                },
                states
                    .iter()
                    .map(|&s| SHORT_STATE_NAMES[s])
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })?;
    Ok(Output {
        name: SHORT_STATE_NAMES[i].to_string(),
        unit: STATE_UNITS[i],
        row: OutputRow::State(row),
    })
}

fn check_request(r: &BodeRequest) -> Result<()> {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !ok(r.from_radps) || !ok(r.to_radps) || r.from_radps >= r.to_radps {
        return Err(Error::invalid(
            "from/to",
            format!(
                "need 0 < from < to (rad/s), got from {} to {}",
                r.from_radps, r.to_radps
            ),
        ));
    }
    if !(2..=100_000).contains(&r.points) {
        return Err(Error::invalid(
            "points",
            format!("must be within 2..100000, got {}", r.points),
        ));
    }
    Ok(())
}

/// The frequency response of `lin` asked for by `r`.
pub fn bode(lin: &LinearModel, r: &BodeRequest) -> Result<Bode> {
    check_request(r)?;
    let input = BodeInput::from_name(&r.input)?;
    let states = r.fixed.free_of(&r.model.states());
    if states.is_empty() {
        return Err(Error::invalid(
            "fix",
            format!(
                "every state of the {} model is fixed: nothing is left to respond",
                r.model.name()
            ),
        ));
    }
    let names: Vec<String> = if r.outputs.is_empty() {
        states
            .iter()
            .map(|&i| SHORT_STATE_NAMES[i].to_string())
            .collect()
    } else {
        r.outputs.clone()
    };
    let rows = names
        .iter()
        .map(|n| output_of(n, r, &states))
        .collect::<Result<Vec<_>>>()?;
    let a = lin.a_block(&states);
    let col = |j: usize| DVector::from_fn(states.len(), |i, _| lin.b[(states[i], j)]);
    let b: Box<dyn Fn(f64) -> DVector<Complex<f64>>> = match input {
        BodeInput::Column(j) => {
            let c = col(j).map(|x| Complex::new(x, 0.0));
            Box::new(move |_| c.clone())
        }
        BodeInput::Gust(k) => {
            let (bw, bwd) = (col(iu::UW + k), col(iu::UWDOT + k));
            Box::new(move |w| DVector::from_fn(bw.len(), |i, _| Complex::new(bw[i], w * bwd[i])))
        }
    };
    let w = log_space(r.from_radps, r.to_radps, r.points);
    let g = frequency_response(&a, &*b, &w);
    if let Some(k) = g.iter().position(|x| x.is_none()) {
        return Err(Error::invalid(
            "from/to",
            format!(
                "jwI - A is singular at {} rad/s (a pole on the imaginary axis)",
                w[k]
            ),
        ));
    }
    let g: Vec<DVector<Complex<f64>>> = g.into_iter().flatten().collect();
    // The input as it enters D: its column, or a gust's velocity and rate columns.
    let d_in = |k: usize, om: f64| -> Complex<f64> {
        match input {
            BodeInput::Column(j) => Complex::new(lin.d[(k, j)], 0.0),
            BodeInput::Gust(a) => {
                Complex::new(lin.d[(k, iu::UW + a)], om * lin.d[(k, iu::UWDOT + a)])
            }
        }
    };
    let complex: Vec<Vec<Complex<f64>>> = rows
        .iter()
        .map(|o| match o.row {
            OutputRow::State(row) => g.iter().map(|v| v[row]).collect(),
            // y = C δx + D δu over the model's states (the others are zero in it).
            OutputRow::Output(k) => g
                .iter()
                .zip(&w)
                .map(|(v, &om)| {
                    states
                        .iter()
                        .enumerate()
                        .map(|(i, &s)| v[i] * lin.c[(k, s)])
                        .sum::<Complex<f64>>()
                        + d_in(k, om)
                })
                .collect(),
        })
        .collect();
    let outputs = rows
        .iter()
        .zip(&complex)
        .map(|(o, c)| {
            let resp = OutputResponse {
                magnitude_db: c.iter().map(|z| 20.0 * z.norm().log10()).collect(),
                phase_deg: unwrapped_phase_deg(c),
            };
            (o.name.clone(), o.unit, resp)
        })
        .collect();
    Ok(Bode {
        input: r.input.clone(),
        model: r.model.name(),
        frequency_radps: w,
        outputs,
        complex,
    })
}

impl Bode {
    /// The JSON of `beaver-mc bode --json`: `{"input", "model", "frequency_radps",
    /// "outputs": {NAME: {"magnitude_db", "phase_deg"}}}` (outputs in the order asked).
    pub fn to_json(&self) -> serde_json::Value {
        let mut outs = serde_json::Map::new();
        for (n, _, r) in &self.outputs {
            outs.insert(n.clone(), serde_json::to_value(r).expect("serialisable"));
        }
        serde_json::json!({
            "input": self.input,
            "model": self.model,
            "frequency_radps": self.frequency_radps,
            "outputs": outs,
        })
    }
}
