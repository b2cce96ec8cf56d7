//! Welch PSD with scipy's conventions and its expected value for a known process: the
//! spectral estimator shared by the per-run statistics (campaign), the theory of the
//! processes as sampled (turbulence, stats::response) and the verdicts (analysis), so it
//! sits below all of them.
//!
//! `welch` reproduces `scipy.signal.welch(x, fs, window="hann", nperseg, noverlap,
//! detrend=False, scaling="density", return_onesided=True)`: periodic Hann window,
//! K = ⌊(N − noverlap)/(nperseg − noverlap)⌋ segments (tail dropped), density scale
//! 1/(fs Σw²), doubled except at DC and (even nperseg) Nyquist, mean over segments.
//! Detrending is off: the processes here have known zero mean and detrending biases
//! the low bins (docs/design/turbulence.md §3).

use crate::error::{Error, Result};
use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use std::sync::Arc;

/// Welch settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WelchConfig {
    /// Segment length.
    pub nperseg: usize,
    /// Overlap between segments (samples).
    pub noverlap: usize,
}

impl WelchConfig {
    /// Hann, 50 % overlap.
    pub fn half_overlap(nperseg: usize) -> Self {
        WelchConfig {
            nperseg,
            noverlap: nperseg / 2,
        }
    }
    /// Number of segments for a record of `n` samples.
    pub fn segments(&self, n: usize) -> usize {
        if n < self.nperseg {
            0
        } else {
            (n - self.noverlap) / (self.nperseg - self.noverlap)
        }
    }
    /// Frequencies of the one-sided bins \[Hz\].
    pub fn frequencies(&self, fs: f64) -> Vec<f64> {
        (0..=self.nperseg / 2)
            .map(|j| j as f64 * fs / self.nperseg as f64)
            .collect()
    }
    fn validate(&self) -> Result<()> {
        if self.nperseg < 2 || self.noverlap >= self.nperseg {
            return Err(Error::invalid(
                "psd",
                format!(
                    "need nperseg >= 2 and noverlap < nperseg, got {} / {}",
                    self.nperseg, self.noverlap
                ),
            ));
        }
        Ok(())
    }
}

/// Periodic Hann window of length n (scipy `get_window("hann", n)`).
pub fn hann(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos())
        .collect()
}

/// A reusable Welch estimator (FFT plan, window and buffers allocated once).
pub struct Welch {
    cfg: WelchConfig,
    window: Vec<f64>,
    fft: Arc<dyn RealToComplex<f64>>,
    buf: Vec<f64>,
    spec: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl Welch {
    /// Plan for `cfg`.
    pub fn new(cfg: WelchConfig) -> Result<Self> {
        cfg.validate()?;
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(cfg.nperseg);
        let spec = fft.make_output_vec();
        let scratch = fft.make_scratch_vec();
        Ok(Welch {
            cfg,
            window: hann(cfg.nperseg),
            fft,
            buf: vec![0.0; cfg.nperseg],
            spec,
            scratch,
        })
    }

    /// Settings.
    pub fn config(&self) -> &WelchConfig {
        &self.cfg
    }

    /// One-sided PSD of `x` sampled at `fs` into `out` (length nperseg/2 + 1).
    /// Returns the number of segments averaged (0 if the record is too short).
    pub fn psd_into(&mut self, x: &[f64], fs: f64, out: &mut [f64]) -> usize {
        let l = self.cfg.nperseg;
        let step = l - self.cfg.noverlap;
        let k = self.cfg.segments(x.len());
        out.iter_mut().for_each(|v| *v = 0.0);
        if k == 0 {
            return 0;
        }
        let wss: f64 = self.window.iter().map(|w| w * w).sum();
        let scale = 1.0 / (fs * wss);
        for s in 0..k {
            let seg = &x[s * step..s * step + l];
            for ((b, &v), &w) in self.buf.iter_mut().zip(seg).zip(&self.window) {
                *b = v * w;
            }
            self.fft
                .process_with_scratch(&mut self.buf, &mut self.spec, &mut self.scratch)
                .expect("lengths fixed by the plan");
            for (o, c) in out.iter_mut().zip(&self.spec) {
                *o += c.norm_sqr();
            }
        }
        let nb = out.len();
        for (j, v) in out.iter_mut().enumerate() {
            let one_sided = if j == 0 || (l.is_multiple_of(2) && j == nb - 1) {
                1.0
            } else {
                2.0
            };
            *v *= one_sided * scale / k as f64;
        }
        k
    }

    /// One-sided PSD of `x` (allocating the result).
    pub fn psd(&mut self, x: &[f64], fs: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.cfg.nperseg / 2 + 1];
        self.psd_into(x, fs, &mut out);
        out
    }

