//! Departure of a nonlinear cell from its linear twin: the same cell in every setting
//! but `model`, flown through the same turbulence (common random numbers pair their
//! replicates run by run). Where the linear cell's response verdicts show the theory
//! exact, these statistics show how far the nonlinear aircraft departs from it — the
//! second-order effects of the turbulence, measured rather than argued
//! (docs/linear.md, "Linear versus nonlinear Monte Carlo").
//!
//! Per response channel (not a fixed state) that both cells have PSDs of, and that
//! varies beyond round-off in every run of both (a channel the fixed states cut off
//! from the turbulence is constant in the linear cell and has no departure ratio):
//! - `log_variance_ratio`: mean over replicate pairs of ln(var_nl / var_lin) — paired
//!   on common random numbers, so the turbulence's own scatter cancels and the standard
//!   error is that of the differences; without common random numbers the two cells are
//!   independent samples and the standard error is theirs combined;
//! - `mean_difference`: mean over pairs of (mean_nl − mean_lin), in the channel's unit;
//! - `psd_log_bias` and `psd_max_abs_log_ratio`: ln of the ratio of the two
//!   ensemble-mean PSDs, averaged over, and at its largest on, the bins drawn in the
//!   report (2 … N/2 − 1: DC, the bin the mean leaks into and Nyquist left out);
//! - `significant`: |log_variance_ratio| or |mean_difference| above the two-sided 99 %
//!   quantile of Student's t with n − 1 degrees of freedom times its standard error
//!   (never with fewer than 4 pairs). Per statistic: over many channels and pairs some
//!   are expected by chance (1 in 100 per statistic when nothing departs).
//!
//! Informative: a departure is what the study measures, never a verdict.

use super::reference::fixed_state_of;
use crate::campaign::expand::Cell;
use crate::dataset::reader::RunSummary;
use crate::sim::ModelKind;
use crate::stats::response::is_response_channel;
use std::collections::BTreeMap;

/// Two-sided 99 % normal quantile.
const Z99: f64 = 2.576;

/// A nonlinear cell against its linear twin on one response channel.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Departure {
    /// The nonlinear cell.
    pub nonlinear_cell: u64,
    /// Its linear twin.
    pub linear_cell: u64,
    /// Response channel.
    pub channel: String,
    /// Replicates paired run by run (common random numbers); false: independent cells.
    pub paired: bool,
    /// Completed runs used: pairs when paired, else the smaller cell's count.
    pub n: usize,
    /// Mean of ln(var_nl / var_lin) over the pairs (paired), or the difference of the
    /// cells' mean ln-variances (independent).
    pub log_variance_ratio: f64,
    /// Its standard error.
    pub log_variance_ratio_se: f64,
    /// Mean of (mean_nl − mean_lin) [channel unit].
    pub mean_difference: f64,
    /// Its standard error.
    pub mean_difference_se: f64,
    /// Mean over the drawn bins of ln(P̄_nl / P̄_lin).
    pub psd_log_bias: f64,
    /// Largest |ln(P̄_nl / P̄_lin)| over the drawn bins.
    pub psd_max_abs_log_ratio: f64,
    /// Frequency of that largest ratio \[Hz\].
    pub psd_max_at_hz: f64,
    /// |log_variance_ratio| or |mean_difference| above t₉₉(n − 1) of its standard errors.
    pub significant: bool,
    /// Ensemble-mean PSD of the nonlinear cell.
    #[serde(skip)]
    pub psd_nonlinear: Vec<f64>,
    /// Ensemble-mean PSD of the linear cell.
    #[serde(skip)]
    pub psd_linear: Vec<f64>,
}

/// The linear twin of every nonlinear cell that has one: (nonlinear, linear) cell
/// indices. Twins agree in every resolved setting but `model`.
pub fn twins(cells: &[Cell]) -> Vec<(u64, u64)> {
    let key = |c: &Cell| -> Option<String> {
        let mut v = serde_json::to_value(c).ok()?;
        let m = v.as_object_mut()?;
        m.remove("cell_index");
        m.remove("model");
        Some(v.to_string())
    };
    let linear: BTreeMap<String, u64> = cells
        .iter()
        .filter(|c| c.model == ModelKind::Linear)
        .filter_map(|c| Some((key(c)?, c.cell_index)))
        .collect();
    cells
        .iter()
        .filter(|c| c.model == ModelKind::Nonlinear)
        .filter_map(|c| Some((c.cell_index, *linear.get(&key(c)?)?)))
        .collect()
}

