//! The ensemble's crossing, maxima, moment and marginal-distribution verdicts against
//! the exact theory of a stationary Gaussian sequence (docs/design/crossings.md §4): each
//! deviation fails only when |dev| > max(z·SE, tol), the SE from the run-to-run spread,
//! z the Student-t quantile of that SE's R − 1 degrees of freedom, Bonferroni-corrected
//! over the family of this judgement (family-wise α = 1 %), the tolerances derived from
//! the variance and mean tolerances of the PSD verdicts.

use super::count::RecordCrossings;
use super::rates::{
    below_probability, maxima_per_sample, mean_crossings_per_sample, up_crossings_per_sample,
};
use crate::stats::distribution::normal_quantile;
use crate::stats::ensemble::{Check, Tolerances};

/// A level or a bin is judged when the ensemble expects at least this many up-crossings
/// of it (of a bin's edges): below that, a clumped count's run-to-run SE is itself
/// unreliable.
pub const MIN_EVENTS: f64 = 30.0;

/// Family-wise false-alarm probability of one channel's crossing judgement.
pub const FAMILY_ALPHA: f64 = 0.01;

/// Tolerance of the rate checks (N₀, maxima) and floor of the level and bin checks:
/// the log-spectral tolerance of the PSD verdicts, since these rates are set by the
/// spectrum's shape.
pub const TOL_RATE: f64 = 0.03;

/// The theory of one channel: a stationary Gaussian sequence with this mean and
/// autocovariance at lags 0, Δt, 2Δt.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GaussTheory {
    /// Mean μ (channel unit).
    pub mean: f64,
    /// R(0) = σ².
    pub r0: f64,
    /// R(Δt).
    pub r1: f64,
    /// R(2Δt).
    pub r2: f64,
}

impl GaussTheory {
    /// ρ = R(Δt)/R(0).
    pub fn rho(&self) -> f64 {
        self.r1 / self.r0
    }
}

/// One level's up-crossings or one bin's fraction of samples, counted against theory.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LevelCheck {
    /// `up_crossings` (per record) or `bin_fraction` (of the samples).
    pub statistic: &'static str,
    /// The level, or the bin's lower edge, in theory σ from the theoretical mean
    /// (−∞ for the first bin).
    pub level_sigma: f64,
    /// The bin's upper edge in theory σ (+∞ for the last bin); NaN for a level.
    pub upper_sigma: f64,
    /// Expected per record.
    pub expected: f64,
    /// Observed, mean over the records.
    pub observed: f64,
    /// ln(observed / expected).
    pub value: f64,
    /// Its standard error from the run-to-run spread.
    pub se: f64,
    /// max(z·SE, tol).
    pub limit: f64,
    /// Enough expected events to judge ([`MIN_EVENTS`]).
    pub judged: bool,
    /// Within the limit (always true when not judged: no verdict, see `judged`).
    pub pass: bool,
}

/// The judgement of one channel.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrossingVerdict {
    /// The theory judged against.
    pub theory: GaussTheory,
    /// Scalar checks: `crossings` (the worst judged level), `n0_sampled`, `maxima`,
    /// `skewness`, `kurtosis`, `marginal` (the worst judged bin).
    pub checks: Vec<Check>,
    /// Every level and bin.
    pub levels: Vec<LevelCheck>,
    /// z of this family's rule.
    pub z: f64,
    /// Observed up-crossings of the mean per sample (NaN: the mean is not a level).
    pub n0_observed_per_sample: f64,
    /// Expected: arccos(ρ)/(2π).
    pub n0_sampled_per_sample: f64,
    /// Observed local maxima per interior sample.
    pub maxima_observed_per_sample: f64,
    /// Expected local maxima per interior sample.
    pub maxima_expected_per_sample: f64,
    /// Mean over the records of (largest − μ)/σ (informative).
    pub largest_mean_sigma: f64,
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

/// ln(mean/expected) of per-record values and its delta-method SE.
fn log_ratio(per_record: &[f64], expected: f64) -> (f64, f64, f64) {
    let (m, sd) = mean_sd(per_record);
    let se = sd / (m * (per_record.len() as f64).sqrt());
    (m, (m / expected).ln(), se)
}

/// The largest |ln| change of `f` when the variance is off by the variance tolerance:
/// what a process passing the variance test may do to this statistic.
fn variance_tolerance(f: impl Fn(f64) -> f64) -> f64 {
    let v = Tolerances::GUST.variance;
    let base = f(1.0);
    [1.0 + v, 1.0 - v]
        .iter()
        .map(|s| (f(1.0 / s.sqrt()) / base).ln().abs())
        .fold(TOL_RATE, f64::max)
}