    /// Expected value of one run's Welch estimate for a stationary zero-mean process
    /// with autocovariance `r[k]` (k = 0..nperseg−1) at the sample rate `fs`:
    /// E[P(f_j)] = a·Σ_k c_w\[k\] R\[k\] e^(−i2πjk/L), c_w = w ⋆ w (docs/design/turbulence.md §3).
    /// Includes window leakage and all aliasing present in `r`.
    pub fn expected(&mut self, r: &[f64], fs: f64) -> Result<Vec<f64>> {
        let l = self.cfg.nperseg;
        if r.len() < l {
            return Err(Error::invalid(
                "psd",
                format!("need {l} autocovariance lags, got {}", r.len()),
            ));
        }
        let w = &self.window;
        let lag_sums: Vec<f64> = (0..l)
            .map(|k| r[k] * (0..l - k).map(|n| w[n] * w[n + k]).sum::<f64>())
            .collect();
        Ok(self.expected_from_lag_sums(&lag_sums, fs))
    }

    /// Expected value of one segment's estimate from its window-weighted lag sums
    /// c\[d\] = Σ_n w\[n\]·w[n+d]·R(n, n+d), d = 0..nperseg−1, of a zero-mean process that
    /// need not be stationary (R(n, n+d) = E[x_n x_{n+d}] within the segment):
    /// E[P(f_j)] = a·(c\[0\] + 2Σ_d c\[d\] cos(2πjd/L)).
    pub fn expected_from_lag_sums(&mut self, c: &[f64], fs: f64) -> Vec<f64> {
        let l = self.cfg.nperseg;
        assert_eq!(c.len(), l, "one lag sum per lag 0..nperseg-1");
        // b[m] = a[m] + a[m − L] folds the lags −(L−1)…L−1 onto one DFT period.
        let mut b = vec![0.0; l];
        b[0] = c[0];
        for m in 1..l {
            b[m] += c[m];
            b[l - m] += c[m];
        }
        self.fft
            .process_with_scratch(&mut b, &mut self.spec, &mut self.scratch)
            .expect("lengths fixed by the plan");
        let wss: f64 = self.window.iter().map(|x| x * x).sum();
        let scale = 1.0 / (fs * wss);
        let nb = self.spec.len();
        self.spec
            .iter()
            .enumerate()
            .map(|(j, c)| {
                let one_sided = if j == 0 || (l.is_multiple_of(2) && j == nb - 1) {
                    1.0
                } else {
                    2.0
                };
                one_sided * scale * c.re
            })
            .collect()
    }

    /// The window (periodic Hann, as `scipy.signal.get_window("hann", L)`).
    pub fn window(&self) -> &[f64] {
        &self.window
    }

    /// Equivalent degrees of freedom of one run's estimate with `k` segments:
    /// ν = 2K/(1 + 2Σ_{m=1}^{K−1}(1 − m/K)ρ_w(mS)²), ρ_w(d) = Σw\[n\]w[n+d]/Σw²
    /// (Welch 1967; Percival & Walden 1993 eq. 292b). 15.26 for Hann, 50 %, K = 8.
    pub fn edof(&self, k: usize) -> f64 {
        let l = self.cfg.nperseg;
        let step = l - self.cfg.noverlap;
        let w = &self.window;
        let wss: f64 = w.iter().map(|x| x * x).sum();
        let mut s = 0.0;
        for m in 1..k {
            let d = m * step;
            if d >= l {
                break;
            }
            let rho: f64 = (0..l - d).map(|n| w[n] * w[n + d]).sum::<f64>() / wss;
            s += (1.0 - m as f64 / k as f64) * rho * rho;
        }
        2.0 * k as f64 / (1.0 + 2.0 * s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edof_hann_half_overlap_k8() {
        let w = Welch::new(WelchConfig::half_overlap(4096)).unwrap();
        assert!((w.edof(8) - 15.26).abs() < 0.01, "{}", w.edof(8));
    }

    /// White noise of variance s² has a flat one-sided density 2s²/fs; Parseval: the
    /// PSD integrates to the variance. The expectation for r = [s², 0, …] is that density.
    #[test]
    fn white_noise_density_and_expectation() {
        let mut w = Welch::new(WelchConfig::half_overlap(256)).unwrap();
        let mut r = vec![0.0; 256];
        r[0] = 4.0;
        let e = w.expected(&r, 100.0).unwrap();
        for (j, v) in e.iter().enumerate() {
            let want = if j == 0 || j == 128 {
                4.0 / 100.0
            } else {
                8.0 / 100.0
            };
            assert!((v - want).abs() < 1e-12, "bin {j}: {v}");
        }
    }
}
