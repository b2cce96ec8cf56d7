//! The controller as a run evaluates it: the loops' blocks stacked into one
//! ẋc = A xc + B e, uc = C xc + D e over the distinct inputs driven, then the
//! actuators (lag, rate and position limits) — generic over [`Real`], so one run and
//! four in SIMD lanes perform the same IEEE operations in the same order.

use super::loops::{expand, input, Block};
use super::spec::{ControllerSpec, Feedback, Reference};
use super::{fault, NC_MAX};
use crate::error::{ControllerFault, Error, Result};
use crate::numerics::Real;
use nalgebra::DMatrix;

/// The most measured channels of a controller.
pub const NM_MAX: usize = 12;

/// The documented range of an actuator's lag \[s\] (below it the lag is stiff for the
/// explicit integrators at their usual steps; above it no actuator).
pub const LAG_MIN_S: f64 = 1e-3;
/// See [`LAG_MIN_S`].
pub const LAG_MAX_S: f64 = 1e3;

/// An actuator as the law applies it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// Lowest and highest total input.
    pub min: f64,
    /// Highest total input.
    pub max: f64,
    /// Largest |rate| (infinite: none).
    pub rate: f64,
    /// The lag's time constant \[s\] and the index of its state among the controller's
    /// (none: no lag).
    pub lag: Option<(f64, usize)>,
}

impl Actuator {
    /// No limits, no lag.
    pub const NONE: Actuator = Actuator {
        min: f64::NEG_INFINITY,
        max: f64::INFINITY,
        rate: f64::INFINITY,
        lag: None,
    };
    fn limited(&self) -> bool {
        self.min > f64::NEG_INFINITY || self.max < f64::INFINITY
    }
}

/// A built controller at a trim: everything a run needs, sizes fixed.
#[derive(Debug, Clone, PartialEq)]
pub struct Law {
    /// The loops' name (`altitude-hold + yaw-damper`).
    pub name: String,
    /// States of the loops (the actuators' lags follow them).
    pub n_loop: usize,
    /// All states: the loops' and the lags'.
    pub n: usize,
    /// Measured states (FDC indices), their feedback and reference.
    pub measured: Vec<(usize, Feedback, Reference)>,
    /// The distinct inputs driven (FDC indices).
    pub inputs: Vec<usize>,
    /// The actuator of each driven input.
    pub actuators: Vec<Actuator>,
    /// A (n_loop × n_loop), B (n_loop × m), C (k × n_loop), D (k × m), row-major.
    pub a: DMatrix<f64>,
    /// B.
    pub b: DMatrix<f64>,
    /// C.
    pub c: DMatrix<f64>,
    /// D.
    pub d: DMatrix<f64>,
    /// The trim states (Δy = y − y0).
    pub x0: [f64; 12],
    /// The evaluation's form of the above ([`Program`]).
    prog: Program,
}

/// What [`Law::eval`] runs: per measured channel its state, trim value and constant
/// reference (the signals apart), and the nonzero entries of [A B] and [C D] in row
/// order (A's before B's, each by column), so the sums are those of the dense
/// products without their exact zero terms.
#[derive(Debug, Clone, PartialEq)]
struct Program {
    /// (state index, trim value, error form?, constant reference).
    meas: Vec<(usize, f64, bool, f64)>,
    /// The reference signals: (measured channel, reference).
    signals: Vec<(usize, Reference)>,
    /// The columns of [xc, e] with a nonzero coefficient, each with its column of
    /// [A B] (ẋc's rows) and of [C D] (uc's rows): ẋc = Σ_j col_j·v_j in column order
    /// (every row at once).
    cols: Vec<(u8, [f64; NC_MAX], [f64; 6])>,
}

/// Columns of [xc, e] as one vector: the states, then the errors.
const NV: usize = NC_MAX + NM_MAX;

