//! The `stats/` tables `analyze` writes: `verdicts.parquet` (one row per cell ×
//! channel × statistic), `ensemble_psd.parquet` (cell × channel × bin) and
//! `departures.parquet` (nonlinear cell × its linear twin × response channel).

use crate::analysis::Analysis;
use crate::dataset::table::{Col, Table};
use crate::error::Result;
use std::path::Path;

/// Write `verdicts.parquet` (one row per cell × channel × check) and
/// `ensemble_psd.parquet` into `stats_dir` (a dataset's `stats/`, or `--stats-out`) (cell, channel, frequency, mean PSD, band, theory).
pub fn write_stats(stats_dir: &Path, a: &Analysis) -> Result<()> {
    let mut t = Table::default();
    let mut kind = vec![];
    let mut gating: Vec<String> = vec![];
    let (mut cell, mut ch, mut name, mut val, mut se, mut lim, mut pass, mut nr, mut ne) = (
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
    );
    for r in &a.results {
        if let Some(v) = &r.verdict {
            for c in v
                .checks
                .iter()
                .chain(std::iter::once(&crate::stats::ensemble::Check {
                    name: "overall".into(),
                    value: f64::NAN,
                    se: f64::NAN,
                    limit: f64::NAN,
                    pass: v.pass,
                }))
            {
                cell.push(r.cell_index);
                ch.push(r.channel.clone());
                kind.push(r.kind.name().to_string());
                name.push(c.name.clone());
                val.push(c.value);
                se.push(c.se);
                lim.push(c.limit);
                pass.push(if c.pass { "pass" } else { "fail" }.to_string());
                nr.push(r.n_runs as u64);
                ne.push(r.n_excluded as u64);
                let always = a
                    .cells
                    .get(r.cell_index as usize)
                    .is_some_and(crate::analysis::response_always_gated);
                let gates = !r.informative
                    && (r.kind == crate::analysis::VerdictKind::Gust || a.response_gated || always);
                gating.push(if gates { "yes" } else { "no" }.to_string());
            }
            // Informative (never gating): the realised and the predicted intensity
            // against the nominal σ², the "effective σ² ratio" of the set-up.
            let info = [
                ("effective_sigma2_ratio", r.variance_ratio_observed),
                (
                    "effective_sigma2_ratio_predicted",
                    r.variance_ratio_predicted,
                ),
                // von Kármán: the rational fit's largest |ln(filter/exact)| on the bins.
                ("spectrum_fit_max_abs_log", r.spectrum_fit_max_abs_log),
            ];
            for (n, value) in info.into_iter().filter(|(_, v)| v.is_finite()) {
                cell.push(r.cell_index);
                ch.push(r.channel.clone());
                kind.push(r.kind.name().to_string());
                name.push(n.to_string());
                val.push(value);
                se.push(f64::NAN);
                lim.push(f64::NAN);
                pass.push("info".to_string());
                nr.push(r.n_runs as u64);
                ne.push(r.n_excluded as u64);
                gating.push("no".to_string());
            }
        }
    }
    t.push("cell_index", Col::U64(cell));
    t.push("channel", Col::Str(ch));
    t.push("kind", Col::Str(kind));
    t.push("statistic", Col::Str(name));
    t.push("value", Col::F64(val));
    t.push("se", Col::F64(se));
    t.push("limit", Col::F64(lim));
    t.push("verdict", Col::Str(pass));
    t.push("n_runs", Col::U64(nr));
    t.push("n_excluded", Col::U64(ne));
    t.push("gating", Col::Str(gating));
    let (schema, batch) = t.batch()?;
    super::parquet::write_batches(&stats_dir.join("verdicts.parquet"), schema, &[batch], &[])?;
    let mut t = Table::default();
    let (mut cell, mut ch, mut f, mut pm, mut lo, mut hi, mut th) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut cont = vec![];
    let mut kind = vec![];
    for r in &a.results {
        // Channels judged on their moments only have no spectral rows.
        if let Some(v) = r.verdict.as_ref().filter(|v| !v.psd_mean.is_empty()) {
            for (j, fr) in a.frequencies_hz.iter().enumerate() {
                cell.push(r.cell_index);
                ch.push(r.channel.clone());
                kind.push(r.kind.name().to_string());
                f.push(*fr);
                pm.push(v.psd_mean[j]);
                lo.push(v.band_lo * r.expected[j]);
                hi.push(v.band_hi * r.expected[j]);
                th.push(r.expected[j]);
                cont.push(r.continuous.get(j).copied().unwrap_or(f64::NAN));
            }
        }
    }
    t.push("cell_index", Col::U64(cell));
    t.push("channel", Col::Str(ch));
    t.push("kind", Col::Str(kind));
    t.push("frequency_hz", Col::F64(f));
    t.push("psd_mean", Col::F64(pm));
    t.push("band99_lo", Col::F64(lo));
    t.push("band99_hi", Col::F64(hi));
    t.push("psd_expected", Col::F64(th));
    t.push("psd_continuous", Col::F64(cont));
    let (schema, batch) = t.batch()?;
    super::parquet::write_batches(
        &stats_dir.join("ensemble_psd.parquet"),
        schema,
        &[batch],
        &[],
    )?;
    write_departures(stats_dir, a)
}

/// `departures.parquet`: each nonlinear cell's departure from its linear twin per
/// response channel ([`crate::analysis::departure`]; no rows without twins).
fn write_departures(stats_dir: &Path, a: &Analysis) -> Result<()> {
    let d = &a.departures;
    let f = |g: fn(&crate::analysis::departure::Departure) -> f64| d.iter().map(g).collect();
    let mut t = Table::default();
    t.push(
        "nonlinear_cell",
        Col::U64(d.iter().map(|x| x.nonlinear_cell).collect()),
    );
    t.push(
        "linear_cell",
        Col::U64(d.iter().map(|x| x.linear_cell).collect()),
    );
    t.push(
        "channel",
        Col::Str(d.iter().map(|x| x.channel.clone()).collect()),
    );
    t.push(
        "paired",
        Col::Str(
            d.iter()
                .map(|x| if x.paired { "yes" } else { "no" }.to_string())
                .collect(),
        ),
    );
    t.push("n", Col::U64(d.iter().map(|x| x.n as u64).collect()));
    t.push("log_variance_ratio", Col::F64(f(|x| x.log_variance_ratio)));
    t.push(
        "log_variance_ratio_se",
        Col::F64(f(|x| x.log_variance_ratio_se)),
    );
    t.push("mean_difference", Col::F64(f(|x| x.mean_difference)));
    t.push("mean_difference_se", Col::F64(f(|x| x.mean_difference_se)));
    t.push("psd_log_bias", Col::F64(f(|x| x.psd_log_bias)));
    t.push(
        "psd_max_abs_log_ratio",
        Col::F64(f(|x| x.psd_max_abs_log_ratio)),
    );
    t.push("psd_max_at_hz", Col::F64(f(|x| x.psd_max_at_hz)));
    t.push(
        "significant",
        Col::Str(
            d.iter()
                .map(|x| if x.significant { "yes" } else { "no" }.to_string())
                .collect(),
        ),
    );
    let (schema, batch) = t.batch()?;
    super::parquet::write_batches(&stats_dir.join("departures.parquet"), schema, &[batch], &[])?;
    Ok(())
}
