//! Beyond the spectrum: level crossings, maxima, third and fourth moments and the
//! marginal distribution of a sampled stationary Gaussian process, judged by exact
//! theory (docs/design/crossings.md): the normal and bivariate normal CDFs (`normal`),
//! the expected rates (`rates`), one record's counts (`count`), the ensemble verdicts
//! (`judge`).

pub mod count;
pub mod judge;
pub mod normal;
pub mod rates;

/// The default level grid in units of the theoretical σ about the theoretical mean:
/// −4 … +4 in steps of 0.5.
pub fn default_levels_sigma() -> Vec<f64> {
    (-8..=8).map(|k| k as f64 * 0.5).collect()
}

#[cfg(test)]
mod tests;
