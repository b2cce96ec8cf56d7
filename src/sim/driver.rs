//! The driver of a run: the integration loop (stops at output times,
//! noise samples and input edges; restarts; per-step noise; the envelope), and the
//! recorder of the output channels. The loop drives one run or four in SIMD lanes
//! ([`super::batch`]) through the [`Plant`] trait.

use super::aircraft::{Aircraft, Inputs};
use super::channels::CHANNELS;
use super::spec::{ControlRecord, Envelope, NoiseMode, RunOutput, RunSpec, Status};
use super::turb::AIR_PATH;
use super::{ix, NZR};
use crate::error::Result;
use crate::integrate::{all_finite, Solver, Stats, StepError, System};
use crate::model::Vec12;
use crate::trim::TrimPoint;
use nalgebra::SVector;

/// What the integration loop drives: one run, or several in SIMD lanes ([`batch`]).
pub(super) trait Plant<const N: usize>: System<N> {
    /// Runs driven (records kept).
    fn lanes(&self) -> usize;
    /// The turbulence's noise mode and sample time, if any.
    fn noise(&self) -> Option<(NoiseMode, f64)>;
    /// Held noise / discrete filter: the sample of the segment starting at sample k, at
    /// (t, z).
    fn held(&mut self, k: u64, t: f64, z: &SVector<f64, N>);
    /// Per-step noise: a fresh sample at (t, z) (for a step of h).
    fn per_step(&mut self, t: f64, z: &SVector<f64, N>, h: Option<f64>);
    /// Per-step noise: the sample in force was held over an accepted step of `h_s`.
    fn per_step_taken(&mut self, _h_s: f64) {}
    /// Does the plant predict its gusts' mean squares ([`Recorder`] keeps them)?
    fn predicts(&self) -> bool {
        false
    }
    /// Where discontinuous inputs are evaluated on the current segment.
    fn set_t_mid(&mut self, t_mid: f64);
    /// The controller's recorded channel names (none in open loop).
    fn control_names(&self) -> Option<Vec<String>> {
        None
    }
    /// Append the output of every lane at (t, z) to its record.
    fn record(&self, t: f64, z: &SVector<f64, N>, records: &mut [Recorder]);
    /// One accepted step of `solver` from (t, z) towards `t_stop` (the solver's own
    /// step unless the plant computes the stages itself).
    fn step(
        &mut self,
        solver: &mut Solver<N>,
        t: &mut f64,
        z: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> std::result::Result<(), StepError>
    where
        Self: Sized,
        nalgebra::Const<N>: nalgebra::DimMin<nalgebra::Const<N>, Output = nalgebra::Const<N>>,
    {
        solver.step(self, t, z, t_stop)
    }
    /// Why (some lane of) z is non-finite or outside the envelope, if it is.
    fn check(&self, z: &SVector<f64, N>, e: &Envelope) -> Option<Violation>;
}

/// The run-level parts of [`Plant`], the same for every state dimension (inherent, so
/// callers need not name N).
impl Aircraft<'_> {
    pub(super) fn lanes(&self) -> usize {
        1
    }
    pub(super) fn noise(&self) -> Option<(NoiseMode, f64)> {
        self.turb
            .as_ref()
            .map(|t| (t.spec.noise, t.spec.noise_dt_s))
    }
    /// `air_path_m`: the run's z[[`AIR_PATH`]] (the distance flown through the air, in
    /// runs whose von Kármán filters vary with the airspeed; unused otherwise).
    pub(super) fn held(&mut self, k: u64, t: f64, air_path_m: f64) {
        if let Some(tb) = self.turb.as_mut() {
            tb.held(k, t, air_path_m);
        }
    }
    /// `air_path_m` as in [`Aircraft::held`].
    pub(super) fn per_step(&mut self, t: f64, air_path_m: f64, h: Option<f64>) {
        if let Some(tb) = self.turb.as_mut() {
            tb.per_step(t, air_path_m, h);
        }
    }
    pub(super) fn set_t_mid(&mut self, t_mid: f64) {
        self.t_mid = t_mid;
    }
    pub(super) fn per_step_taken(&mut self, h_s: f64) {
        if let Some(tb) = self.turb.as_mut() {
            tb.per_step_taken(h_s);
        }
    }
    pub(super) fn predicts(&self) -> bool {
        self.turb.as_ref().is_some_and(|t| t.pred.is_some())
    }
}

