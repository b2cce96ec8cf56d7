//! The step-size controller shared by every adaptive family (explicit Runge–Kutta,
//! Adams, BDF): the error norm, the starting step, the trial step fitted to the stop,
//! the acceptance test with its `min_step` floor, and the next proposal after an
//! accepted or a rejected step. The families differ only in the error estimate, the
//! exponent's order q, and the growth limit they pass in.

use super::{eval, MinStepPolicy, Settings, Stats, StepError, System};
use nalgebra::SVector;

/// One trial step as the controller proposes it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Trial {
    /// The proposal limited to `max_step`, before it was fitted to the stop (which may
    /// stretch it by up to 1 %).
    pub(super) h_prop: f64,
    /// The step to try.
    pub(super) h: f64,
    /// Whether the step ends at the stop.
    pub(super) reaches: bool,
    /// Its end: exactly the stop when it reaches it.
    pub(super) t_new: f64,
}

/// The probe of the starting-step estimate ([`Controller::initial_probe`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct InitialProbe<const N: usize> {
    /// The probe step.
    h0: f64,
    /// The weighted norm of f0.
    d1: f64,
    /// Where f is evaluated: t + h0 ...
    pub(super) t1: f64,
    /// ... and x + h0·f0.
    pub(super) x1: SVector<f64, N>,
}

/// How an accepted step that was shortened to land on a stop informs the next proposal
/// (a shortened step says little about the next one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum AfterStop {
    /// At least the proposal before the stop (explicit Runge–Kutta).
    KeepProposal,
    /// At least the proposal before the stop, but at most twice the new step's own
    /// proposal (multistep methods, whose history the stop's short step enters).
    AtMostDouble,
}

/// The shared step-size controller: tolerances and step limits from the settings, and
/// the proposal for the next step.
#[derive(Debug, Clone)]
pub(super) struct Controller {
    rtol: f64,
    atol: f64,
    min_step: f64,
    max_step: f64,
    policy: MinStepPolicy,
    /// Proposed next step; 0 = not yet chosen.
    h: f64,
}

/// err^(−1/(q+1)), the step ratio an error `err` of an order-q estimate allows before
/// the safety factor; 1e3 (more than any growth limit) for a zero error.
#[inline]
pub(super) fn growth(err: f64, q: f64) -> f64 {
    if err == 0.0 {
        1e3
    } else {
        err.powf(-1.0 / (q + 1.0))
    }
}

/// The step ratio 0.9·`g` limited to [0.2, `max_fac`].
#[inline]
pub(super) fn ratio(g: f64, max_fac: f64) -> f64 {
    (0.9 * g).clamp(0.2, max_fac)
}

/// [`all_finite`](super::all_finite) of x_new and [`Controller::err_norm`] (∞ when
/// x_new is not finite) of `L` runs at once, each with its tolerances `tol[l]` = (rtol,
/// atol), the vectors laid out state-major (element i of lane l at `L·i + l`, as the
/// runs in SIMD lanes keep them). Per lane exactly the IEEE operations of the
/// single run's: the scale atol + rtol·max(|x|, |x_new|), the quotient |e| / scale, the
/// running max. Where `err_norm` returns ∞ at the first NaN quotient, this notes it and
/// keeps going (a NaN never enters `f64::max`'s result), so the loop has no exit and
/// runs over the lanes side by side; the max of the non-NaN quotients, all ≥ +0, does
/// not depend on their order.
#[inline(always)]
pub(crate) fn err_norm_lanes<const L: usize>(
    tol: [(f64, f64); L],
    e: &[f64],
    x: &[f64],
    x_new: &[f64],
) -> ([bool; L], [f64; L]) {
    let n = e.len() / L;
    debug_assert!(e.len() == n * L && x.len() == n * L && x_new.len() == n * L);
    let mut finite = [true; L];
    let mut nan = [false; L];
    let mut m = [0.0f64; L];
    for i in 0..n {
        for l in 0..L {
            let k = L * i + l;
            let (rtol, atol) = tol[l];
            #[allow(clippy::eq_op)]
            let fin = x_new[k] - x_new[k] == 0.0;
            finite[l] &= fin;
            let sc = atol + rtol * x[k].abs().max(x_new[k].abs());
            let r = e[k].abs() / sc;
            nan[l] |= r.is_nan();
            m[l] = m[l].max(r);
        }
    }
    let err = std::array::from_fn(|l| {
        if finite[l] && !nan[l] {
            m[l]
        } else {
            f64::INFINITY
        }
    });
    (finite, err)
}

