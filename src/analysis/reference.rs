//! Reference: the theory a cell's channels are judged against — the expected Welch
//! estimate of the sampled turbulence process for a gust (Dryden, or the von Kármán
//! filters as simulated), of the linear model's response (with the cell's filters) for
//! an aircraft channel — and the continuous spectra drawn beside them.

use super::applicability::Applies;
use super::Frame;
use crate::campaign::expand::Cell;
use crate::error::{Error, Result};
use crate::sim::FilterStart;
use crate::sim::Spectrum;
use crate::stats::response::{is_response_channel, ResponseModel};
use crate::trim::TrimPoint;
use crate::turbulence::per_step::{sample_variance, PerStepProcess};
use crate::turbulence::rotational::{self, RotAxis};
use crate::turbulence::spectra::{psd_per_hz, sampled_autocovariance};
use crate::turbulence::von_karman::{self, ModalFilter};
use crate::turbulence::{Axis, DrydenParams};
use crate::welch::Welch;
use std::collections::BTreeMap;

/// The theory of one gust channel of a cell.
pub struct GustReference {
    /// Autocovariance of the sampled process at the output lags.
    pub r: Vec<f64>,
    /// Expected Welch estimate per bin.
    pub expected: Vec<f64>,
    /// Continuous Dryden Φ(f) per bin.
    pub continuous: Vec<f64>,
    /// Airspeed the theory is evaluated at [m/s].
    pub v_mps: f64,
    /// von Kármán: the largest |ln(filter/exact)| of the realised filter's continuous
    /// spectrum over the drawn bins (how far the rational fit is from the exact
    /// spectrum there); NaN for Dryden, whose filters are exact.
    pub fit_max_abs_log: f64,
}

/// The gust reference of `axis` with parameters `params` at airspeed `v_mps`, for the
/// cell's `spectrum` (von Kármán: its filters as simulated, [`ModalFilter`]).
#[allow(clippy::too_many_arguments)]
pub fn gust_reference(
    frame: &Frame,
    welch: &mut Welch,
    params: &DrydenParams,
    axis: Axis,
    v_mps: f64,
    noise_dt_s: f64,
    applies: Applies,
    spectrum: Spectrum,
) -> Result<GustReference> {
    let count = frame.cfg.nperseg.max(frame.n_samples) * applies.mstep;
    let vk = (spectrum == Spectrum::VonKarman).then(|| ModalFilter::new(params, axis, v_mps));
    let r_fine = match &vk {
        None => sampled_autocovariance(params, axis, v_mps, noise_dt_s, applies.model, count),
        // The filters as simulated (their own expected Welch estimate), not the exact
        // spectrum: the fit's deviation is reported beside the verdict.
        Some(f) => f.sampled_autocovariance(noise_dt_s, applies.model, count),
    };
    let r: Vec<f64> = r_fine.iter().step_by(applies.mstep).copied().collect();
    let expected = welch.expected(&r, frame.fs_hz)?;
    let continuous = exact_psd(frame, params, axis, v_mps, spectrum);
    let fit_max_abs_log = vk.map_or(f64::NAN, |f| {
        fit_max_abs_log(frame, |f_hz| f.psd_per_hz(f_hz), &continuous)
    });
    Ok(GustReference {
        r,
        expected,
        continuous,
        v_mps,
        fit_max_abs_log,
    })
}

/// The continuous one-sided PSD per Hz of the standard's `spectrum` for gust `axis` at
/// every bin of the frame (Dryden, or the exact von Kármán form).
pub fn exact_psd(
    frame: &Frame,
    params: &DrydenParams,
    axis: Axis,
    v_mps: f64,
    spectrum: Spectrum,
) -> Vec<f64> {
    frame
        .freqs
        .iter()
        .map(|&f| match spectrum {
            Spectrum::Dryden => psd_per_hz(params, axis, f, v_mps),
            Spectrum::VonKarman => von_karman::psd_per_hz(params, axis, f, v_mps),
        })
        .collect()
}

/// The largest |ln(filter/exact)| of a realised filter's continuous PSD `filter_psd`
/// against the `exact` one over the drawn bins (DC and Nyquist left out); NaN when there
/// is no bin to measure it on (never a perfect 0).
pub fn fit_max_abs_log(frame: &Frame, filter_psd: impl Fn(f64) -> f64, exact: &[f64]) -> f64 {
    let nb = frame.freqs.len().saturating_sub(1);
    (2..nb)
        .map(|j| (filter_psd(frame.freqs[j]) / exact[j]).ln().abs())
        .fold(f64::NAN, f64::max)
}

