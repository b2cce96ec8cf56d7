//! Linear prediction of the aircraft's response to turbulence (Dryden or von Kármán).
//!
//! The aircraft part is the 8-state reduction [V α β p q r θ φ] of the linear model of
//! [`mod@crate::linearize`] (ψ, xe, ye do not feed back; H is dropped with the slow
//! density mode, +2.4e-4 1/s at CR4520, which makes the full 12-state A unstable). It is
//! driven by the gust velocities and their rates through the model's wind input columns
//! (B's u_w … ẇ_w columns; in the FDC equations V, α, β are air-relative, so only the
//! rates u̇_w, v̇_w, ẇ_w act on them). The turbulence filters of the cell's spectrum
//! (constant coefficients at the trim airspeed) complete the system
//!
//! ```text
//! ż = F z + G n,   z = [δx₈; filter states; p_g q_g r_g],   y = H z
//! ```
//!
//! with n = [n_u n_v n_w n_p] the filters' unit white noise:
//! - Dryden ([`ResponseModel::new`]): z = [δx₈; x_u; x_v1; x_v2; x_w1; x_w2; p_g q_g r_g],
//!   16 states;
//! - von Kármán ([`ResponseModel::von_karman`]): the modal filters of
//!   [`crate::turbulence::von_karman::ModalFilter`], z = [δx₈; ξ_u (5); ξ_v (6); ξ_w (6);
//!   p_g q_g r_g], 28 states. Their gust g = Σ c_i ξ_i has the rate
//!   ġ = −Σ c_i ω_i ξ_i + (Σ c_i ω_i) n: the noise reaches the aircraft directly through
//!   the wind-rate columns and the q_g, r_g lags (a Dryden filter's rate has the same
//!   feed-through, b1 n).
//!
//! With rotational gusts ([`crate::turbulence::rotational`]) the last three states are
//! [p_g q_g r_g] (the p filter driven by the fourth noise n_p; the q, r lags by the w,
//! v filters' rates), acting on the aircraft through the linearisation's rotational
//! columns (B_rot, and D_rot on nz); without them these states are decoupled (−1 on the
//! diagonal, no input, zero from a zero start), so a model without rotational gusts has
//! the numbers of its other states alone.
//!
//! The size is fixed per spectrum ([`Augmented`]`<16, 20>` and `<28, 32>`, one variant
//! of [`ResponseModel`] each) rather than dynamic: the Dryden model's arithmetic stays
//! exactly that of the 16-state model before von Kármán had a theory (nalgebra
//! multiplies dynamic matrices with another kernel, whose rounding differs — `analyze`'s
//! Dryden output stays byte-identical), and statically sized products are the faster
//! ones in [`ResponseModel::expected_welch`]'s loop.
//!
//! Two predictions are offered:
//! - [`ResponseModel::continuous_psd`]: |G(jω)|²·Φ, the one-sided PSD of the continuous
//!   stationary response (`2·|H (jωI − F)⁻¹ G|²` per axis, summed over the independent
//!   axes);
//! - [`ResponseModel::expected_welch`]: the expected Welch estimate of a run exactly as
//!   the engine makes it — noise held over noise_dt (exact ZOH discretisation; exact for
//!   the von Kármán filters too, which the engine evaluates in closed form under held
//!   noise), the aircraft starting at trim (δx = 0) with the filters started stationary
//!   (the covariance the engine draws from: continuous for Dryden, at the sample instants
//!   of the held-noise process for von Kármán) or at zero, the warm-up skipped, sampled
//!   at the output rate, windowed and averaged over the run's segments. The response of
//!   a 20 s run is far from stationary (the phugoid's time constant is ~55 s at CR4520),
//!   so this is the prediction the Monte-Carlo PSD is compared with.

mod augmented;
mod build;

pub use augmented::Augmented;

use crate::fixed::FixedStates;
use crate::linearize::LinearModel;
use crate::model::state::ix;
use crate::turbulence::{DrydenParams, Spectrum};
use crate::welch::Welch;
use augmented::row;
use nalgebra::Complex;

