//! Linear prediction of the aircraft's response to Dryden turbulence.
//!
//! The aircraft part is the 8-state reduction [V α β p q r θ φ] of the linear model of
//! [`crate::linearize`] (ψ, xe, ye do not feed back; H is dropped with the slow
//! density mode, +2.4e-4 1/s at CR4520, which makes the full 12-state A unstable). It is
//! driven by the gust velocities and their rates through the model's wind input columns
//! (B's u_w … ẇ_w columns; in the FDC equations V, α, β are air-relative, so only the
//! rates u̇_w, v̇_w, ẇ_w act on them). The Dryden filters of the same axes (constant
//! coefficients at the trim airspeed) complete a 13-state system
//!
//! ```text
//! ż = F z + G n,   z = [δx₈; x_u; x_v1; x_v2; x_w1; x_w2],   y = H z
//! ```
//!
//! with n the filters' unit white noise. With rotational gusts
//! ([`crate::turbulence::rotational`], [`ResponseModel::with_rotational_gusts`]) three more
//! states follow, z[13..16] = [p_g q_g r_g] (the p filter driven by a fourth noise n_p;
//! the q, r lags by the w, v filters' rates), acting on the aircraft through the
//! linearisation's rotational columns (B_rot, and D_rot on nz); without them these
//! states are decoupled (−1 on the diagonal, no input, zero from a zero start), so the
//! Dryden model's numbers are those of the 13 states alone. Two predictions are offered:
//! - [`ResponseModel::continuous_psd`]: |G(jω)|²·Φ, the one-sided PSD of the continuous
//!   stationary response (`2·|H (jωI − F)⁻¹ G|²` per axis, summed over the independent
//!   axes);
//! - [`ResponseModel::expected_welch`]: the expected Welch estimate of a run exactly as
//!   the engine makes it — noise held over noise_dt (exact ZOH discretisation), the
//!   aircraft starting at trim (δx = 0) with the filters started stationary or at zero,
//!   the warm-up skipped, sampled at the output rate, windowed and averaged over the
//!   run's segments. The response of a 20 s run is far from stationary (the phugoid's
//!   time constant is ~55 s at CR4520), so this is the prediction the Monte-Carlo PSD is
//!   compared with.

use super::Welch;
use crate::fixed::FixedStates;
use crate::linearize::LinearModel;
use crate::model::state::{iu, ix};
use crate::turbulence::dryden::{coeffs_u, coeffs_vw, stationary_u, stationary_vw};
use crate::turbulence::rotational::{self, RotAxis, RotCoeffs};
use crate::turbulence::{DrydenParams, Spectrum};
use nalgebra::{Complex, SMatrix, SVector};

/// Size of the augmented state (13 + the three rotational gusts).
pub const NA: usize = 16;
/// Noise inputs: n_u, n_v, n_w and the p_g filter's n_p.
pub const NN: usize = 4;
/// First rotational state.
const ROT: usize = 13;
type MatA = SMatrix<f64, NA, NA>;
type VecA = SVector<f64, NA>;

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

/// Aircraft + Dryden filters, linear, as ż = F z + G n, y = H z.
#[derive(Debug, Clone)]
pub struct ResponseModel {
    /// System matrix.
    pub f: MatA,
    /// Noise input matrix (columns: n_u, n_v, n_w, n_p).
    pub g: SMatrix<f64, NA, NN>,
    /// Output rows, one per entry of [`THEORY_CHANNELS`].
    pub h: SMatrix<f64, 12, NA>,
    /// Stationary covariance of the filter states (continuous; the engine draws its
    /// initial filter states from it).
    pub p_filter: MatA,
}

impl ResponseModel {
    /// Build from the linear model `lin` (about the trim) and the turbulence `params`
    /// at airspeed `v_mps`, with the states in `fixed` held at their trim values.
    ///
    /// A fixed state's row becomes δẋᵢ = −δxᵢ rather than 0 (its couplings and its
    /// noise input removed): from δxᵢ(0) = 0 with no input it stays exactly zero — the
    /// run's held state (docs/linear.md) — without adding a zero eigenvalue to F (its
    /// −1 is that of no mode), so [`ResponseModel::continuous_psd`] stays defined at
    /// ω = 0 unless the held states leave a neutral mode of their own (θ with q held).
    pub fn new(lin: &LinearModel, params: &DrydenParams, v_mps: f64, fixed: FixedStates) -> Self {
        Self::build(lin, params, v_mps, fixed, false)
    }