/// The gust reference of rotational gust `rot` ([`crate::turbulence::rotational`]): the
/// expected Welch estimate of its filter as simulated (driven by the cell's held noise,
/// or by per-step noise at a fixed step), the variance of the process and the expected
/// mean square of the first `startup_n` samples after the warm-up,
/// the standard's continuous Φ beside it, and — von Kármán q, r — the largest
/// |ln(filter/standard)| over the drawn bins (Dryden and p: exact, NaN).
#[allow(clippy::too_many_arguments)]
pub fn rotational_reference(
    frame: &Frame,
    welch: &mut Welch,
    params: &DrydenParams,
    rot: RotAxis,
    v_mps: f64,
    theory: RotTheory,
    spectrum: Spectrum,
    startup_n: usize,
) -> Result<(GustReference, f64, f64)> {
    let b = crate::model::params::B_M;
    let ss = rotational::state_space(params, spectrum, rot, v_mps, b);
    let mut continuous: Vec<f64> = frame
        .freqs
        .iter()
        .map(|&f| rotational::psd_per_hz(params, spectrum, rot, f, v_mps, b))
        .collect();
    let exact_filter = spectrum.is_dryden() || rot == RotAxis::P;
    let fit_max_abs_log = if exact_filter {
        f64::NAN
    } else {
        fit_max_abs_log(frame, |f_hz| ss.psd_per_hz(f_hz), &continuous)
    };
    let (r, expected, variance, startup) = match theory {
        RotTheory::Held {
            applies,
            noise_dt_s,
        } => {
            let count = frame.cfg.nperseg.max(frame.n_samples) * applies.mstep;
            let r_fine = ss.sampled_autocovariance(noise_dt_s, applies.model, count);
            let r: Vec<f64> = r_fine.iter().step_by(applies.mstep).copied().collect();
            let expected = welch.expected(&r, frame.fs_hz)?;
            let (variance, startup) = (ss.variance(), r[0]);
            (r, expected, variance, startup)
        }
        RotTheory::PerStepFixed {
            h_s,
            mstep,
            scaled,
            stationary,
        } => {
            let ps = PerStepProcess::from_state_space(&ss, h_s, mstep, scaled, stationary);
            let expected = ps.expected_welch(welch, frame.fs_hz, frame.skip, frame.n_samples);
            let r = ps.stationary_autocovariance(frame.cfg.nperseg.max(frame.n_samples));
            // Φ(f) at the process's intensity s²·h (the continuous law it approaches).
            let intensity = h_s * sample_variance(scaled, h_s);
            continuous.iter_mut().for_each(|x| *x *= intensity);
            let variance = ps.expected_mean_square(frame.skip, frame.n_samples);
            let startup = ps.expected_mean_square(frame.skip, startup_n.max(1));
            (r, expected, variance, startup)
        }
    };
    let gr = GustReference {
        r,
        expected,
        continuous,
        v_mps,
        fit_max_abs_log,
    };
    Ok((gr, variance, startup))
}

/// The process a rotational gust's reference is made for ([`rotational_reference`]).
#[derive(Debug, Clone, Copy)]
pub enum RotTheory {
    /// Held noise (the filters driven by noise held over `noise_dt_s`).
    Held {
        /// How the band-limited theory applies.
        applies: Applies,
        /// Noise sample time \[s\].
        noise_dt_s: f64,
    },
    /// Per-step noise at a fixed step ([`PerStepProcess`]).
    PerStepFixed {
        /// Step \[s\].
        h_s: f64,
        /// Steps per output interval.
        mstep: usize,
        /// `per-step-scaled` rather than `per-step`.
        scaled: bool,
        /// From the per-step process's stationary state (else from zero).
        stationary: bool,
    },
}

/// The fixed state of `cell` whose channel `channel` is, if it is one.
pub fn fixed_state_of(cell: &Cell, channel: &str) -> Option<&'static str> {
    (0..12)
        .find(|&i| crate::model::STATE_NAMES[i] == channel && cell.fix_states.contains(i))
        .map(|i| crate::fixed::SHORT_STATE_NAMES[i])
}

/// The linear response model of `cell` and the expected Welch estimate of each of its
/// response `channels` (the runs as made: ZOH noise, trim start, the filters' start,
/// the cell's fixed states held at trim; their own channels are left out).
pub fn response_reference(
    frame: &Frame,
    welch: &mut Welch,
    cell: &Cell,
    trim_point: &TrimPoint,
    params: &DrydenParams,
    applies: Applies,
    channels: &[&str],
) -> Result<(ResponseModel, BTreeMap<String, Vec<f64>>)> {
    let t = cell
        .run
        .turbulence
        .as_ref()
        .expect("response theory implies turbulence");
    debug_assert!(!t.filter.is_sampled());
    let m = crate::model::Beaver {
        betadot_mode: cell.run.betadot_mode,
    };
    let lin = crate::linearize::linearize(&m, &trim_point.x.to_vector(), &trim_point.u.to_vector());
    let rm = ResponseModel::for_spectrum(
        t.spectrum,
        &lin,
        params,
        cell.speed_mps,
        cell.fix_states,
        cell.rotational,
        t.noise_dt_s,
    );
    // A fixed state's channel is constant: it has no spectrum to judge.
    let chans: Vec<&str> = channels
        .iter()
        .copied()
        .filter(|c| is_response_channel(c) && fixed_state_of(cell, c).is_none())
        .collect();
    let e = rm
        .expected_welch(
            &chans,
            t.noise_dt_s,
            applies.mstep,
            frame.skip,
            frame.n_samples,
            t.start == FilterStart::Stationary,
            welch,
        )
        .ok_or_else(|| Error::Content {
            path: None,
            what: "response theory: no Welch segment".into(),
        })?;
    let expected = chans.into_iter().map(String::from).zip(e).collect();
    Ok((rm, expected))
}
