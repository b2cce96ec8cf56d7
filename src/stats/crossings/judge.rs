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
    let valid = nu >= 1.0 && q > 0.0 && q < 1.0;
    if !valid {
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

/// A level's or a bin's row before the family's z is known: its tolerance in `limit`.
#[allow(clippy::too_many_arguments)]
fn row(
    statistic: &'static str,
    level_sigma: f64,
    upper_sigma: f64,
    expected: f64,
    (observed, value, se): (f64, f64, f64),
    tol: f64,
    judged: bool,
) -> LevelCheck {
    LevelCheck {
        statistic,
        level_sigma,
        upper_sigma,
        expected,
        observed,
        value,
        se,
        limit: tol,
        judged,
        pass: true,
    }
}

/// The up-crossing rows of the standardised levels `a` (expected `rate` per transition,
/// `transitions` per record, `events` expected in the ensemble).
fn level_rows(
    records: &[&RecordCrossings],
    a: &[f64],
    rho: f64,
    transitions: f64,
    events: &[f64],
) -> Vec<LevelCheck> {
    a.iter()
        .enumerate()
        .map(|(j, &aj)| {
            let counts: Vec<f64> = records.iter().map(|r| r.up_crossings[j] as f64).collect();
            let expected = up_crossings_per_sample(aj, rho) * transitions;
            let tol = variance_tolerance(|s| up_crossings_per_sample(aj * s, rho));
            let lr = log_ratio(&counts, expected);
            row(
                "up_crossings",
                aj,
                f64::NAN,
                expected,
                lr,
                tol,
                events[j] >= MIN_EVENTS,
            )
        })
        .collect()
}

/// The σ-bin rows between the standardised levels `a` (and the two tails).
fn bin_rows(records: &[&RecordCrossings], a: &[f64], events: &[f64]) -> Vec<LevelCheck> {
    (0..=a.len())
        .map(|j| {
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
            let edge_events = [j.checked_sub(1), (j < a.len()).then_some(j)]
                .iter()
                .flatten()
                .map(|&e| events[e])
                .fold(f64::INFINITY, f64::min);
            let judged = edge_events.is_finite() && edge_events >= MIN_EVENTS;
            let lr = log_ratio(&frac, p(1.0));
            row(
                "bin_fraction",
                lo,
                hi,
                p(1.0),
                lr,
                variance_tolerance(p),
                judged,
            )
        })
        .collect()
}

/// The skewness and kurtosis checks: the records' moments (in units of `scale`) about
/// the theoretical mean, normalised by the theoretical σ.
fn moment_checks(records: &[&RecordCrossings], scale: f64, sigma: f64, z: f64) -> [Check; 2] {
    let t = Tolerances::GUST;
    let nr = records.len() as f64;
    let f = scale / sigma;
    let skew: Vec<f64> = records.iter().map(|r| r.central_m3 * f.powi(3)).collect();
    let (s, sd_s) = mean_sd(&skew);
    let kurt: Vec<f64> = records
        .iter()
        .map(|r| r.central_m4 * f.powi(4) / 3.0)
        .collect();
    let (k, sd_k) = mean_sd(&kurt);
    let skew_tol = 3.0 * t.mean + t.mean.powi(3);
    let kurt_tol = (1.0 + t.variance).powi(2) - 1.0 + 2.0 * t.mean.powi(2) * (1.0 + t.variance);
    [
        check("skewness", s, sd_s / nr.sqrt(), skew_tol, z),
        check("kurtosis", k - 1.0, sd_k / nr.sqrt(), kurt_tol, z),
    ]
}

/// Judge `records` (one per run, counted at `levels` in the channel's unit, moments
/// about `theory.mean` in units of `scale`) against `theory`. None without records.
pub fn judge(
    records: &[&RecordCrossings],
    levels: &[f64],
    scale: f64,
    theory: &GaussTheory,
) -> Option<CrossingVerdict> {
    if records.is_empty() || theory.r0.is_nan() || theory.r0 <= 0.0 {
        return None;
    }
    let nr = records.len() as f64;
    let sigma = theory.r0.sqrt();
    let rho = theory.rho();
    let a: Vec<f64> = levels.iter().map(|u| (u - theory.mean) / sigma).collect();
    let per_record = |drop: u64| {
        records
            .iter()
            .map(|r| r.samples.saturating_sub(drop) as f64)
            .sum::<f64>()
            / nr
    };
    let (transitions, interior) = (per_record(1), per_record(2));
    let events: Vec<f64> = a
        .iter()
        .map(|&a| up_crossings_per_sample(a, rho) * transitions * nr)
        .collect();
    let mut levels = level_rows(records, &a, rho, transitions, &events);
    levels.extend(bin_rows(records, &a, &events));
    let m = (levels.iter().filter(|l| l.judged).count() + 4) as f64;
    // The SEs are estimated from the records: Student's t with R − 1 degrees of freedom
    // (with the normal quantile, 20 records of a long-correlated gust fail a correct
    // generator in about 4 % of the trials instead of 1 %: docs/design/crossings.md §5).
    let z = student_t_two_sided(FAMILY_ALPHA / m, nr - 1.0);
    for l in &mut levels {
        l.limit = (z * l.se).max(l.limit);
        l.pass = !l.judged || l.value.abs() <= l.limit;
    }
    let mut checks = vec![
        worst(&levels, "up_crossings", "crossings"),
        worst(&levels, "bin_fraction", "marginal"),
    ];
    // N₀: the up-crossings of the mean, when the mean is a level.
    let n0_expected = mean_crossings_per_sample(rho);
    let mut n0_observed = f64::NAN;
    if let Some(j) = a.iter().position(|&x| x == 0.0) {
        let counts: Vec<f64> = records.iter().map(|r| r.up_crossings[j] as f64).collect();
        let (obs, value, se) = log_ratio(&counts, n0_expected * transitions);
        n0_observed = obs / transitions;
        checks.push(check("n0_sampled", value, se, TOL_RATE, z));
    }
    let max_expected = maxima_per_sample(theory.r0, theory.r1, theory.r2);
    let maxima: Vec<f64> = records.iter().map(|r| r.maxima as f64).collect();
    let (max_obs, value, se) = log_ratio(&maxima, max_expected * interior);
    checks.push(check("maxima", value, se, TOL_RATE, z));
    checks.extend(moment_checks(records, scale, sigma, z));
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
            .max_by(|a, b| severity(a).total_cmp(&severity(b)))
    }
}

/// |value| / limit of a row, +∞ for a NaN (a NaN row is the worst).
fn severity(l: &LevelCheck) -> f64 {
    let x = l.value.abs() / l.limit;
    if x.is_nan() {
        f64::INFINITY
    } else {
        x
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
        .copied()
        .max_by(|a, b| severity(a).total_cmp(&severity(b)));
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