/// The response channels of `runs`/`psd` the departures are computed on.
pub struct DepartureData<'a> {
    /// Every run's summary (with the response channels' statistics).
    pub runs: &'a BTreeMap<u64, RunSummary>,
    /// PSDs by (run, channel).
    pub psd: &'a BTreeMap<(u64, String), Vec<f64>>,
    /// Channels with PSDs.
    pub channels: &'a [&'a str],
    /// Bin frequencies \[Hz\].
    pub freqs: &'a [f64],
    /// Cells of the campaign (run_index = replicate × n_cells + cell_index).
    pub n_cells: u64,
    /// Common random numbers: replicate r of every cell flies the same turbulence.
    pub common_random_numbers: bool,
    /// Samples each run's statistics are over (for the round-off floor of a constant).
    pub n_samples: usize,
}

/// Every twin pair's departures.
pub fn departures(cells: &[Cell], d: &DepartureData) -> Vec<Departure> {
    let mut out = vec![];
    for (nl, lin) in twins(cells) {
        let cell = &cells[nl as usize];
        for ch in d.channels {
            if !is_response_channel(ch) || fixed_state_of(cell, ch).is_some() {
                continue;
            }
            if let Some(dep) = departure(d, nl, lin, ch) {
                out.push(dep);
            }
        }
    }
    out
}

/// Completed runs of `cell` by replicate.
fn completed_by_replicate<'a>(d: &DepartureData<'a>, cell: u64) -> BTreeMap<u64, &'a RunSummary> {
    d.runs
        .iter()
        .filter(|(_, r)| r.cell == cell && r.completed())
        .map(|(k, r)| (k / d.n_cells, r))
        .collect()
}

/// Does a channel of variance `var` and mean `mean` over `n` samples vary beyond
/// round-off? A channel held constant has a computed variance of up to (n ε |mean|)²
/// (the summation error of its mean), not 0, and no ln-ratio can be taken of that.
fn varies(var: f64, mean: f64, n: usize) -> bool {
    let floor = n as f64 * f64::EPSILON * mean.abs();
    var.is_finite() && var > floor * floor && var > 0.0
}

/// Two-sided 99 % quantile of Student's t with `nu` degrees of freedom, by the
/// Cornish–Fisher expansion about the normal quantile (Abramowitz & Stegun 26.7.5;
/// better than 1e-3 relative for ν ≥ 5, 2 % at ν = 3); NaN for ν < 3.
pub fn t99(nu: f64) -> f64 {
    if nu < 3.0 {
        return f64::NAN;
    }
    let z = Z99;
    let g1 = (z.powi(3) + z) / 4.0;
    let g2 = (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / 96.0;
    let g3 = (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z) / 384.0;
    let g4 = (79.0 * z.powi(9) + 776.0 * z.powi(7) + 1482.0 * z.powi(5)
        - 1920.0 * z.powi(3)
        - 945.0 * z)
        / 92160.0;
    z + g1 / nu + g2 / nu.powi(2) + g3 / nu.powi(3) + g4 / nu.powi(4)
}

/// Mean and standard error of the mean of `x` (NaN with fewer than 2).
fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.len() < 2 {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n;
    let s2 = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (s2 / n).sqrt())
}

/// The twins' moments compared: (ln variance ratio, its SE, mean difference, its SE,
/// runs), or none when a run's channel does not vary (no ln-ratio can be taken).
type Moments = (f64, f64, f64, f64, usize);

/// Channel `ch` of a nonlinear cell's completed runs `a` and its twin's `b`, by
/// replicate.
struct Twins<'a, 'b> {
    d: &'b DepartureData<'a>,
    a: BTreeMap<u64, &'a RunSummary>,
    b: BTreeMap<u64, &'a RunSummary>,
    ch: &'b str,
}

impl Twins<'_, '_> {
    /// (mean, variance) of the channel in run `r`.
    fn stat(&self, r: &RunSummary) -> Option<(f64, f64)> {
        r.stats.get(self.ch).copied()
    }

    /// Paired (common random numbers): the per-replicate ln variance ratios and mean
    /// differences, the runs both cells completed.
    fn paired_moments(&self) -> Option<Moments> {
        let (d, a, b) = (self.d, &self.a, &self.b);
        let stat = |r: &RunSummary| self.stat(r);
        let pairs: Vec<((f64, f64), (f64, f64))> = a
            .iter()
            .filter_map(|(rep, ra)| Some((stat(ra)?, stat(b.get(rep)?)?)))
            .collect();
        if !pairs
            .iter()
            .all(|(x, y)| varies(x.1, x.0, d.n_samples) && varies(y.1, y.0, d.n_samples))
        {
            return None;
        }
        let lv: Vec<f64> = pairs.iter().map(|(x, y)| (x.1 / y.1).ln()).collect();
        let dm: Vec<f64> = pairs.iter().map(|(x, y)| x.0 - y.0).collect();
        let (l, ls) = mean_se(&lv);
        let (m, ms) = mean_se(&dm);
        Some((l, ls, m, ms, pairs.len()))
    }

