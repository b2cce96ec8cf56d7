//! Ensemble statistics of one cell's gust channel against Dryden theory, with the
//! acceptance rule of docs/design/turbulence.md §3.1: a deviation fails only when it is both
//! significant and larger than an engineering tolerance, |dev| > max(z·SE, tol), with
//! z = 3.26 (family-wise α = 1 %, Bonferroni over 9 scalar tests).

use super::distribution::{chi2_over_nu_quantile, mean_square_variance};
use crate::welch::Welch;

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

impl CellVerdict {
    /// The value of the check called `name` (NaN when it was not judged).
    pub fn value(&self, name: &str) -> f64 {
        self.checks
            .iter()
            .find(|c| c.name == name)
            .map_or(f64::NAN, |c| c.value)
    }

    /// The sub-band log-bias check of the largest |value| (the first of equals; a NaN
    /// is replaced by the next value).
    pub fn worst_sub_band(&self) -> Option<&Check> {
        self.checks
            .iter()
            .filter(|c| c.name.starts_with("log_bias_sub"))
            .fold(None, |m: Option<&Check>, c| match m {
                Some(w) if w.value.is_nan() || c.value.abs() > w.value.abs() => Some(c),
                Some(w) => Some(w),
                None => Some(c),
            })
    }

    /// The names of the checks that failed.
    pub fn failed(&self) -> Vec<&str> {
        self.checks
            .iter()
            .filter(|c| !c.pass)
            .map(|c| c.name.as_str())
            .collect()
    }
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

/// Engineering tolerances of the acceptance rule (docs/design/turbulence.md §3.1).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Tolerances {
    /// Variance ratio − 1.
    pub variance: f64,
    /// Mean / σ.
    pub mean: f64,
    /// ln band power ratio.
    pub band_power: f64,
    /// ln mean bin ratio over the band.
    pub log_bias: f64,
    /// Same on each sub-band.
    pub sub_band: f64,
    /// Per-bin band widened by e^(±this) before the coverage count.
    pub coverage_widen: f64,
    /// Start-up mean square ratio − 1.
    pub startup: f64,
}

impl Tolerances {
    /// Gust channels: the process is known exactly (docs/design/turbulence.md §3.1 table).
    pub const GUST: Tolerances = Tolerances {
        variance: 0.03,
        mean: 0.02,
        band_power: 0.03,
        log_bias: 0.03,
        sub_band: 0.05,
        coverage_widen: 0.0,
        startup: 0.10,
    };
    /// Aircraft response against the linear prediction: the nonlinear model departs from
    /// it at second order in the perturbation. With σ/V = 1/45 the relative error of the
    /// response power is of order 2σ/V ≈ 4.4 %, hence 5 % on whole-band statistics, 10 %
    /// on sub-bands (fewer bins, mode peaks shift with the operating point), and each bin's
    /// χ² band widened by 10 % before it is counted.
    pub const RESPONSE: Tolerances = Tolerances {
        variance: 0.05,
        mean: f64::NAN,
        band_power: 0.05,
        log_bias: 0.05,
        sub_band: 0.10,
        coverage_widen: 0.10,
        startup: f64::NAN,
    };
}

/// Start-up statistic inputs: per-run mean square over the first `n` samples and its
/// expectation.
pub struct Startup<'a> {
    /// Per-run mean square over the start-up window.
    pub mean_squares: &'a [f64],
    /// Expected mean square (the filters' start as configured).
    pub expected: f64,
    /// Samples in the window.
    pub n: usize,
}