    /// [`ResponseModel::new`] with the rotational gusts of MIL-F-8785C acting (module
    /// docs): their filters as the engine runs them, at `v_mps` with the Beaver's span.
    pub fn with_rotational_gusts(
        lin: &LinearModel,
        params: &DrydenParams,
        v_mps: f64,
        fixed: FixedStates,
    ) -> Self {
        Self::build(lin, params, v_mps, fixed, true)
    }

    fn build(
        lin: &LinearModel,
        params: &DrydenParams,
        v_mps: f64,
        fixed: FixedStates,
        rotational: bool,
    ) -> Self {
        let s = params.sigma();
        let l = params.length();
        let cu = coeffs_u(s[0], l[0], v_mps);
        let cv = coeffs_vw(s[1], l[1], v_mps);
        let cw = coeffs_vw(s[2], l[2], v_mps);
        // Gust g = Cg z; gust rate ġ = Kx z + Kn n.
        let mut cg = SMatrix::<f64, 3, NA>::zeros();
        let mut kx = SMatrix::<f64, 3, NA>::zeros();
        let mut kn = SMatrix::<f64, 3, NN>::zeros();
        let mut f = MatA::zeros();
        let mut g = SMatrix::<f64, NA, NN>::zeros();
        // u: ẋ = n − a x, g = b0 x.
        f[(8, 8)] = -cu.a0;
        g[(8, 0)] = 1.0;
        cg[(0, 8)] = cu.b0;
        kx[(0, 8)] = -cu.b0 * cu.a0;
        kn[(0, 0)] = cu.b0;
        // v, w: ẋ1 = x2, ẋ2 = n − a0 x1 − a1 x2, g = b0 x1 + b1 x2.
        for (a, c, i) in [(1usize, cv, 9usize), (2, cw, 11)] {
            f[(i, i + 1)] = 1.0;
            f[(i + 1, i)] = -c.a0;
            f[(i + 1, i + 1)] = -c.a1;
            g[(i + 1, a)] = 1.0;
            cg[(a, i)] = c.b0;
            cg[(a, i + 1)] = c.b1;
            kx[(a, i)] = -c.b1 * c.a0;
            kx[(a, i + 1)] = c.b0 - c.b1 * c.a1;
            kn[(a, a)] = c.b1;
        }
        // Rotational gusts: ṗ = k_p n_p − a_p p, q̇ = a_q(−ẇ_g/V − q), ṙ = a_r(v̇_g/V − r),
        // with ġ = Kx z + Kn n; decoupled (−1, no input) when the cell has none.
        for j in 0..3 {
            f[(ROT + j, ROT + j)] = -1.0;
        }
        if rotational {
            let k = RotCoeffs::new(params, v_mps, crate::model::params::B_M);
            f[(ROT, ROT)] = -k.a_p;
            g[(ROT, 3)] = k.k_p;
            for (row, a, lag, sign) in [(ROT + 1, 2usize, k.a_q, -1.0), (ROT + 2, 1, k.a_r, 1.0)] {
                let c = sign * lag * k.inv_v;
                for j in 0..NA {
                    f[(row, j)] += c * kx[(a, j)];
                }
                for n in 0..NN {
                    g[(row, n)] += c * kn[(a, n)];
                }
                f[(row, row)] = -lag;
            }
        }
        // Aircraft rows.
        for (r, &xi) in RESPONSE_STATES.iter().enumerate() {
            if rotational {
                for j in 0..3 {
                    f[(r, ROT + j)] += lin.b_rot[(xi, j)];
                }
            }
            for (c, &xj) in RESPONSE_STATES.iter().enumerate() {
                f[(r, c)] = lin.a[(xi, xj)];
            }
            for a in 0..3 {
                let bw = lin.b[(xi, iu::UW + a)];
                let bwd = lin.b[(xi, iu::UWDOT + a)];
                for k in 0..NA {
                    f[(r, k)] += bw * cg[(a, k)] + bwd * kx[(a, k)];
                }
                for k in 0..NN {
                    g[(r, k)] += bwd * kn[(a, k)];
                }
            }
        }
        for (r, &xi) in RESPONSE_STATES.iter().enumerate() {
            if fixed.contains(xi) {
                f.set_row(r, &SMatrix::<f64, 1, NA>::zeros());
                f[(r, r)] = -1.0;
                g.set_row(r, &SMatrix::<f64, 1, NN>::zeros());
            }
        }
        let mut h = SMatrix::<f64, 12, NA>::zeros();
        for a in 0..3 {
            h.set_row(a, &cg.row(a));
        }
        for (r, _) in RESPONSE_STATES.iter().enumerate() {
            h[(3 + r, r)] = 1.0;
        }
        let nz = crate::linearize::OUTPUT_NAMES
            .iter()
            .position(|n| *n == "nz_g")
            .expect("nz_g is an output of the linear model");
        for (c, &xj) in RESPONSE_STATES.iter().enumerate() {
            h[(11, c)] = lin.c[(nz, xj)];
        }
        if rotational {
            // The rotational gusts act on the aerodynamic forces directly.
            for j in 0..3 {
                h[(11, ROT + j)] = lin.d_rot[(nz, j)];
            }
        }
        let mut p_filter = MatA::zeros();
        p_filter[(8, 8)] = stationary_u(&cu);
        for (c, i) in [(cv, 9usize), (cw, 11)] {
            let p = stationary_vw(&c);
            p_filter[(i, i)] = p[0];
            p_filter[(i + 1, i + 1)] = p[1];
        }
        if rotational {
            // The engine's stationary start: the joint covariance of each augmented
            // filter (the translational block is the filter's own, as above).
            let b = crate::model::params::B_M;
            for (rot, axis_states) in [
                (RotAxis::P, None),
                (RotAxis::Q, Some(11usize)),
                (RotAxis::R, Some(9usize)),
            ] {
                let pc = rotational::state_space(params, Spectrum::Dryden, rot, v_mps, b)
                    .stationary_continuous();
                let me = ROT + rot.index();
                let m = pc.nrows() - 1;
                p_filter[(me, me)] = pc[(m, m)];
                if let Some(i) = axis_states {
                    for j in 0..m {
                        p_filter[(me, i + j)] = pc[(m, j)];
                        p_filter[(i + j, me)] = pc[(j, m)];
                    }
                }
            }
        }
        ResponseModel { f, g, h, p_filter }
    }

