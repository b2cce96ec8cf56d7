//! The augmented linear system ż = F z + G n, y = H z of a response model, generic in
//! its size: the frequency response, the reachability of a channel, and the expected
//! Welch estimate of a run as the engine makes it (module [`super`]).

use super::{NN, THEORY_CHANNELS};
use crate::welch::Welch;
use nalgebra::{Complex, Const, DimMin, SMatrix, SVector};

/// Aircraft + turbulence filters of `N` states in all, linear: ż = F z + G n, y = H z.
/// `M` is N + [`NN`] (the size of the ZOH discretisation's block matrix; a separate
/// parameter because stable Rust cannot write N + 4 in a type).
#[derive(Debug, Clone)]
pub struct Augmented<const N: usize, const M: usize> {
    /// System matrix.
    pub f: SMatrix<f64, N, N>,
    /// Noise input matrix (columns: n_u, n_v, n_w, n_p).
    pub g: SMatrix<f64, N, NN>,
    /// Output rows, one per entry of [`THEORY_CHANNELS`].
    pub h: SMatrix<f64, 12, N>,
    /// Covariance of the state at t = 0 when the filters start stationary, as the
    /// engine draws it (the aircraft rows and columns zero: it starts at trim).
    pub p_start: SMatrix<f64, N, N>,
}

/// Row of H for a channel of [`THEORY_CHANNELS`].
pub(super) fn row(ch: &str) -> Option<usize> {
    THEORY_CHANNELS.iter().position(|c| *c == ch)
}

impl<const N: usize, const M: usize> Augmented<N, M>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
    Const<M>: DimMin<Const<M>, Output = Const<M>>,
{
    /// A system with every matrix zero.
    pub(super) fn zeros() -> Self {
        debug_assert_eq!(M, N + NN);
        Augmented {
            f: SMatrix::zeros(),
            g: SMatrix::zeros(),
            h: SMatrix::zeros(),
            p_start: SMatrix::zeros(),
        }
    }

    /// (jωI − F)⁻¹ G at ω = 2π `f_hz`, or none where jω is an eigenvalue of F.
    pub(super) fn frequency_response(&self, f_hz: f64) -> Option<SMatrix<Complex<f64>, N, NN>> {
        let w = 2.0 * std::f64::consts::PI * f_hz;
        let m: SMatrix<Complex<f64>, N, N> = SMatrix::<Complex<f64>, N, N>::from_fn(|i, j| {
            let d = if i == j {
                Complex::new(0.0, w)
            } else {
                Complex::new(0.0, 0.0)
            };
            d - Complex::new(self.f[(i, j)], 0.0)
        });
        let gc = self.g.map(|x| Complex::new(x, 0.0));
        m.lu().solve(&gc)
    }

    /// One-sided PSD of output row `row` at `f_hz` (unit white noise).
    pub(super) fn continuous_psd(&self, row: usize, f_hz: f64) -> Option<f64> {
        let x = self.frequency_response(f_hz)?;
        let hr = self.h.row(row).map(|x| Complex::new(x, 0.0));
        let y = hr * x;
        Some(2.0 * y.iter().map(|c| c.norm_sqr()).sum::<f64>())
    }

    /// Is output row `row` reached from a noise-driven state along exactly non-zero
    /// entries of F ([`super::ResponseModel::reaches`])?
    pub(super) fn reaches(&self, row: usize) -> bool {
        let mut on: Vec<bool> = (0..N)
            .map(|i| (0..NN).any(|k| self.g[(i, k)] != 0.0))
            .collect();
        loop {
            let next: Vec<bool> = (0..N)
                .map(|i| on[i] || (0..N).any(|j| on[j] && i != j && self.f[(i, j)] != 0.0))
                .collect();
            if next == on {
                break;
            }
            on = next;
        }
        (0..N).any(|j| on[j] && self.h[(row, j)] != 0.0)
    }

    /// Expected Welch estimate of output `rows` ([`super::ResponseModel::expected_welch`]).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn expected_welch(
        &self,
        rows: &[usize],
        noise_dt_s: f64,
        mstep: usize,
        skip: usize,
        n_samples: usize,
        stationary_start: bool,
        welch: &mut Welch,
    ) -> Option<Vec<Vec<f64>>> {
        let cfg = *welch.config();
        let l = cfg.nperseg;
        let step = l - cfg.noverlap;
        let k = cfg.segments(n_samples);
        if k == 0 || mstep == 0 {
            return None;
        }
        let (phi, q) = self.zoh(noise_dt_s);
        let mut phi_out = SMatrix::<f64, N, N>::identity();
        for _ in 0..mstep {
            phi_out = phi * phi_out;
        }
        // m[c][d] = h_c Φ_out^d (row vectors), d < L.
        let hs: Vec<SMatrix<f64, 1, N>> = rows.iter().map(|&r| self.h.row(r).into()).collect();
        let mut m: Vec<Vec<SMatrix<f64, 1, N>>> = vec![Vec::with_capacity(l); rows.len()];
        for (c, h) in hs.iter().enumerate() {
            let mut v = *h;
            for _ in 0..l {
                m[c].push(v);
                v *= phi_out;
            }
        }
        let mut p = if stationary_start {
            self.p_start
        } else {
            SMatrix::<f64, N, N>::zeros()
        };
        let advance = |p: &mut SMatrix<f64, N, N>| {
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
                let ph: SVector<f64, N> = p * h.transpose();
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
    pub(super) fn zoh(&self, h: f64) -> (SMatrix<f64, N, N>, SMatrix<f64, N, N>) {
        let mut big = SMatrix::<f64, M, M>::zeros();
        big.fixed_view_mut::<N, N>(0, 0).copy_from(&(self.f * h));
        big.fixed_view_mut::<N, NN>(0, N).copy_from(&(self.g * h));
        let e = big.exp();
        let phi: SMatrix<f64, N, N> = e.fixed_view::<N, N>(0, 0).into_owned();
        let gam: SMatrix<f64, N, NN> = e.fixed_view::<N, NN>(0, N).into_owned();
        (phi, gam * gam.transpose() / h)
    }
}