impl<const N: usize> Plant<N> for Aircraft<'_> {
    fn lanes(&self) -> usize {
        Aircraft::lanes(self)
    }
    fn noise(&self) -> Option<(NoiseMode, f64)> {
        Aircraft::noise(self)
    }
    fn held(&mut self, k: u64, t: f64, z: &SVector<f64, N>) {
        Aircraft::held(self, k, t, z[AIR_PATH])
    }
    fn per_step(&mut self, t: f64, z: &SVector<f64, N>, h: Option<f64>) {
        Aircraft::per_step(self, t, z[AIR_PATH], h)
    }
    fn set_t_mid(&mut self, t_mid: f64) {
        Aircraft::set_t_mid(self, t_mid)
    }
    fn per_step_taken(&mut self, h_s: f64) {
        Aircraft::per_step_taken(self, h_s)
    }
    fn predicts(&self) -> bool {
        Aircraft::predicts(self)
    }
    fn control_names(&self) -> Option<Vec<String>> {
        self.ctrl.as_ref().map(|l| l.channel_names())
    }
    fn record(&self, t: f64, z: &SVector<f64, N>, records: &mut [Recorder]) {
        record(self, t, z, &mut records[0]);
    }
    fn step(
        &mut self,
        solver: &mut Solver<N>,
        t: &mut f64,
        z: &mut SVector<f64, N>,
        t_stop: f64,
    ) -> std::result::Result<(), StepError>
    where
        nalgebra::Const<N>: nalgebra::DimMin<nalgebra::Const<N>, Output = nalgebra::Const<N>>,
    {
        // The explicit Runge–Kutta methods with the stages computed here, the model
        // inlined (the solver's own step calls f through `System::rhs` per stage).
        solver.step_own_stages(self, t, z, t_stop)
    }
    fn check(&self, z: &SVector<f64, N>, e: &Envelope) -> Option<Violation> {
        check_envelope(z, e)
    }
}

/// One output row, in the order of [`CHANNELS`].
type Row = [f64; CHANNELS.len()];

/// Rows a [`Recorder`] gathers before moving them into its channels.
const ROW_BLOCK: usize = 8;

/// A run's record: rows are pushed one per output time (one small copy each) and moved
/// into the channels (columns) eight at a time — no per-value capacity checks, and no
/// run-sized row buffer (which, allocated per run, cost a page fault per 4 kB).
pub(super) struct Recorder {
    cols: Vec<Vec<f64>>,
    block: [Row; ROW_BLOCK],
    len: usize,
    /// Predicted gust mean squares per output time (per-step noise only).
    pred: Vec<[f64; 3]>,
    /// A closed-loop run's controller channels and saturation count.
    control: Option<ControlRecorder>,
}

/// The controller's part of a record.
struct ControlRecorder {
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
    saturated: usize,
}

impl Recorder {
    /// Room for `n` output times (and their predictions, when `predicted`).
    pub(super) fn with_capacity(n: usize, predicted: bool) -> Self {
        Recorder {
            cols: (0..CHANNELS.len()).map(|_| Vec::with_capacity(n)).collect(),
            block: [[0.0; CHANNELS.len()]; ROW_BLOCK],
            len: 0,
            pred: Vec::with_capacity(if predicted { n } else { 0 }),
            control: None,
        }
    }

    /// Record the controller's channels `names` too (a closed-loop run).
    fn with_control(mut self, names: Vec<String>, n: usize) -> Self {
        self.control = Some(ControlRecorder {
            cols: names.iter().map(|_| Vec::with_capacity(n)).collect(),
            names,
            saturated: 0,
        });
        self
    }