    /// Row of H for a channel of [`THEORY_CHANNELS`].
    fn row(ch: &str) -> Option<usize> {
        THEORY_CHANNELS.iter().position(|c| *c == ch)
    }

    /// One-sided PSD [unit²/Hz] of the stationary continuous response of `channel` at
    /// `f_hz`: 2·Σ_axes |h (jωI − F)⁻¹ g_axis|² (unit white noise, R_n(τ) = δ(τ)).
    pub fn continuous_psd(&self, channel: &str, f_hz: f64) -> Option<f64> {
        let row = Self::row(channel)?;
        let w = 2.0 * std::f64::consts::PI * f_hz;
        let m: SMatrix<Complex<f64>, NA, NA> = SMatrix::<Complex<f64>, NA, NA>::from_fn(|i, j| {
            let d = if i == j {
                Complex::new(0.0, w)
            } else {
                Complex::new(0.0, 0.0)
            };
            d - Complex::new(self.f[(i, j)], 0.0)
        });
        let gc = self.g.map(|x| Complex::new(x, 0.0));
        let x = m.lu().solve(&gc)?;
        let hr = self.h.row(row).map(|x| Complex::new(x, 0.0));
        let y = hr * x;
        Some(2.0 * y.iter().map(|c| c.norm_sqr()).sum::<f64>())
    }

    /// Does the turbulence reach `channel` at all? A path in the structure of F from a
    /// state the noise drives (G ≠ 0) to one the channel's output row reads (H ≠ 0),
    /// along entries that are exactly non-zero. Fixed states can cut every path (θ with
    /// q fixed at a wings-level trim, where θ̇ = q cos φ − r sin φ): the channel is then
    /// a constant, its theory zero, and it has no spectrum to judge.
    pub fn reaches(&self, channel: &str) -> Option<bool> {
        let row = Self::row(channel)?;
        let mut on: Vec<bool> = (0..NA)
            .map(|i| (0..NN).any(|k| self.g[(i, k)] != 0.0))
            .collect();
        loop {
            let next: Vec<bool> = (0..NA)
                .map(|i| on[i] || (0..NA).any(|j| on[j] && i != j && self.f[(i, j)] != 0.0))
                .collect();
            if next == on {
                break;
            }
            on = next;
        }
        Some((0..NA).any(|j| on[j] && self.h[(row, j)] != 0.0))
    }

