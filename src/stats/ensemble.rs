//! Ensemble statistics of one cell's gust channel against Dryden theory, with the
//! acceptance rule of TURBULENCE.md §3.1: a deviation fails only when it is both
//! significant and larger than an engineering tolerance, |dev| > max(z·SE, tol), with
//! z = 3.26 (family-wise α = 1 %, Bonferroni over 9 scalar tests).

use super::psd::{chi2_over_nu_quantile, mean_square_variance, Welch};

/// z of the acceptance rule.
pub const Z_ACCEPT: f64 = 3.26;

/// One statistic with its limit and verdict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Check {
    /// Name (`variance_ratio`, `mean_over_sigma`, `band_power`, `log_bias`,
    /// `log_bias_sub1` … `log_bias_sub4`, `coverage`).
    pub name: String,
    /// The deviation tested (ratio − 1, ln ratio, mean/σ, or coverage fraction).
    pub value: f64,
    /// Its standard error (NaN for coverage).
    pub se: f64,
    /// The limit max(z·SE, tol) (coverage: the minimum fraction).
    pub limit: f64,
    /// Pass or fail.
    pub pass: bool,
}

/// Inputs of one cell × channel: per-run mean and mean square, per-run PSDs.
pub struct CellSeries<'a> {
    /// Per-run mean of the channel.
    pub means: &'a [f64],
    /// Per-run mean square (variance + mean²).
    pub mean_squares: &'a [f64],
    /// Per-run one-sided PSD (same bins).
    pub psds: &'a [Vec<f64>],
    /// Samples per run used for the statistics.
    pub n_samples: usize,
    /// Welch segments per run.
    pub segments: usize,
}

/// Result of the comparison.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CellVerdict {
    /// Runs used.
    pub n_runs: usize,
    /// Equivalent degrees of freedom of the ensemble-mean PSD per bin.
    pub nu: f64,
    /// Bins of the test band [first, last].
    pub band: [usize; 2],
    /// The checks.
    pub checks: Vec<Check>,
    /// All checks passed.
    pub pass: bool,
    /// Ensemble-mean PSD.
    pub psd_mean: Vec<f64>,
    /// Per-bin 99 % band around the expectation: lower factor.
    pub band_lo: f64,
    /// Upper factor.
    pub band_hi: f64,
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        f64::NAN
    };
    (m, s)
}

fn check(name: &str, value: f64, se: f64, tol: f64) -> Check {
    let limit = (Z_ACCEPT * se).max(tol);
    Check {
        name: name.into(),
        value,
        se,
        limit,
        pass: value.abs() <= limit,
    }
}

/// Compare one cell's channel with the expected Welch estimate `expected` (per bin) and
/// the sampled autocovariance `r` (lags at the output rate), σ for the mean test.
pub fn compare(
    s: &CellSeries,
    r: &[f64],
    expected: &[f64],
    sigma: f64,
    welch: &Welch,
) -> CellVerdict {
    let m = s.psds.len();
    let nb = expected.len();
    let nperseg = welch.config().nperseg;
    // Band: 3·df … fs/4 (TURBULENCE.md §3.1).
    let band = [3usize.min(nb - 1), (nperseg / 4).min(nb - 1)];
    let bins: Vec<usize> = (band[0]..=band[1]).collect();
    let mut checks = vec![];
    // 1. Variance ratio.
    let (ms, ms_sd) = mean_sd(s.mean_squares);
    let se_theory = (mean_square_variance(r, s.n_samples) / m as f64).sqrt();
    let se = se_theory.max(ms_sd / (m as f64).sqrt()) / r[0];
    checks.push(check("variance_ratio", ms / r[0] - 1.0, se, 0.03));
    // 2. Mean / σ: Var(mean) = (1/N²)[N R0 + 2Σ(N−k)R_k].
    let n = s.n_samples as f64;
    let mut vm = n * r[0];
    for (k, rk) in r
        .iter()
        .enumerate()
        .skip(1)
        .take(s.n_samples.saturating_sub(1))
    {
        vm += 2.0 * (n - k as f64) * rk;
    }
    let se_mean = ((vm / (n * n)).max(0.0) / m as f64).sqrt();
    let (mu, mu_sd) = mean_sd(s.means);
    checks.push(check(
        "mean_over_sigma",
        mu / sigma,
        se_mean.max(mu_sd / (m as f64).sqrt()) / sigma,
        0.02,
    ));
    // Ensemble-mean PSD.
    let psd_mean: Vec<f64> = (0..nb)
        .map(|j| s.psds.iter().map(|p| p[j]).sum::<f64>() / m as f64)
        .collect();
    // Between-run standard error of a per-run statistic (handles bin-to-bin correlation).
    let per_run = |f: &dyn Fn(&Vec<f64>) -> f64| -> f64 {
        let vals: Vec<f64> = s.psds.iter().map(f).collect();
        mean_sd(&vals).1 / (m as f64).sqrt()
    };
    // 3. Band power ratio (ln).
    let sum_e: f64 = bins.iter().map(|&j| expected[j]).sum();
    let bp = (bins.iter().map(|&j| psd_mean[j]).sum::<f64>() / sum_e).ln();
    let se_bp = per_run(&|p| (bins.iter().map(|&j| p[j]).sum::<f64>() / sum_e).ln());
    checks.push(check("band_power", bp, se_bp, 0.03));
    // 4. Log-spectral bias over the band, 5. on 4 log-spaced sub-bands.
    let log_bias = |sel: &[usize], p: &[f64]| {
        (sel.iter().map(|&j| p[j] / expected[j]).sum::<f64>() / sel.len() as f64).ln()
    };
    let lb = log_bias(&bins, &psd_mean);
    let se_lb = per_run(&|p| log_bias(&bins, p));
    checks.push(check("log_bias", lb, se_lb, 0.03));
    let (f0, f1) = (band[0] as f64, band[1] as f64 + 1.0);
    for q in 0..4 {
        let lo = (f0 * (f1 / f0).powf(q as f64 / 4.0)).round() as usize;
        let hi = ((f0 * (f1 / f0).powf((q + 1) as f64 / 4.0)).round() as usize).max(lo + 1);
        let sel: Vec<usize> = (lo..hi.min(band[1] + 1)).collect();
        if sel.is_empty() {
            continue;
        }
        let v = log_bias(&sel, &psd_mean);
        let se_s = per_run(&|p| log_bias(&sel, p));
        checks.push(check(&format!("log_bias_sub{}", q + 1), v, se_s, 0.05));
    }
    // 6. Coverage of the per-bin 99 % χ² band.
    let nu = m as f64 * welch.edof(s.segments);
    let (lo, hi) = (
        chi2_over_nu_quantile(0.005, nu),
        chi2_over_nu_quantile(0.995, nu),
    );
    let inside = bins
        .iter()
        .filter(|&&j| (lo..=hi).contains(&(psd_mean[j] / expected[j])))
        .count();
    let cov = inside as f64 / bins.len() as f64;
    checks.push(Check {
        name: "coverage".into(),
        value: cov,
        se: f64::NAN,
        limit: 0.95,
        pass: cov >= 0.95,
    });
    let pass = checks.iter().all(|c| c.pass);
    CellVerdict {
        n_runs: m,
        nu,
        band,
        checks,
        pass,
        psd_mean,
        band_lo: lo,
        band_hi: hi,
    }
}