    /// Independent cells: each cell's mean ln variance and mean, their differences with
    /// the SEs combined, n the smaller cell's runs.
    fn unpaired_moments(&self) -> Option<Moments> {
        let (d, a, b) = (self.d, &self.a, &self.b);
        let stat = |r: &RunSummary| self.stat(r);
        let col = |c: &BTreeMap<u64, &RunSummary>, f: fn((f64, f64)) -> f64| -> Vec<f64> {
            c.values().filter_map(|r| stat(r)).map(f).collect()
        };
        if !a
            .values()
            .chain(b.values())
            .filter_map(|r| stat(r))
            .all(|s| varies(s.1, s.0, d.n_samples))
        {
            return None;
        }
        let (la, lsa) = mean_se(&col(a, |s| s.1.ln()));
        let (lb, lsb) = mean_se(&col(b, |s| s.1.ln()));
        let (ma, msa) = mean_se(&col(a, |s| s.0));
        let (mb, msb) = mean_se(&col(b, |s| s.0));
        Some((
            la - lb,
            lsa.hypot(lsb),
            ma - mb,
            msa.hypot(msb),
            a.len().min(b.len()),
        ))
    }
}

/// The mean PSD of `ch` over the replicates `reps` of `cell` (none without any).
fn mean_psd(d: &DepartureData, reps: Vec<u64>, cell: u64, ch: &str) -> Option<Vec<f64>> {
    let mut sum: Vec<f64> = vec![];
    let mut k = 0usize;
    for rep in reps {
        let Some(p) = d.psd.get(&(rep * d.n_cells + cell, ch.to_string())) else {
            continue;
        };
        if sum.is_empty() {
            sum = vec![0.0; p.len()];
        }
        for (s, v) in sum.iter_mut().zip(p) {
            *s += v;
        }
        k += 1;
    }
    (k > 0).then(|| sum.into_iter().map(|s| s / k as f64).collect())
}

fn departure(d: &DepartureData, nl: u64, lin: u64, ch: &str) -> Option<Departure> {
    let twins = Twins {
        d,
        a: completed_by_replicate(d, nl),
        b: completed_by_replicate(d, lin),
        ch,
    };
    let (lvr, lvr_se, md, md_se, n) = if d.common_random_numbers {
        twins.paired_moments()?
    } else {
        twins.unpaired_moments()?
    };
    let (a, b) = (twins.a, twins.b);
    // Paired: the PSDs of the replicates both cells completed; else each cell's own.
    let reps = |own: &BTreeMap<u64, &RunSummary>, other: &BTreeMap<u64, &RunSummary>| -> Vec<u64> {
        own.keys()
            .copied()
            .filter(|r| !d.common_random_numbers || other.contains_key(r))
            .collect()
    };
    let pn = mean_psd(d, reps(&a, &b), nl, ch)?;
    let pl = mean_psd(d, reps(&b, &a), lin, ch)?;
    let nb = pn.len().min(pl.len()).min(d.freqs.len());
    let ratios: Vec<(usize, f64)> = (2..nb.saturating_sub(1))
        .filter(|&j| pn[j] > 0.0 && pl[j] > 0.0)
        .map(|j| (j, (pn[j] / pl[j]).ln()))
        .collect();
    let (psd_log_bias, max) = if ratios.is_empty() {
        (f64::NAN, None)
    } else {
        (
            ratios.iter().map(|r| r.1).sum::<f64>() / ratios.len() as f64,
            ratios.iter().max_by(|x, y| x.1.abs().total_cmp(&y.1.abs())),
        )
    };
    Some(Departure {
        nonlinear_cell: nl,
        linear_cell: lin,
        channel: ch.to_string(),
        paired: d.common_random_numbers,
        n,
        log_variance_ratio: lvr,
        log_variance_ratio_se: lvr_se,
        mean_difference: md,
        mean_difference_se: md_se,
        psd_log_bias,
        psd_max_abs_log_ratio: max.map_or(f64::NAN, |m| m.1.abs()),
        psd_max_at_hz: max.map_or(f64::NAN, |m| d.freqs[m.0]),
        significant: {
            // Student's t with n − 1 dof: the pairs', or (independent cells) that of
            // the smaller cell, the conservative choice.
            let t = t99(n as f64 - 1.0);
            lvr.abs() > t * lvr_se || md.abs() > t * md_se
        },
        psd_nonlinear: pn,
        psd_linear: pl,
    })
}

#[cfg(test)]
mod tests {
    /// t₉₉ against tabulated two-sided 99 % quantiles of Student's t (ν = 5, 15, 30, 120:
    /// 4.0321, 2.9467, 2.7500, 2.6174).
    #[test]
    fn table_val_t99() {
        for (nu, want) in [
            (5.0, 4.0321),
            (15.0, 2.9467),
            (30.0, 2.7500),
            (120.0, 2.6174),
        ] {
            let got = super::t99(nu);
            assert!((got / want - 1.0).abs() < 2e-3, "ν {nu}: {got} vs {want}");
        }
        assert!(super::t99(2.0).is_nan());
    }
}