    /// Eigenvalues of F (the 8 aircraft modes and the 5 filter poles).
    pub fn eigenvalues(&self) -> Vec<Complex<f64>> {
        self.f.complex_eigenvalues().iter().copied().collect()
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
        let rows: Vec<usize> = channels
            .iter()
            .map(|c| Self::row(c))
            .collect::<Option<_>>()?;
        let cfg = *welch.config();
        let l = cfg.nperseg;
        let step = l - cfg.noverlap;
        let k = cfg.segments(n_samples);
        if k == 0 || mstep == 0 {
            return None;
        }
        let (phi, q) = self.zoh(noise_dt_s);
        let mut phi_out = MatA::identity();
        for _ in 0..mstep {
            phi_out = phi * phi_out;
        }
        // m[c][d] = h_c Φ_out^d (row vectors), d < L.
        let hs: Vec<SMatrix<f64, 1, NA>> = rows.iter().map(|&r| self.h.row(r).into()).collect();
        let mut m: Vec<Vec<SMatrix<f64, 1, NA>>> = vec![Vec::with_capacity(l); rows.len()];
        for (c, h) in hs.iter().enumerate() {
            let mut v = *h;
            for _ in 0..l {
                m[c].push(v);
                v *= phi_out;
            }
        }
        let mut p = if stationary_start {
            self.p_filter
        } else {
            MatA::zeros()
        };
        let advance = |p: &mut MatA| {
            for _ in 0..mstep {
                *p = phi * *p * phi.transpose() + q;
            }
        };
        for _ in 0..skip {
            advance(&mut p);
        }
        let w = welch.window().to_vec();
        // Lag sums per segment and channel.
        let mut sums = vec![vec![vec![0.0; l]; k]; rows.len()];
        for i in 0..n_samples {
            // Segments containing sample i: s·step ≤ i < s·step + L.
            let s_hi = (i / step).min(k - 1);
            let s_lo = (i + 1).saturating_sub(l).div_ceil(step);
            for (c, h) in hs.iter().enumerate() {
                let ph: VecA = p * h.transpose();
                for s in s_lo..=s_hi {
                    let s0 = s * step;
                    if i < s0 || i >= s0 + l {
                        continue;
                    }
                    let n = i - s0;
                    let acc = &mut sums[c][s];
                    for d in 0..l - n {
                        let r = (m[c][d] * ph)[(0, 0)];
                        acc[d] += w[n] * w[n + d] * r;
                    }
                }
            }
            advance(&mut p);
        }
        let nb = l / 2 + 1;
        let fs = 1.0 / (mstep as f64 * noise_dt_s);
        Some(
            sums.iter()
                .map(|per_seg| {
                    let mut e = vec![0.0; nb];
                    for lag in per_seg {
                        for (ej, v) in e.iter_mut().zip(welch.expected_from_lag_sums(lag, fs)) {
                            *ej += v / k as f64;
                        }
                    }
                    e
                })
                .collect(),
        )
    }