    /// Append the controller's values (in the order of its names) at one output time,
    /// and whether an actuator is at a limit.
    pub(super) fn push_control(&mut self, values: &[f64], saturated: bool) {
        if let Some(c) = self.control.as_mut() {
            for (col, &v) in c.cols.iter_mut().zip(values) {
                col.push(v);
            }
            c.saturated += usize::from(saturated);
        }
    }

    /// The controller's record (none in open loop).
    fn take_control(&mut self) -> Option<ControlRecord> {
        self.control.take().map(|c| {
            let n = c.cols.first().map_or(0, Vec::len);
            ControlRecord {
                names: c.names,
                saturated_fraction: if n == 0 {
                    f64::NAN
                } else {
                    c.saturated as f64 / n as f64
                },
                channels: c.cols,
            }
        })
    }

    #[inline(always)]
    fn push(&mut self, row: Row) {
        self.block[self.len] = row;
        self.len += 1;
        if self.len == ROW_BLOCK {
            self.flush();
        }
    }

    fn flush(&mut self) {
        let b = &self.block;
        if self.len == ROW_BLOCK {
            for (c, col) in self.cols.iter_mut().enumerate().take(CHANNELS.len()) {
                let vals: [f64; ROW_BLOCK] = std::array::from_fn(|r| b[r][c]);
                col.extend_from_slice(&vals);
            }
        } else {
            for r in &b[..self.len] {
                for (col, &v) in self.cols.iter_mut().zip(r) {
                    col.push(v);
                }
            }
        }
        self.len = 0;
    }

    /// The channels, in the order of [`CHANNELS`], and the predictions.
    pub(super) fn finish(mut self) -> (Vec<Vec<f64>>, Vec<[f64; 3]>) {
        self.flush();
        (self.cols, self.pred)
    }
}

/// How an integration ended, with the records of every lane.
pub(super) struct Integrated {
    pub(super) status: Status,
    pub(super) message: String,
    pub(super) t_end_s: f64,
    pub(super) stats: Stats,
    pub(super) records: Vec<Vec<Vec<f64>>>,
    pub(super) predicted: Vec<Vec<[f64; 3]>>,
    pub(super) control: Vec<Option<ControlRecord>>,
}

impl Integrated {
    /// The output of a single run (lane 0) started from `trim_point`.
    pub(super) fn single_run(mut self, trim_point: &TrimPoint) -> RunOutput {
        RunOutput {
            status: self.status,
            message: self.message,
            t_end_s: self.t_end_s,
            stats: self.stats,
            trim: Some(trim_point.clone()),
            channels: self.records.swap_remove(0),
            predicted_ms: self.predicted.swap_remove(0),
            control: self.control.swap_remove(0),
        }
    }
}