/// The two-sided Student-t quantile for a tail probability `q` (both tails together)
/// with `nu` degrees of freedom: P(|T| > t) = I_{ν/(ν+t²)}(ν/2, 1/2) inverted
/// (puruspe's inverse regularised incomplete beta); the normal quantile for ν < 1.
pub fn student_t_two_sided(q: f64, nu: f64) -> f64 {
    if !(nu >= 1.0) || !(q > 0.0 && q < 1.0) {
        return normal_quantile(1.0 - q / 2.0);
    }
    let x = puruspe::invbetai(q, nu / 2.0, 0.5);
    (nu * (1.0 - x) / x).sqrt()
}

fn check(name: &str, value: f64, se: f64, tol: f64, z: f64) -> Check {
    let limit = (z * se).max(tol);
    Check {
        name: name.into(),
        value,
        se,
        limit,
        pass: value.abs() <= limit,
    }
}

/// Judge `records` (one per run, counted at `levels` in the channel's unit, moments
/// about `theory.mean` in units of `scale`) against `theory`. None without records.
pub fn judge(
    records: &[&RecordCrossings],
    levels: &[f64],
    scale: f64,
    theory: &GaussTheory,
) -> Option<CrossingVerdict> {
    if records.is_empty() || !(theory.r0 > 0.0) {
        return None;
    }
    let nr = records.len() as f64;
    let sigma = theory.r0.sqrt();
    let rho = theory.rho();
    let a: Vec<f64> = levels.iter().map(|u| (u - theory.mean) / sigma).collect();
    let transitions = records
        .iter()
        .map(|r| r.samples.saturating_sub(1) as f64)
        .sum::<f64>()
        / nr;
    let rate: Vec<f64> = a.iter().map(|&a| up_crossings_per_sample(a, rho)).collect();
    let events: Vec<f64> = rate.iter().map(|r| r * transitions * nr).collect();
    let mut rows = vec![];
    for (j, &aj) in a.iter().enumerate() {
        let counts: Vec<f64> = records.iter().map(|r| r.up_crossings[j] as f64).collect();
        let expected = rate[j] * transitions;
        let (observed, value, se) = log_ratio(&counts, expected);
        let tol = variance_tolerance(|s| up_crossings_per_sample(aj * s, rho));
        rows.push((
            "up_crossings",
            aj,
            f64::NAN,
            expected,
            observed,
            value,
            se,
            tol,
            events[j] >= MIN_EVENTS,
        ));
    }
    for j in 0..=a.len() {
        let lo = if j == 0 { f64::NEG_INFINITY } else { a[j - 1] };
        let hi = a.get(j).copied().unwrap_or(f64::INFINITY);
        let p = |s: f64| below_probability(hi * s) - below_probability(lo * s);
        let frac: Vec<f64> = records
            .iter()
            .map(|r| {
                let below_hi = r.below.get(j).copied().unwrap_or(r.samples);
                let below_lo = if j == 0 { 0 } else { r.below[j - 1] };
                (below_hi - below_lo) as f64 / r.samples as f64
            })
            .collect();
        let expected = p(1.0);
        let (observed, value, se) = log_ratio(&frac, expected);
        let edge_events = [j.checked_sub(1), (j < a.len()).then_some(j)]
            .iter()
            .flatten()
            .map(|&e| events[e])
            .fold(f64::INFINITY, f64::min);
        let judged = edge_events.is_finite() && edge_events >= MIN_EVENTS;
        rows.push((
            "bin_fraction",
            lo,
            hi,
            expected,
            observed,
            value,
            se,
            variance_tolerance(p),
            judged,
        ));
    }
    let judged_rows = rows.iter().filter(|r| r.8).count();
    let m = (judged_rows + 4) as f64;
    // The SEs are estimated from the records: Student's t with R − 1 degrees of freedom
    // (with the normal quantile, 20 records of a long-correlated gust fail a correct
    // generator in about 4 % of the trials instead of 1 %: docs/design/crossings.md §5).
    let z = student_t_two_sided(FAMILY_ALPHA / m, nr - 1.0);
    let levels: Vec<LevelCheck> = rows
        .into_iter()
        .map(
            |(statistic, level_sigma, upper_sigma, expected, observed, value, se, tol, judged)| {
                let limit = (z * se).max(tol);
                LevelCheck {
                    statistic,
                    level_sigma,
                    upper_sigma,
                    expected,
                    observed,
                    value,
                    se,
                    limit,
                    judged,
                    pass: !judged || value.abs() <= limit,
                }
            },
        )
        .collect();
    let mut checks = vec![];
    for (stat, name) in [("up_crossings", "crossings"), ("bin_fraction", "marginal")] {
        checks.push(worst(&levels, stat, name));
    }
    // N₀: the up-crossings of the mean, when the mean is a level.
    let n0_expected = mean_crossings_per_sample(rho);
    let mut n0_observed = f64::NAN;
    if let Some(j) = a.iter().position(|&x| x == 0.0) {
        let counts: Vec<f64> = records.iter().map(|r| r.up_crossings[j] as f64).collect();
        let (obs, value, se) = log_ratio(&counts, n0_expected * transitions);
        n0_observed = obs / transitions;
        checks.push(check("n0_sampled", value, se, TOL_RATE, z));
    }
    let interior = records
        .iter()
        .map(|r| r.samples.saturating_sub(2) as f64)
        .sum::<f64>()
        / nr;
    let max_expected = maxima_per_sample(theory.r0, theory.r1, theory.r2);
    let maxima: Vec<f64> = records.iter().map(|r| r.maxima as f64).collect();
    let (max_obs, value, se) = log_ratio(&maxima, max_expected * interior);
    checks.push(check("maxima", value, se, TOL_RATE, z));
    let t = Tolerances::GUST;
    let skew: Vec<f64> = records
        .iter()
        .map(|r| r.central_m3 * (scale / sigma).powi(3))
        .collect();
    let (s, sd) = mean_sd(&skew);
    checks.push(check(
        "skewness",
        s,
        sd / nr.sqrt(),
        3.0 * t.mean + t.mean.powi(3),
        z,
    ));
    let kurt: Vec<f64> = records
        .iter()
        .map(|r| r.central_m4 * (scale / sigma).powi(4) / 3.0)
        .collect();
    let (k, sd) = mean_sd(&kurt);
    let kurt_tol = (1.0 + t.variance).powi(2) - 1.0 + 2.0 * t.mean.powi(2) * (1.0 + t.variance);
    checks.push(check("kurtosis", k - 1.0, sd / nr.sqrt(), kurt_tol, z));
    let largest = records
        .iter()
        .map(|r| (r.largest - theory.mean) / sigma)
        .sum::<f64>()
        / nr;
    Some(CrossingVerdict {
        theory: *theory,
        checks,
        levels,
        z,
        n0_observed_per_sample: n0_observed,
        n0_sampled_per_sample: n0_expected,
        maxima_observed_per_sample: max_obs / interior,
        maxima_expected_per_sample: max_expected,
        largest_mean_sigma: largest,
    })
}