    /// Exact ZOH discretisation over `h`: z_{k+1} = Φ z_k + Γ n_k with n_k held, each
    /// component of variance 1/h (the engine's held noise); returns (Φ, Q = ΓΓᵀ/h).
    fn zoh(&self, h: f64) -> (MatA, MatA) {
        let mut big = SMatrix::<f64, 20, 20>::zeros();
        big.fixed_view_mut::<NA, NA>(0, 0).copy_from(&(self.f * h));
        big.fixed_view_mut::<NA, NN>(0, NA).copy_from(&(self.g * h));
        let e = big.exp();
        let phi: MatA = e.fixed_view::<NA, NA>(0, 0).into_owned();
        let gam: SMatrix<f64, NA, NN> = e.fixed_view::<NA, NN>(0, NA).into_owned();
        (phi, gam * gam.transpose() / h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Beaver;
    use crate::stats::WelchConfig;
    use crate::trim::{trim, TrimSpec};
    use crate::turbulence::spectra::{psd_per_hz, sampled_autocovariance, SampledModel};
    use crate::turbulence::Axis;

    fn model() -> (ResponseModel, f64) {
        let b = Beaver::default();
        let t = trim(&b, &TrimSpec::default()).unwrap();
        let (x, u) = (t.x.to_vector(), t.u.to_vector());
        let lin = crate::linearize::linearize(&b, &x, &u);
        (
            ResponseModel::new(&lin, &DrydenParams::OLOOP2, x[ix::V], FixedStates::NONE),
            x[ix::V],
        )
    }

    /// The gust rows of the augmented model reproduce the Dryden spectra (continuous)
    /// and the stationary expected Welch estimate of the ZOH-sampled filters.
    #[test]
    fn gust_rows_reproduce_the_dryden_theory() {
        let (m, v) = model();
        for (a, ch) in crate::sim::GUST_CHANNELS.iter().enumerate() {
            for f in [0.01, 0.1, 1.0, 5.0] {
                let got = m.continuous_psd(ch, f).unwrap();
                let want = psd_per_hz(&DrydenParams::OLOOP2, Axis::ALL[a], f, v);
                assert!(
                    (got / want - 1.0).abs() < 1e-10,
                    "{ch} {f}: {got} vs {want}"
                );
            }
        }
        let cfg = WelchConfig::half_overlap(128);
        let mut w = Welch::new(cfg).unwrap();
        let (dt, mstep, n) = (0.01, 2, 640);
        let e = m
            .expected_welch(&["ug_mps", "wg_mps"], dt, mstep, 0, n, true, &mut w)
            .unwrap();
        for (c, a) in [(0usize, Axis::U), (1, Axis::W)] {
            let r: Vec<f64> = sampled_autocovariance(
                &DrydenParams::OLOOP2,
                a,
                v,
                dt,
                SampledModel::Zoh,
                128 * mstep,
            )
            .into_iter()
            .step_by(mstep)
            .collect();
            let want = w.expected(&r, 1.0 / (dt * mstep as f64)).unwrap();
            // The engine starts the filters from the continuous P∞, the ZOH process's
            // own stationary covariance differs by O((h/τ)²) ≈ 1e-5.
            for (j, (g, wv)) in e[c].iter().zip(&want).enumerate() {
                assert!((g / wv - 1.0).abs() < 1e-4, "{a:?} bin {j}: {g} vs {wv}");
            }
        }
    }

    /// theory_val: the rotational rows of the augmented model are the filters of
    /// `turbulence::rotational` (themselves tied to MIL-F-8785C's Φp, Φq, Φr): the
    /// continuous PSD of each rotational state equals the standard's spectrum to 1e-9,
    /// and the filter block of `p_filter` (with the rotational states' cross terms) is
    /// the stationary covariance, F P + P Fᵀ + G Gᵀ = 0 there. Without rotational gusts
    /// those states are decoupled and undriven. Defects tried: the q lag's sign of ẇ/V
    /// flipped (no PSD change — the covariance cross terms then fail), kn left out of the
    /// lag rows (the PSDs fail).
    #[test]
    fn theory_val_rotational_rows_are_their_filters() {
        use crate::turbulence::rotational::{psd_per_hz, RotAxis};
        let b = Beaver::default();
        let t = trim(&b, &TrimSpec::default()).unwrap();
        let (x, u) = (t.x.to_vector(), t.u.to_vector());
        let lin = crate::linearize::linearize(&b, &x, &u);
        let p = DrydenParams::OLOOP2;
        let v = x[ix::V];
        let m = ResponseModel::with_rotational_gusts(&lin, &p, v, FixedStates::NONE);
        let state_psd = |k: usize, f: f64| {
            let w = 2.0 * std::f64::consts::PI * f;
            let a = SMatrix::<Complex<f64>, NA, NA>::from_fn(|i, j| {
                let d = if i == j {
                    Complex::new(0.0, w)
                } else {
                    Complex::new(0.0, 0.0)
                };
                d - Complex::new(m.f[(i, j)], 0.0)
            });
            let x = a.lu().solve(&m.g.map(|x| Complex::new(x, 0.0))).unwrap();
            2.0 * (0..NN).map(|n| x[(k, n)].norm_sqr()).sum::<f64>()
        };
        for rot in RotAxis::ALL {
            for f in [0.02, 0.2, 1.0, 5.0] {
                let got = state_psd(ROT + rot.index(), f);
                let want = psd_per_hz(&p, Spectrum::Dryden, rot, f, v, crate::model::params::B_M);
                assert!((got / want - 1.0).abs() < 1e-9, "{rot:?} {f}: {got} {want}");
            }
        }
        let res = m.f * m.p_filter + m.p_filter * m.f.transpose() + m.g * m.g.transpose();
        let scale = m.p_filter.amax();
        for i in 8..NA {
            for j in 8..NA {
                assert!(
                    res[(i, j)].abs() < 1e-9 * scale.max(1.0),
                    "({i}, {j}): {}",
                    res[(i, j)]
                );
            }
        }
        assert!(
            m.p_filter[(ROT + 1, 11)] != 0.0,
            "q_g correlates with the w filter"
        );
        let plain = ResponseModel::new(&lin, &p, v, FixedStates::NONE);
        for j in 0..3 {
            assert!((0..NN).all(|n| plain.g[(ROT + j, n)] == 0.0));
            assert!((0..NA).all(|k| k == ROT + j || plain.f[(ROT + j, k)] == 0.0));
            assert!((0..8).all(|r| plain.f[(r, ROT + j)] == 0.0));
        }
    }

    /// The response channel names are the model's state names of RESPONSE_STATES (the
    /// rows of H follow that order), then nz.
    #[test]
    fn channel_names_follow_the_kept_states() {
        for (k, &xi) in RESPONSE_STATES.iter().enumerate() {
            assert_eq!(THEORY_CHANNELS[3 + k], crate::model::STATE_NAMES[xi]);
        }
        assert_eq!(THEORY_CHANNELS[11], "nz_g");
    }

    /// Fixed states are held: their rows carry only −1 on the diagonal (no coupling, no
    /// noise), every channel is reached without fixed states, and q fixed at a
    /// wings-level trim cuts θ off (θ̇ = q cos φ − r sin φ) but not α; the continuous
    /// PSD of the fixed channel is zero.
    #[test]
    fn fixed_states_are_held_and_cut_channels_off() {
        let b = Beaver::default();
        let t = trim(&b, &TrimSpec::default()).unwrap();
        let (x, u) = (t.x.to_vector(), t.u.to_vector());
        let lin = crate::linearize::linearize(&b, &x, &u);
        let free = ResponseModel::new(&lin, &DrydenParams::OLOOP2, x[ix::V], FixedStates::NONE);
        assert!(THEORY_CHANNELS
            .iter()
            .all(|c| free.reaches(c) == Some(true)));
        let q = FixedStates::from_indices(&[ix::Q]);
        let m = ResponseModel::new(&lin, &DrydenParams::OLOOP2, x[ix::V], q);
        let r = RESPONSE_STATES.iter().position(|&s| s == ix::Q).unwrap();
        assert_eq!(m.f[(r, r)], -1.0);
        assert!((0..NA).all(|j| j == r || m.f[(r, j)] == 0.0));
        assert!((0..3).all(|k| m.g[(r, k)] == 0.0));
        assert_eq!(m.reaches("theta_rad"), Some(false));
        assert_eq!(m.reaches("alpha_rad"), Some(true));
        for f in [0.01, 0.3] {
            assert_eq!(m.continuous_psd("q_radps", f), Some(0.0));
            assert!(m.continuous_psd("alpha_rad", f).unwrap() > 0.0);
        }
    }

    /// The 8-state reduction keeps the aircraft's stable modes; the filters add their
    /// poles −V/L (u, once) and −V/L (v, w, double).
    #[test]
    fn augmented_model_is_stable() {
        let (m, v) = model();
        let ev = m.eigenvalues();
        assert_eq!(ev.len(), NA);
        assert!(ev.iter().all(|l| l.re < 0.0), "{ev:?}");
        let pole = -v / 150.0;
        let n_filter = ev.iter().filter(|l| (l.re - pole).abs() < 1e-5).count();
        assert_eq!(n_filter, 5, "{ev:?}");
    }
}