/// Size of the Dryden augmented state (8 + 5 filter states + the three rotational gusts).
pub const NA: usize = 16;
/// Size of the von Kármán augmented state (8 + 5 + 6 + 6 modal states + 3 rotational).
pub const NA_VK: usize = 28;
/// Noise inputs: n_u, n_v, n_w and the p_g filter's n_p.
pub const NN: usize = 4;
/// First rotational state of the Dryden model.
const ROT: usize = 13;
/// First rotational state of the von Kármán model.
const ROT_VK: usize = 25;

/// The aircraft states kept, in order.
pub const RESPONSE_STATES: [usize; 8] = [
    ix::V,
    ix::ALPHA,
    ix::BETA,
    ix::P,
    ix::Q,
    ix::R,
    ix::THETA,
    ix::PHI,
];

/// Channels the linear model predicts: the gusts (as a check of the machinery) and the
/// aircraft response.
pub const THEORY_CHANNELS: [&str; 12] = [
    "ug_mps",
    "vg_mps",
    "wg_mps",
    "V_mps",
    "alpha_rad",
    "beta_rad",
    "p_radps",
    "q_radps",
    "r_radps",
    "theta_rad",
    "phi_rad",
    "nz_g",
];

/// Is `ch` an aircraft-response channel (not a gust)?
pub fn is_response_channel(ch: &str) -> bool {
    THEORY_CHANNELS[3..].contains(&ch)
}

/// Aircraft + turbulence filters, linear, as ż = F z + G n, y = H z (module docs).
#[derive(Debug, Clone)]
pub enum ResponseModel {
    /// With the Dryden filters (16 states).
    Dryden(Box<Augmented<NA, { NA + NN }>>),
    /// With the von Kármán modal filters (28 states).
    VonKarman(Box<Augmented<NA_VK, { NA_VK + NN }>>),
}

/// `$body` with `$m` bound to the model's [`Augmented`] system, whichever its size.
macro_rules! each {
    ($self:expr, $m:ident => $body:expr) => {
        match $self {
            ResponseModel::Dryden($m) => $body,
            ResponseModel::VonKarman($m) => $body,
        }
    };
}

impl ResponseModel {
    /// Build from the linear model `lin` (about the trim) and the Dryden turbulence
    /// `params` at airspeed `v_mps`, with the states in `fixed` held at their trim values.
    ///
    /// A fixed state's row becomes δẋᵢ = −δxᵢ rather than 0 (its couplings and its
    /// noise input removed): from δxᵢ(0) = 0 with no input it stays exactly zero — the
    /// run's held state (docs/linear.md) — without adding a zero eigenvalue to F (its
    /// −1 is that of no mode), so [`ResponseModel::continuous_psd`] stays defined at
    /// ω = 0 unless the held states leave a neutral mode of their own (θ with q held).
    pub fn new(lin: &LinearModel, params: &DrydenParams, v_mps: f64, fixed: FixedStates) -> Self {
        Self::dryden(lin, params, v_mps, fixed, false)
    }

    /// [`ResponseModel::new`] with the rotational gusts of MIL-F-8785C acting (module
    /// docs): their filters as the engine runs them, at `v_mps` with the Beaver's span.
    pub fn with_rotational_gusts(
        lin: &LinearModel,
        params: &DrydenParams,
        v_mps: f64,
        fixed: FixedStates,
    ) -> Self {
        Self::dryden(lin, params, v_mps, fixed, true)
    }

    fn dryden(
        lin: &LinearModel,
        params: &DrydenParams,
        v_mps: f64,
        fixed: FixedStates,
        rotational: bool,
    ) -> Self {
        let mut m = Augmented::zeros();
        let gr = build::dryden_filters(&mut m, params, v_mps);
        build::couple(&mut m, &gr, ROT, lin, params, v_mps, fixed, rotational);
        build::dryden_start(&mut m, params, v_mps, ROT, rotational);
        ResponseModel::Dryden(Box::new(m))
    }