/// Limit `h` so that the step ends exactly at `t_stop` when it would reach (within 1 %)
/// or pass it. Returns (h, reaches_stop).
fn fit(h: f64, t: f64, t_stop: f64) -> (f64, bool) {
    let rem = t_stop - t;
    if h >= rem / 1.01 {
        (rem, true)
    } else {
        (h, false)
    }
}

impl Controller {
    /// The controller of validated `settings`; its first proposal is the initial step.
    pub(super) fn new(settings: &Settings) -> Self {
        Controller {
            rtol: settings.rtol,
            atol: settings.atol,
            min_step: settings.min_step,
            max_step: settings.max_step,
            policy: settings.min_step_policy,
            h: settings.initial_step.unwrap_or(0.0),
        }
    }

    /// The proposal for the next step limited to `max_step`, if one was chosen.
    pub(super) fn proposal(&self) -> Option<f64> {
        (self.h > 0.0).then(|| self.h.min(self.max_step))
    }

    /// Whether a proposal was chosen (an initial step or a step taken).
    pub(super) fn has_proposal(&self) -> bool {
        self.h > 0.0
    }

    /// A (re)start with the starting-step estimate `h0`: the proposal becomes the
    /// smaller of the two (`h0` when there is none).
    pub(super) fn start(&mut self, h0: f64) {
        self.h = if self.h > 0.0 { self.h.min(h0) } else { h0 };
    }

    /// The next trial step from t towards `t_stop`.
    #[inline]
    pub(super) fn trial(&self, t: f64, t_stop: f64) -> Trial {
        let h_prop = self.h.min(self.max_step);
        let (h, reaches) = fit(h_prop, t, t_stop);
        let t_new = if reaches { t_stop } else { t + h };
        Trial {
            h_prop,
            h,
            reaches,
            t_new,
        }
    }

    /// Max-norm of `e` scaled by atol + rtol·max(|x|, |x_new|) (∞ if any ratio is NaN).
    pub(super) fn err_norm<const N: usize>(
        &self,
        e: &SVector<f64, N>,
        x: &SVector<f64, N>,
        x_new: &SVector<f64, N>,
    ) -> f64 {
        let (rtol, atol) = (self.rtol, self.atol);
        let mut m = 0.0f64;
        for i in 0..N {
            let sc = atol + rtol * x[i].abs().max(x_new[i].abs());
            let r = e[i].abs() / sc;
            if r.is_nan() {
                return f64::INFINITY;
            }
            m = m.max(r);
        }
        m
    }

    /// The tolerances (rtol, atol) of the error norm ([`err_norm_lanes`]).
    pub(super) fn tolerances(&self) -> (f64, f64) {
        (self.rtol, self.atol)
    }