impl CrossingVerdict {
    /// The judged row of `statistic` (`up_crossings`, `bin_fraction`) of the largest
    /// |value| / limit: the level or bin a summary check reports.
    pub fn worst_level(&self, statistic: &str) -> Option<&LevelCheck> {
        self.levels
            .iter()
            .filter(|l| l.statistic == statistic && l.judged)
            .max_by(|a, b| {
                let r = |l: &LevelCheck| {
                    let x = l.value.abs() / l.limit;
                    if x.is_nan() {
                        f64::INFINITY
                    } else {
                        x
                    }
                };
                r(a).total_cmp(&r(b))
            })
    }
}

/// The summary check `name` of the judged rows of `statistic`: the row of the largest
/// |value| / limit; fails when any judged row fails; NaN (failing) when none is judged.
fn worst(levels: &[LevelCheck], statistic: &str, name: &str) -> Check {
    let judged: Vec<&LevelCheck> = levels
        .iter()
        .filter(|l| l.statistic == statistic && l.judged)
        .collect();
    let w = judged
        .iter()
        .fold(None, |m: Option<&&LevelCheck>, l| match m {
            Some(w)
                if !(l.value.abs() / l.limit > w.value.abs() / w.limit) && !l.value.is_nan() =>
            {
                Some(w)
            }
            _ => Some(l),
        });
    match w {
        Some(w) => Check {
            name: name.into(),
            value: w.value,
            se: w.se,
            limit: w.limit,
            pass: judged.iter().all(|l| l.pass),
        },
        None => Check {
            name: name.into(),
            value: f64::NAN,
            se: f64::NAN,
            limit: f64::NAN,
            pass: false,
        },
    }
}

#[cfg(test)]
mod tests {
    /// Against scipy.stats.t.ppf(1 − q/2, ν) (scipy 1.17.1).
    #[test]
    fn scipy_val_student_t_quantile() {
        for (q, nu, t) in [
            (0.01 / 40.0, 19.0, 4.491429655925217),
            (0.01 / 40.0, 5.0, 9.235494592416048),
            (0.001, 100.0, 3.390491311164263),
            (0.01 / 38.0, 199.0, 3.7158026512033175),
        ] {
            let got = super::student_t_two_sided(q, nu);
            assert!((got / t - 1.0).abs() < 1e-9, "q {q}, ν {nu}: {got} vs {t}");
        }
    }
}