/// Integrate `sys` from z over the run's duration: stops at every output time, noise
/// sample boundary and input edge (never crossed; a restart at each), records at the
/// output times, checks the envelope after every step.
pub(super) fn integrate<const N: usize, P: Plant<N>>(
    spec: &RunSpec,
    sys: &mut P,
    z: &mut SVector<f64, N>,
) -> Result<Integrated>
where
    nalgebra::Const<N>: nalgebra::DimMin<nalgebra::Const<N>, Output = nalgebra::Const<N>>,
{
    let mut solver = Solver::<N>::new(spec.integrator)?;

    let t_end = spec.duration_s;
    let events = spec.event_times();
    let out_dt = 1.0 / spec.output_rate_hz;
    let n_out = (t_end * spec.output_rate_hz + 1e-9).floor() as usize + 1;
    let control = sys.control_names();
    let mut records: Vec<Recorder> = (0..sys.lanes())
        .map(|_| {
            let r = Recorder::with_capacity(n_out, sys.predicts());
            match &control {
                Some(names) => r.with_control(names.clone(), n_out),
                None => r,
            }
        })
        .collect();
    let noise = sys.noise();
    let per_step = noise.is_some_and(|(m, _)| m != NoiseMode::Held);
    let noise_dt = noise
        .filter(|(m, _)| *m == NoiseMode::Held)
        .map(|(_, dt)| dt);

    // First noise sample / per-step sample.
    if noise.is_some() {
        if per_step {
            sys.per_step(0.0, z, solver.proposed_step());
        } else {
            sys.held(0, 0.0, z);
        }
    }
    let mut t = 0.0f64;
    sys.record(t, z, &mut records);
    let (mut k_out, mut k_noise, mut k_ev) = (1usize, 1u64, 0usize);
    let same = |a: f64, b: f64| a.is_finite() && (a - b).abs() <= 1e-9 * a.abs().max(1.0);
    let mut status = Status::Completed;
    let mut message = String::new();
    'outer: while t < t_end && !same(t, t_end) {
        let t_out = k_out as f64 * out_dt;
        let t_noise = noise_dt.map_or(f64::INFINITY, |dt| k_noise as f64 * dt);
        let t_ev = events.get(k_ev).copied().unwrap_or(f64::INFINITY);
        let t_stop = t_out.min(t_noise).min(t_ev).min(t_end);
        sys.set_t_mid(0.5 * (t + t_stop));
        while t < t_stop {
            let t_before = t;
            if let Err(e) = sys.step(&mut solver, &mut t, z, t_stop) {
                status = match e {
                    StepError::StepSizeTooSmall { .. } => Status::StepSizeTooSmall,
                    StepError::NonFinite { .. } => Status::Diverged,
                    StepError::NewtonFailure { .. } => Status::NewtonFailure,
                };
                message = e.to_string();
                break 'outer;
            }
            let taken = solver.stats().steps + solver.stats().rejected;
            if taken >= super::limits::STEP_BUDGET {
                status = Status::StepBudgetExceeded;
                message = format!(
                    "{taken} steps taken by t = {t:.4} s, the budget of a run (integrator settings too fine for the duration?)"
                );
                break 'outer;
            }
            if let Some(v) = sys.check(z, &spec.envelope) {
                status = v.status;
                message = format!("{} at t = {t:.4} s", v.why);
                break 'outer;
            }
            if per_step {
                sys.per_step_taken(t - t_before);
                let h = solver.proposed_step();
                sys.per_step(t, z, h);
                solver.discontinuity();
            }
        }
        let mut restart = false;
        if same(t_noise, t_stop) {
            sys.held(k_noise, t, z);
            k_noise += 1;
            restart = true;
        }
        while k_ev < events.len() && same(events[k_ev], t_stop) {
            k_ev += 1;
            restart = true;
        }
        if restart {
            solver.discontinuity();
        }
        if same(t_out, t_stop) {
            sys.record(t, z, &mut records);
            k_out += 1;
        }
    }
    let mut out = Integrated {
        status,
        message,
        t_end_s: t,
        stats: *solver.stats(),
        records: vec![],
        predicted: vec![],
        control: vec![],
    };
    for mut r in records {
        out.control.push(r.take_control());
        let (cols, pred) = r.finish();
        out.records.push(cols);
        out.predicted.push(pred);
    }
    Ok(out)
}

/// Why a run ends after a step: its state diverged or left the envelope.
pub(super) struct Violation {
    /// [`Status::Diverged`] or [`Status::EnvelopeExceeded`].
    pub(super) status: Status,
    /// What, for the run's message.
    pub(super) why: String,
}

/// Why z is non-finite or outside the envelope, if it is.
pub(super) fn check_envelope<const N: usize>(
    z: &SVector<f64, N>,
    e: &Envelope,
) -> Option<Violation> {
    if !all_finite(z) {
        return Some(Violation {
            status: Status::Diverged,
            why: "non-finite state".into(),
        });
    }
    envelope_violation(z[ix::V], z[ix::ALPHA], z[ix::BETA], e)
}

fn exceeded(why: String) -> Violation {
    Violation {
        status: Status::EnvelopeExceeded,
        why,
    }
}