impl Program {
    fn new(
        measured: &[(usize, Feedback, Reference)],
        x0: &[f64; 12],
        [a, b, c, d]: [&DMatrix<f64>; 4],
    ) -> Program {
        let mut cols = vec![];
        for (m_ab, m_cd, off) in [(a, c, 0), (b, d, NC_MAX)] {
            for j in 0..m_ab.ncols() {
                let kx: [f64; NC_MAX] =
                    std::array::from_fn(|r| if r < m_ab.nrows() { m_ab[(r, j)] } else { 0.0 });
                let ku: [f64; 6] =
                    std::array::from_fn(|r| if r < m_cd.nrows() { m_cd[(r, j)] } else { 0.0 });
                if kx.iter().chain(&ku).any(|&k| k != 0.0) {
                    // Sizes are at most NC_MAX and NM_MAX (checked before): a u8.
                    cols.push(((off + j) as u8, kx, ku));
                }
            }
        }
        Program {
            meas: measured
                .iter()
                .map(|(s, fb, r)| {
                    let c = match r {
                        Reference::Constant(c) => *c,
                        Reference::Signal(_) => 0.0,
                    };
                    (*s, x0[*s], *fb == Feedback::Error, c)
                })
                .collect(),
            signals: measured
                .iter()
                .enumerate()
                .filter(|(_, (_, fb, r))| {
                    *fb == Feedback::Error && matches!(r, Reference::Signal(_))
                })
                .map(|(i, (_, _, r))| (i, *r))
                .collect(),
            cols,
        }
    }
}

/// What the law gives at one time, for the record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    /// The command of each driven input (trim + uc), before the actuator.
    pub cmd: [f64; 6],
    /// Is some actuator at a position or rate limit?
    pub saturated: bool,
}

impl Law {
    /// The law of `spec` at the trim states `x0`; sizes, names and settings checked
    /// (errors name the loops).
    pub fn new(spec: &ControllerSpec, x0: &[f64; 12]) -> Result<Law> {
        let name = spec.name();
        Self::build(spec, x0, name.clone()).map_err(|e| match e {
            Error::Controller { fault, .. } => Error::Controller {
                loop_name: name,
                fault,
            },
            other => other,
        })
    }