    /// The model of a von Kármán cell ([`ResponseModel::new`]'s arguments; the held
    /// states alike): the modal filters at `v_mps`, with the rotational gusts when
    /// `rotational`, started from the stationary state of the filters driven by noise
    /// held over `noise_dt_s` (as the engine draws it).
    pub fn von_karman(
        lin: &LinearModel,
        params: &DrydenParams,
        v_mps: f64,
        fixed: FixedStates,
        rotational: bool,
        noise_dt_s: f64,
    ) -> Self {
        let mut m = Augmented::zeros();
        let gr = build::von_karman_filters(&mut m, params, v_mps);
        build::couple(&mut m, &gr, ROT_VK, lin, params, v_mps, fixed, rotational);
        build::von_karman_start(&mut m, params, v_mps, noise_dt_s, ROT_VK, rotational);
        ResponseModel::VonKarman(Box::new(m))
    }

    /// The model of a cell of `spectrum` ([`ResponseModel::new`],
    /// [`ResponseModel::with_rotational_gusts`] or [`ResponseModel::von_karman`]).
    pub fn for_spectrum(
        spectrum: Spectrum,
        lin: &LinearModel,
        params: &DrydenParams,
        v_mps: f64,
        fixed: FixedStates,
        rotational: bool,
        noise_dt_s: f64,
    ) -> Self {
        match spectrum {
            Spectrum::Dryden => Self::dryden(lin, params, v_mps, fixed, rotational),
            Spectrum::VonKarman => {
                Self::von_karman(lin, params, v_mps, fixed, rotational, noise_dt_s)
            }
        }
    }

    /// Number of states of the augmented system.
    pub fn states(&self) -> usize {
        each!(self, m => m.f.nrows())
    }

    /// One-sided PSD [unit²/Hz] of the stationary continuous response of `channel` at
    /// `f_hz`: 2·Σ_axes |h (jωI − F)⁻¹ g_axis|² (unit white noise, R_n(τ) = δ(τ)).
    pub fn continuous_psd(&self, channel: &str, f_hz: f64) -> Option<f64> {
        let r = row(channel)?;
        each!(self, m => m.continuous_psd(r, f_hz))
    }

    /// Does the turbulence reach `channel` at all? A path in the structure of F from a
    /// state the noise drives (G ≠ 0) to one the channel's output row reads (H ≠ 0),
    /// along entries that are exactly non-zero. Fixed states can cut every path (θ with
    /// q fixed at a wings-level trim, where θ̇ = q cos φ − r sin φ): the channel is then
    /// a constant, its theory zero, and it has no spectrum to judge.
    pub fn reaches(&self, channel: &str) -> Option<bool> {
        let r = row(channel)?;
        Some(each!(self, m => m.reaches(r)))
    }

    /// Eigenvalues of F (the 8 aircraft modes, the filter poles, the rotational lags).
    pub fn eigenvalues(&self) -> Vec<Complex<f64>> {
        each!(self, m => m.f.complex_eigenvalues().iter().copied().collect())
    }

    /// Expected Welch estimate of each channel in `channels` for a run recorded at
    /// `mstep × noise_dt_s` (the output interval), noise held over `noise_dt_s`, the
    /// first `skip` samples dropped, `n_samples` samples analysed with `welch`
    /// (segment layout of its configuration). Filters start stationary when
    /// `stationary_start`, else at zero; the aircraft starts at trim.
    #[allow(clippy::too_many_arguments)]
    pub fn expected_welch(
        &self,
        channels: &[&str],
        noise_dt_s: f64,
        mstep: usize,
        skip: usize,
        n_samples: usize,
        stationary_start: bool,
        welch: &mut Welch,
    ) -> Option<Vec<Vec<f64>>> {
        let rows: Vec<usize> = channels.iter().map(|c| row(c)).collect::<Option<_>>()?;
        each!(self, m => m.expected_welch(
            &rows,
            noise_dt_s,
            mstep,
            skip,
            n_samples,
            stationary_start,
            welch
        ))
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_von_karman;