/// What one channel is compared with.
pub struct Reference<'a> {
    /// Stationary autocovariance at the output rate (gust channels): enables the
    /// variance and mean tests with their theoretical standard errors.
    pub r: Option<&'a [f64]>,
    /// Expected Welch estimate per bin.
    pub expected: &'a [f64],
    /// σ of the channel (mean test).
    pub sigma: f64,
    /// Start-up test, when asked.
    pub startup: Option<Startup<'a>>,
    /// Tolerances.
    pub tol: Tolerances,
    /// The expected mean square over the records, where it is not `r[0]` (a start
    /// off the stationary state, or the runs' own predictions): the variance test's
    /// reference. `None`: the stationary `r[0]`.
    pub expected_mean_square: Option<f64>,
}

/// Compare one cell's channel with its reference (docs/design/turbulence.md §3.1).
pub fn compare(s: &CellSeries, reference: &Reference, welch: &Welch) -> CellVerdict {
    let expected = reference.expected;
    let m = s.psds.len();
    let nb = expected.len();
    let nperseg = welch.config().nperseg;
    // Band: 3·df … fs/4 (docs/design/turbulence.md §3.1).
    let band = [3usize.min(nb.max(1) - 1), (nperseg / 4).min(nb.max(1) - 1)];
    let mut checks = match reference.r {
        Some(r) => moment_checks(s, reference, r),
        None => vec![],
    };
    if nb == 0 {
        // Moments only: no spectral theory for this channel.
        let pass = checks.iter().all(|c| c.pass);
        return CellVerdict {
            n_runs: m,
            nu: f64::NAN,
            band: [0, 0],
            checks,
            pass,
            psd_mean: vec![],
            band_lo: f64::NAN,
            band_hi: f64::NAN,
        };
    }
    // Ensemble-mean PSD.
    let psd_mean: Vec<f64> = (0..nb)
        .map(|j| s.psds.iter().map(|p| p[j]).sum::<f64>() / m as f64)
        .collect();
    checks.extend(spectral_checks(s, expected, &psd_mean, band, reference.tol));
    // 6. Coverage of the per-bin 99 % χ² band (widened by the tolerance, if any).
    let nu = m as f64 * welch.edof(s.segments);
    let (coverage, lo_w, hi_w) = coverage_check(expected, &psd_mean, band, nu, reference.tol);
    checks.push(coverage);
    // 7. Start-up mean square.
    if let Some(st) = &reference.startup {
        let (ms, sd) = mean_sd(st.mean_squares);
        let se_theory = reference
            .r
            .map_or(0.0, |r| (mean_square_variance(r, st.n) / m as f64).sqrt());
        let se = se_theory.max(sd / (m as f64).sqrt()) / st.expected;
        checks.push(check(
            "startup",
            ms / st.expected - 1.0,
            se,
            reference.tol.startup,
        ));
    }
    let pass = checks.iter().all(|c| c.pass);
    CellVerdict {
        n_runs: m,
        nu,
        band,
        checks,
        pass,
        psd_mean,
        band_lo: lo_w,
        band_hi: hi_w,
    }
}

/// Checks 1 and 2, the variance ratio and the mean / σ, with the standard errors of
/// the stationary autocovariance `r` at the output rate (or the runs' spread, if
/// larger).
fn moment_checks(s: &CellSeries, reference: &Reference, r: &[f64]) -> Vec<Check> {
    let m = s.psds.len();
    let tol = reference.tol;
    // 1. Variance ratio, computed on the mean squares and autocovariance over the
    // expected mean square: scale-free (at σ = 1e-100 the squares of the mean squares,
    // behind their spread and the standard error, would underflow to zero).
    let want = reference.expected_mean_square.unwrap_or(r[0]);
    let ratios: Vec<f64> = s.mean_squares.iter().map(|x| x / want).collect();
    let (ratio, ratio_sd) = mean_sd(&ratios);
    let r_scaled: Vec<f64> = r.iter().map(|x| x / want).collect();
    let se_theory = (mean_square_variance(&r_scaled, s.n_samples) / m as f64).sqrt();
    let se = se_theory.max(ratio_sd / (m as f64).sqrt());
    let variance = check("variance_ratio", ratio - 1.0, se, tol.variance);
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
    let sigma = reference.sigma;
    let mean = check(
        "mean_over_sigma",
        mu / sigma,
        se_mean.max(mu_sd / (m as f64).sqrt()) / sigma,
        tol.mean,
    );
    vec![variance, mean]
}