    fn build(spec: &ControllerSpec, x0: &[f64; 12], name: String) -> Result<Law> {
        if spec.loops.is_empty() {
            return Err(fault(ControllerFault::Setting {
                key: "loop".into(),
                why: "no loops (give at least one [[controller.loop]])".into(),
            }));
        }
        let blocks: Vec<Block> = spec.loops.iter().map(expand).collect::<Result<_>>()?;
        let n_loop: usize = blocks.iter().map(|b| b.a.nrows()).sum();
        let m: usize = blocks.iter().map(|b| b.measured.len()).sum();
        let mut inputs: Vec<usize> = vec![];
        for b in &blocks {
            for &i in &b.inputs {
                if !inputs.contains(&i) {
                    inputs.push(i);
                }
            }
        }
        let k = inputs.len();
        let (mut a, mut bm) = (DMatrix::zeros(n_loop, n_loop), DMatrix::zeros(n_loop, m));
        let (mut c, mut d) = (DMatrix::zeros(k, n_loop), DMatrix::zeros(k, m));
        let mut measured = vec![];
        let (mut r0, mut c0) = (0, 0);
        for bl in &blocks {
            let (n_i, m_i) = (bl.a.nrows(), bl.measured.len());
            a.view_mut((r0, r0), (n_i, n_i)).copy_from(&bl.a);
            bm.view_mut((r0, c0), (n_i, m_i)).copy_from(&bl.b);
            for (row, inp) in bl.inputs.iter().enumerate() {
                let kk = inputs.iter().position(|i| i == inp).expect("collected");
                for j in 0..n_i {
                    c[(kk, r0 + j)] += bl.c[(row, j)];
                }
                for j in 0..m_i {
                    d[(kk, c0 + j)] += bl.d[(row, j)];
                }
            }
            measured.extend(bl.measured.iter().copied());
            (r0, c0) = (r0 + n_i, c0 + m_i);
        }
        for (key, v) in [("a", &a), ("b", &bm), ("c", &c), ("d", &d)] {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(fault(ControllerFault::Setting {
                    key: key.into(),
                    why: format!("gains must be finite, got {x}"),
                }));
            }
        }
        if m > NM_MAX {
            return Err(fault(ControllerFault::Setting {
                key: "measured".into(),
                why: format!("{m} measured channels, at most {NM_MAX}"),
            }));
        }
        let mut actuators = vec![Actuator::NONE; k];
        let mut n = n_loop;
        for (key, act) in &spec.actuator {
            let i = input(key)?;
            let Some(kk) = inputs.iter().position(|&j| j == i) else {
                return Err(fault(ControllerFault::Setting {
                    key: format!("actuator.{key}"),
                    why: "no loop drives this input".into(),
                }));
            };
            actuators[kk] = actuator(key, act, &mut n)?;
        }
        if n > NC_MAX {
            return Err(fault(ControllerFault::TooManyStates {
                states: n,
                max: NC_MAX,
            }));
        }
        let prog = Program::new(&measured, x0, [&a, &bm, &c, &d]);
        Ok(Law {
            prog,
            name,
            n_loop,
            n,
            measured,
            inputs,
            actuators,
            a,
            b: bm,
            c,
            d,
            x0: *x0,
        })
    }

    /// The loops at time `t` (blocks of the references at `t_sig`) with aircraft
    /// states `x` and controller states `xc`: the loop states' ẋc into `dxc`, and the
    /// command uc of each driven input (in the order of [`Law::inputs`]).
    #[inline(always)]
    fn commands<T: Real>(&self, t: f64, t_sig: f64, x: &[T], xc: &[T], dxc: &mut [T]) -> [T; 6] {
        let zero = T::splat(0.0);
        let p = &self.prog;
        // v = [xc (NC_MAX), e (NM_MAX)]
        let mut v = [zero; NV];
        v[..NC_MAX].copy_from_slice(&xc[..NC_MAX]);
        let mut r = [0.0; NM_MAX];
        for (ri, &(_, _, _, c)) in r.iter_mut().zip(&p.meas) {
            *ri = c;
        }
        for &(i, ref sig) in &p.signals {
            r[i] = sig.value(if sig.is_block() { t_sig } else { t });
        }
        for ((vi, &(s, y0, error, _)), &ri) in v[NC_MAX..].iter_mut().zip(&p.meas).zip(&r) {
            let dy = x[s] - y0;
            *vi = if error { T::splat(ri) - dy } else { dy };
        }
        let mut d = [zero; NC_MAX];
        let mut uc = [zero; 6];
        for (j, kx, ku) in &p.cols {
            let vj = v[*j as usize % NV];
            for (dr, &k) in d.iter_mut().zip(kx) {
                *dr = *dr + vj * k;
            }
            for (ur, &k) in uc.iter_mut().zip(ku) {
                *ur = *ur + vj * k;
            }
        }
        dxc[..self.n_loop].copy_from_slice(&d[..self.n_loop]);
        uc
    }

    /// Evaluate at time `t` (blocks of the references at `t_sig`) with aircraft states
    /// `x` and controller states `xc` (the first [`Law::n`] used): adds the actuators'
    /// outputs to the inputs `u` (trim + open-loop signals) and writes ẋc into `dxc`.
    #[inline(always)]
    pub fn eval<T: Real>(&self, t: f64, t_sig: f64, x: &[T], xc: &[T], u: &mut [T], dxc: &mut [T]) {
        let uc = self.commands(t, t_sig, x, xc, dxc);
        for (k, (&inp, act)) in self.inputs.iter().zip(&self.actuators).enumerate() {
            let out = match act.lag {
                Some((tau, s)) => {
                    let rate = (uc[k] - xc[s]) / tau;
                    dxc[s] = if act.rate < f64::INFINITY {
                        let lim = act.rate;
                        rate.map_lanes(|v| v.clamp(-lim, lim))
                    } else {
                        rate
                    };
                    xc[s]
                }
                None => uc[k],
            };
            let total = u[inp] + out;
            u[inp] = if act.limited() {
                let (lo, hi) = (act.min, act.max);
                total.map_lanes(|v| v.clamp(lo, hi))
            } else {
                total
            };
        }
    }

    /// The commands (trim + open-loop + uc, before the actuators) and whether an
    /// actuator is at a position or rate limit, at (t, x, xc) with the inputs `u_open`
    /// before the controller (trim + open-loop signals; right-continuous, as recorded).
    pub fn probe(&self, t: f64, x: &[f64], xc: &[f64], u_open: &[f64]) -> Probe {
        let mut dxc = [0.0; NC_MAX];
        let uc = self.commands(t, t, x, xc, &mut dxc);
        let mut cmd = [f64::NAN; 6];
        let mut saturated = false;
        for (k, (&inp, act)) in self.inputs.iter().zip(&self.actuators).enumerate() {
            cmd[k] = u_open[inp] + uc[k];
            let out = match act.lag {
                Some((tau, s)) => {
                    saturated |= ((uc[k] - xc[s]) / tau).abs() > act.rate;
                    xc[s]
                }
                None => uc[k],
            };
            let total = u_open[inp] + out;
            saturated |= total < act.min || total > act.max;
        }
        Probe { cmd, saturated }
    }

    /// The names of the recorded controller channels: each driven input's command
    /// (`de_cmd_rad`, …), then the states `xc1` … (their units are the loop's).
    pub fn channel_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .inputs
            .iter()
            .map(|&i| {
                let n = super::ACTUATED[i];
                let (sym, unit) = n.split_once('_').expect("<symbol>_<unit>");
                format!("{sym}_cmd_{unit}")
            })
            .collect();
        v.extend((1..=self.n).map(|i| format!("xc{i}")));
        v
    }

    /// Every event time of the references (block and ramp edges).
    pub fn events(spec: &ControllerSpec) -> Vec<f64> {
        spec.events()
    }
}