/// Why (V, α, β) is outside the envelope, if it is (NaN compares as inside).
#[inline(always)]
pub(super) fn envelope_violation(v: f64, a: f64, b: f64, e: &Envelope) -> Option<Violation> {
    if v < e.v_min_mps || v > e.v_max_mps {
        return Some(exceeded(format!(
            "airspeed {v:.3} m/s outside [{}, {}]",
            e.v_min_mps, e.v_max_mps
        )));
    }
    if a.abs() > e.alpha_max_rad {
        return Some(exceeded(format!(
            "|alpha| = {:.4} rad > {}",
            a.abs(),
            e.alpha_max_rad
        )));
    }
    if b.abs() > e.beta_max_rad {
        return Some(exceeded(format!(
            "|beta| = {:.4} rad > {}",
            b.abs(),
            e.beta_max_rad
        )));
    }
    None
}

fn record<const N: usize>(sys: &Aircraft, t: f64, z: &SVector<f64, N>, rec: &mut Recorder) {
    if let Some(p) = sys.turb.as_ref().and_then(|tb| tb.pred.as_ref()) {
        rec.pred.push(p.mean_squares());
    }
    let mut dz = SVector::<f64, N>::zeros();
    // Right-continuous: the inputs in force from t on.
    let Inputs { u, g, gd, rot } = sys.inputs_at(t, t, z, &mut dz);
    let x: Vec12 = z.fixed_rows::<12>(0).into_owned();
    let outputs = if N == NZR {
        sys.model.recorded_outputs_rot(&x, &u, &rot)
    } else {
        sys.model.recorded_outputs(&x, &u)
    };
    let w = sys.turb.as_ref().map_or([0.0; 3], |tb| tb.w);
    push_row(rec, t, &x.into(), &u.into(), [g, gd, w, rot], outputs);
    record_control(sys, t, z, rec);
}

/// A closed-loop run's controller channels at (t, z): the commands, the states, and
/// whether an actuator is at a limit (nothing in open loop).
pub(super) fn record_control<const N: usize>(
    sys: &Aircraft,
    t: f64,
    z: &SVector<f64, N>,
    rec: &mut Recorder,
) {
    if let (true, Some(law)) = (N == super::NZC, &sys.ctrl) {
        let zs = z.as_slice();
        let xc = &zs[super::NZ..];
        let p = law.probe(t, &zs[..12], xc, sys.open_inputs(t).as_slice());
        let (k, n) = (law.inputs.len(), law.n);
        let mut v = [0.0; 6 + crate::control::NC_MAX];
        v[..k].copy_from_slice(&p.cmd[..k]);
        v[k..k + n].copy_from_slice(&xc[..n]);
        rec.push_control(&v[..k + n], p.saturated);
    }
}

/// Append one output row (in the order of [`CHANNELS`]) to a run's record, without
/// rotational gusts (their channels zero).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn push_record(
    rec: &mut Recorder,
    t: f64,
    x: &[f64; 12],
    u: &[f64; 12],
    g: [f64; 3],
    gd: [f64; 3],
    w: [f64; 3],
    outputs: [f64; 4],
) {
    push_row(rec, t, x, u, [g, gd, w, [0.0; 3]], outputs);
}

/// Append one output row: gusts, their rates, the noise and the rotational gusts in
/// `[g, gd, w, rot]`.
#[inline(always)]
pub(super) fn push_row(
    rec: &mut Recorder,
    t: f64,
    x: &[f64; 12],
    u: &[f64; 12],
    [g, gd, w, rot]: [[f64; 3]; 4],
    outputs: [f64; 4],
) {
    let mut row = [0.0; CHANNELS.len()];
    row[0] = t;
    row[1..13].copy_from_slice(x);
    row[13..25].copy_from_slice(u);
    row[25..28].copy_from_slice(&g);
    row[28..31].copy_from_slice(&gd);
    row[31..34].copy_from_slice(&w);
    row[34..38].copy_from_slice(&outputs);
    row[38..41].copy_from_slice(&rot);
    rec.push(row);
}
