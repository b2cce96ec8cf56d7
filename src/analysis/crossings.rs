//! A gust channel's level-crossing, maxima, moment and marginal-distribution verdicts
//! (issue 33; docs/design/crossings.md): the runs' `crossings/` rows against the exact
//! theory of the sampled process analyze already judges the spectrum against (its
//! autocovariance at lags 0, Δt, 2Δt), pushed into the channel's verdict so that they
//! gate as its PSD checks do.

use crate::dataset::reader::Dataset;
use crate::dataset::schema::ChannelCrossings;
use crate::error::{Error, Result};
use crate::stats::crossings::count::RecordCrossings;
use crate::stats::crossings::judge::{judge, CrossingVerdict, GaussTheory};
use crate::stats::ensemble::CellVerdict;
use std::collections::BTreeMap;

/// Every run's crossing statistics by (run, channel); None for datasets without
/// `crossings/` (format version 1).
pub type CrossingRows = Option<BTreeMap<(u64, String), ChannelCrossings>>;

/// Read the gusts' crossing rows of `ds`.
pub fn read(ds: &Dataset) -> Result<CrossingRows> {
    ds.crossings(&crate::sim::GUST_CHANNELS)
}

/// Judge channel `ch` of the completed runs `done` against the sampled process of
/// autocovariance `r` (lags 0, Δt, 2Δt at least) and mean 0, and add the checks to
/// `verdict`. None (nothing added) when the dataset has no crossing rows of the channel;
/// a dataset with rows for some of the runs only (mixed builds) or with levels that
/// differ between runs is refused.
pub fn judge_channel(
    rows: &CrossingRows,
    done: &[u64],
    ch: &str,
    r: &[f64],
    verdict: &mut CellVerdict,
) -> Result<Option<CrossingVerdict>> {
    let Some(rows) = rows else {
        return Ok(None);
    };
    let found: Vec<&ChannelCrossings> = done
        .iter()
        .filter_map(|k| rows.get(&(*k, ch.to_string())))
        .collect();
    if found.is_empty() || r.len() < 3 {
        return Ok(None);
    }
    let mixed = |what: String| Error::Content {
        path: None,
        what: format!("crossings/ of {ch}: {what} (a dataset written by different builds?)"),
    };
    if found.len() != done.len() {
        return Err(mixed(format!(
            "rows for {} of {} completed runs",
            found.len(),
            done.len()
        )));
    }
    let levels = &found[0].levels;
    if let Some(c) = found.iter().find(|c| {
        &c.levels != levels
            || c.up_crossings.len() != levels.len()
            || c.level_unit != found[0].level_unit
    }) {
        return Err(mixed(format!("levels {:?} and {:?}", levels, c.levels)));
    }
    let records: Vec<RecordCrossings> = found
        .iter()
        .map(|c| RecordCrossings {
            samples: c.samples,
            up_crossings: c.up_crossings.clone(),
            below: c.below.clone(),
            maxima: c.maxima,
            largest: c.largest,
            central_m3: c.central_m3,
            central_m4: c.central_m4,
        })
        .collect();
    let refs: Vec<&RecordCrossings> = records.iter().collect();
    let theory = GaussTheory {
        mean: found[0].mean,
        r0: r[0],
        r1: r[1],
        r2: r[2],
    };
    let Some(cv) = judge(&refs, levels, found[0].level_unit, &theory) else {
        return Ok(None);
    };
    for c in &cv.checks {
        verdict.pass &= c.pass;
        verdict.checks.push(c.clone());
    }
    Ok(Some(cv))
}