fn actuator(key: &str, a: &super::spec::ActuatorSpec, n: &mut usize) -> Result<Actuator> {
    let bad = |what: &str, why: String| {
        fault(ControllerFault::Setting {
            key: format!("actuator.{key}.{what}"),
            why,
        })
    };
    // A limit not wanted is left out, so a given one is a finite number.
    for (what, v) in [("min", a.min), ("max", a.max), ("rate", a.rate)] {
        if let Some(v) = v.filter(|v| !v.is_finite()) {
            return Err(bad(
                what,
                format!("must be a finite number (leave the key out for no limit), got {v}"),
            ));
        }
    }
    let (min, max) = (
        a.min.unwrap_or(f64::NEG_INFINITY),
        a.max.unwrap_or(f64::INFINITY),
    );
    if min >= max {
        return Err(bad("min", format!("min {min} must be below max {max}")));
    }
    let rate = a.rate.unwrap_or(f64::INFINITY);
    if rate <= 0.0 {
        return Err(bad("rate", format!("must be > 0, got {rate}")));
    }
    let lag = match a.lag_s {
        Some(tau) if (LAG_MIN_S..=LAG_MAX_S).contains(&tau) => {
            *n += 1;
            Some((tau, *n - 1))
        }
        Some(tau) => {
            return Err(bad(
                "lag_s",
                format!("must be within {LAG_MIN_S}..{LAG_MAX_S} s (faster lags are stiff for the explicit integrators), got {tau}"),
            ))
        }
        None if a.rate.is_some() => {
            return Err(bad(
                "rate",
                "a rate limit acts on the lag's state: give lag_s too".into(),
            ))
        }
        None => None,
    };
    Ok(Actuator {
        min,
        max,
        rate,
        lag,
    })
}