/// Checks 3 to 5: the band power ratio (ln), the log-spectral bias over the band and
/// on four log-spaced sub-bands, each with the between-run standard error of its
/// per-run statistic (which handles bin-to-bin correlation).
fn spectral_checks(
    s: &CellSeries,
    expected: &[f64],
    psd_mean: &[f64],
    band: [usize; 2],
    tol: Tolerances,
) -> Vec<Check> {
    let m = s.psds.len();
    let bins: Vec<usize> = (band[0]..=band[1]).collect();
    let per_run = |f: &dyn Fn(&Vec<f64>) -> f64| -> f64 {
        let vals: Vec<f64> = s.psds.iter().map(f).collect();
        mean_sd(&vals).1 / (m as f64).sqrt()
    };
    let mut checks = vec![];
    // 3. Band power ratio (ln).
    let sum_e: f64 = bins.iter().map(|&j| expected[j]).sum();
    let bp = (bins.iter().map(|&j| psd_mean[j]).sum::<f64>() / sum_e).ln();
    let se_bp = per_run(&|p| (bins.iter().map(|&j| p[j]).sum::<f64>() / sum_e).ln());
    checks.push(check("band_power", bp, se_bp, tol.band_power));
    // 4. Log-spectral bias over the band, 5. on 4 log-spaced sub-bands.
    let log_bias = |sel: &[usize], p: &[f64]| {
        (sel.iter().map(|&j| p[j] / expected[j]).sum::<f64>() / sel.len() as f64).ln()
    };
    let lb = log_bias(&bins, psd_mean);
    let se_lb = per_run(&|p| log_bias(&bins, p));
    checks.push(check("log_bias", lb, se_lb, tol.log_bias));
    let (f0, f1) = (band[0] as f64, band[1] as f64 + 1.0);
    for q in 0..4 {
        let lo = (f0 * (f1 / f0).powf(q as f64 / 4.0)).round() as usize;
        let hi = ((f0 * (f1 / f0).powf((q + 1) as f64 / 4.0)).round() as usize).max(lo + 1);
        let sel: Vec<usize> = (lo..hi.min(band[1] + 1)).collect();
        if sel.is_empty() {
            continue;
        }
        let v = log_bias(&sel, psd_mean);
        let se_s = per_run(&|p| log_bias(&sel, p));
        checks.push(check(
            &format!("log_bias_sub{}", q + 1),
            v,
            se_s,
            tol.sub_band,
        ));
    }
    checks
}

/// Check 6: the fraction of band bins whose ensemble-mean PSD lies inside the per-bin
/// 99 % χ²(ν)/ν band about the expectation (widened by the tolerance), and the band's
/// factors (lower, upper).
fn coverage_check(
    expected: &[f64],
    psd_mean: &[f64],
    band: [usize; 2],
    nu: f64,
    tol: Tolerances,
) -> (Check, f64, f64) {
    let (lo, hi) = (
        chi2_over_nu_quantile(0.005, nu),
        chi2_over_nu_quantile(0.995, nu),
    );
    let (lo_w, hi_w) = (
        lo * (-tol.coverage_widen).exp(),
        hi * tol.coverage_widen.exp(),
    );
    let bins = band[0]..=band[1];
    let inside = bins
        .clone()
        .filter(|&j| (lo_w..=hi_w).contains(&(psd_mean[j] / expected[j])))
        .count();
    let cov = inside as f64 / bins.count() as f64;
    let c = Check {
        name: "coverage".into(),
        value: cov,
        se: f64::NAN,
        limit: 0.95,
        pass: cov >= 0.95,
    };
    (c, lo_w, hi_w)
}