    /// Hairer's starting step (HNW I, §II.4 "Starting step size") from (t, x) with
    /// f0 = f(t, x), for a method of order `p`; one extra right-hand-side evaluation
    /// (at the probe of [`Controller::initial_probe`], then
    /// [`Controller::initial_finish`]; runs in lanes make the two halves themselves).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn initial_step<const N: usize, S: System<N>>(
        &self,
        stats: &mut Stats,
        sys: &mut S,
        t: f64,
        x: &SVector<f64, N>,
        f0: &SVector<f64, N>,
        p: u32,
        t_stop: f64,
    ) -> f64 {
        let probe = self.initial_probe(t, x, f0, t_stop);
        let f1 = eval(stats, sys, probe.t1, &probe.x1);
        self.initial_finish(x, f0, &probe, &f1, p)
    }

    /// The weighted RMS norm of the starting-step estimate.
    #[inline]
    fn initial_rms<const N: usize>(&self, v: &SVector<f64, N>, x: &SVector<f64, N>) -> f64 {
        let (rtol, atol) = (self.rtol, self.atol);
        (v.iter()
            .zip(x.iter())
            .map(|(a, b)| (a / (atol + rtol * b.abs())).powi(2))
            .sum::<f64>()
            / N as f64)
            .sqrt()
    }

    /// The first half of [`Controller::initial_step`]: the explicit Euler probe
    /// (t1, x1) = (t + h0, x + h0·f0) at which f is evaluated next.
    pub(super) fn initial_probe<const N: usize>(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        f0: &SVector<f64, N>,
        t_stop: f64,
    ) -> InitialProbe<N> {
        let (d0, d1) = (self.initial_rms(x, x), self.initial_rms(f0, x));
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        h0 = h0.min(t_stop - t).min(self.max_step);
        InitialProbe {
            h0,
            d1,
            t1: t + h0,
            x1: x + f0 * h0,
        }
    }

    /// The second half of [`Controller::initial_step`], from f1 = f(t1, x1) at the
    /// probe: the starting step.
    pub(super) fn initial_finish<const N: usize>(
        &self,
        x: &SVector<f64, N>,
        f0: &SVector<f64, N>,
        probe: &InitialProbe<N>,
        f1: &SVector<f64, N>,
        p: u32,
    ) -> f64 {
        let h0 = probe.h0;
        let d2 = self.initial_rms(&(f1 - f0), x) / h0;
        let dm = probe.d1.max(d2);
        let h1 = if dm <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dm).powf(1.0 / (p as f64 + 1.0))
        };
        (100.0 * h0).min(h1).min(self.max_step).max(self.min_step)
    }

    /// Is the trial with error `err` (finite solution or not) accepted? Either it passes
    /// the error test, or it is taken at the `min_step` floor under the `accept` policy
    /// (counted in `clamped_min_step`).
    #[inline]
    pub(super) fn accepts(&self, stats: &mut Stats, err: f64, trial: &Trial, finite: bool) -> bool {
        if err <= 1.0 {
            return true;
        }
        if !self.floor_accept(trial.h, trial.h_prop, finite) {
            return false;
        }
        if err > 1.0 {
            stats.clamped_min_step += 1;
        }
        true
    }

    /// The proposal after an accepted `trial` whose family chose the next step
    /// `h_next`: stretched by `after_stop` when the trial was shortened to a stop, then
    /// limited to [min_step, max_step]. A proposal below min_step is tried at min_step;
    /// the policy decides only when that step then fails its error test (as MATLAB's
    /// hmin).
    #[inline]
    pub(super) fn accepted(&mut self, trial: &Trial, h_next: f64, after_stop: AfterStop) {
        let mut h_next = h_next;
        if trial.reaches {
            h_next = match after_stop {
                AfterStop::KeepProposal => h_next.max(trial.h_prop),
                AfterStop::AtMostDouble => h_next.max(trial.h_prop.min(h_next * 2.0)),
            };
        }
        self.h = h_next.min(self.max_step).max(self.min_step);
    }

    /// A step that failed its error test is nevertheless taken when it already is at or
    /// below `min_step` under the `accept` policy — also when a stop shortened it: the
    /// controller cannot go lower, and retrying would loop (issue 5 regression).
    /// `h` is the trial step and `h_prop` the controller's proposal before it was fitted to
    /// the stop (which may stretch it by 1 %): the floor is reached when either is at
    /// `min_step` up to round-off.
    fn floor_accept(&self, h: f64, h_prop: f64, finite: bool) -> bool {
        self.at_floor(h, h_prop)
            && finite
            && self.min_step > 0.0
            && self.policy == MinStepPolicy::Accept
    }

    fn at_floor(&self, h: f64, h_prop: f64) -> bool {
        h.min(h_prop) <= self.min_step * (1.0 + 1e-9)
    }

    /// Count a rejected `trial` at t and choose the next: h·0.9·err^(−1/(q+1)) limited to
    /// [0.2, max_fac] (0.2 after a non-finite trial). Fails when the trial was non-finite
    /// at `min_step`, when the step falls below round-off, or below `min_step` under the
    /// `fail` policy.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn rejected(
        &mut self,
        stats: &mut Stats,
        t: f64,
        trial: &Trial,
        err: f64,
        q: f64,
        finite: bool,
        max_fac: f64,
    ) -> Result<(), StepError> {
        let h = trial.h;
        stats.rejected += 1;
        if !finite && self.at_floor(h, trial.h_prop) {
            return Err(StepError::NonFinite { t_s: t });
        }
        let fac = if finite {
            ratio(err.powf(-1.0 / (q + 1.0)), max_fac)
        } else {
            0.2
        };
        let wanted = h * fac;
        if wanted < 1e-14 * t.abs().max(1.0) {
            return Err(if finite {
                StepError::StepSizeTooSmall {
                    t_s: t,
                    h_wanted_s: wanted,
                }
            } else {
                StepError::NonFinite { t_s: t }
            });
        }
        self.h = self.min_step_check(t, wanted)?;
        Ok(())
    }

    /// Count a step h at t rejected because Newton's iteration did not converge, and try
    /// a quarter of it; fails at `min_step`, below round-off, or below `min_step` under
    /// the `fail` policy.
    pub(super) fn newton_failed(
        &mut self,
        stats: &mut Stats,
        t: f64,
        h: f64,
    ) -> Result<(), StepError> {
        stats.rejected += 1;
        let wanted = h * 0.25;
        if h <= self.min_step || wanted < 1e-14 * t.abs().max(1.0) {
            return Err(StepError::NewtonFailure { t_s: t });
        }
        self.h = self.min_step_check(t, wanted)?;
        Ok(())
    }

    /// Apply the min-step policy to a wanted step; Err when it must fail.
    fn min_step_check(&self, t: f64, h_wanted: f64) -> Result<f64, StepError> {
        let hmin = self.min_step;
        if h_wanted >= hmin {
            return Ok(h_wanted);
        }
        match self.policy {
            MinStepPolicy::Accept => Ok(hmin),
            MinStepPolicy::Fail => Err(StepError::StepSizeTooSmall {
                t_s: t,
                h_wanted_s: h_wanted,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SVector;

    /// [`err_norm_lanes`] equals [`all_finite`](super::super::all_finite) and
    /// [`Controller::err_norm`] of each lane alone bit for bit, with NaN quotients,
    /// infinite and NaN solutions and a zero error among the lanes.
    #[test]
    fn lane_error_norms_equal_single_ones() {
        const N: usize = 5;
        let settings = Settings {
            rtol: 1e-7,
            atol: 1e-9,
            ..Settings::default()
        };
        let ctl = Controller::new(&settings);
        let mut lanes: [[SVector<f64, N>; 3]; 4] = [[SVector::zeros(); 3]; 4];
        for (l, v) in lanes.iter_mut().enumerate() {
            for i in 0..N {
                let s = (l * N + i) as f64;
                v[0][i] = 1e-9 * (s * 0.7).sin(); // e
                v[1][i] = (s * 1.3).cos() * 10f64.powi(i as i32 - 2); // x
                v[2][i] = v[1][i] + 1e-6 * (s * 0.3).sin(); // x_new
            }
        }
        lanes[1][0][2] = f64::NAN; // a NaN quotient
        lanes[2][2][4] = f64::INFINITY; // x_new not finite
        lanes[3][0] = SVector::zeros(); // a zero error
        let layout =
            |j: usize| -> Vec<f64> { (0..N * 4).map(|k| lanes[k % 4][j][k / 4]).collect() };
        let tol = [ctl.tolerances(); 4];
        let (finite, err) = err_norm_lanes(tol, &layout(0), &layout(1), &layout(2));
        for (l, v) in lanes.iter().enumerate() {
            let fin = super::super::all_finite(&v[2]);
            let want = if fin {
                ctl.err_norm(&v[0], &v[1], &v[2])
            } else {
                f64::INFINITY
            };
            assert_eq!(finite[l], fin, "lane {l}");
            assert_eq!(err[l].to_bits(), want.to_bits(), "lane {l}");
        }
        assert_eq!(finite, [true, true, false, true]);
        assert!(err[1].is_infinite() && err[3] == 0.0 && err[0] > 0.0);
    }
}
