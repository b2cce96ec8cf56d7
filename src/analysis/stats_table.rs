//! The `stats/` tables `analyze` writes: `verdicts.parquet` (one row per cell ×
//! channel × statistic), `ensemble_psd.parquet` (cell × channel × bin), `crossings.parquet`
//! (cell × gust channel × level or σ-bin) and
//! `departures.parquet` (nonlinear cell × its linear twin × response channel).

use crate::analysis::Analysis;
use crate::dataset::table::{Col, Table};
use crate::error::Result;
use arrow_array::RecordBatch;
use arrow_schema::SchemaRef;
use std::path::Path;

/// The `stats/` tables of `a` in memory, as `(file stem, schema, batch)`:
/// `verdicts` (one row per cell × channel × check), `ensemble_psd` (cell, channel,
/// frequency, mean PSD, band, theory), `crossings` (cell × gust channel × level or
/// σ-bin) and `departures` (what [`write_stats`] writes; the Python package hands them
/// over as Arrow).
pub fn stats_tables(a: &Analysis) -> Result<Vec<(&'static str, SchemaRef, RecordBatch)>> {
    let mut out = vec![];
    for (name, table) in [
        ("verdicts", verdicts_table(a)),
        ("ensemble_psd", ensemble_psd_table(a)),
        ("crossings", crossings_table(a)),
        ("departures", departures_table(a)),
    ] {
        let (schema, batch) = table.batch()?;
        out.push((name, schema, batch));
    }
    Ok(out)
}

/// Write `verdicts.parquet`, `ensemble_psd.parquet`, `crossings.parquet` and
/// `departures.parquet` ([`stats_tables`]) into `stats_dir` (a dataset's `stats/`, or `--stats-out`).
pub fn write_stats(stats_dir: &Path, a: &Analysis) -> Result<()> {
    for (name, schema, batch) in stats_tables(a)? {
        crate::dataset::parquet::write_batches(
            &stats_dir.join(format!("{name}.parquet")),
            schema,
            &[batch],
            &[],
        )?;
    }
    Ok(())
}

/// Every judged gust channel's levels and bins (`crossings.parquet`): expected against
/// observed up-crossings per run and fraction of samples per σ-bin.
fn crossings_table(a: &Analysis) -> Table {
    let (mut cell, mut ch, mut stat, mut lo, mut hi) = (vec![], vec![], vec![], vec![], vec![]);
    let (mut exp, mut obs, mut val, mut se, mut lim) = (vec![], vec![], vec![], vec![], vec![]);
    let mut verdict = vec![];
    for r in &a.results {
        let Some(cv) = &r.crossings else { continue };
        for l in &cv.levels {
            cell.push(r.cell_index);
            ch.push(r.channel.clone());
            stat.push(l.statistic.to_string());
            lo.push(l.level_sigma);
            hi.push(l.upper_sigma);
            exp.push(l.expected);
            obs.push(l.observed);
            val.push(l.value);
            se.push(l.se);
            lim.push(l.limit);
            verdict.push(
                match (l.judged, l.pass) {
                    (false, _) => "not_judged",
                    (true, true) => "pass",
                    (true, false) => "fail",
                }
                .to_string(),
            );
        }
    }
    let mut t = Table::default();
    t.push("cell_index", Col::U64(cell));
    t.push("channel", Col::Str(ch));
    t.push("statistic", Col::Str(stat));
    t.push("level_sigma", Col::F64(lo));
    t.push("upper_sigma", Col::F64(hi));
    t.push("expected", Col::F64(exp));
    t.push("observed", Col::F64(obs));
    t.push("value", Col::F64(val));
    t.push("se", Col::F64(se));
    t.push("limit", Col::F64(lim));
    t.push("verdict", Col::Str(verdict));
    t
}

/// The columns of `verdicts.parquet`, a row at a time.
#[derive(Default)]
struct VerdictRows {
    cell: Vec<u64>,
    channel: Vec<String>,
    kind: Vec<String>,
    statistic: Vec<String>,
    value: Vec<f64>,
    se: Vec<f64>,
    limit: Vec<f64>,
    verdict: Vec<String>,
    n_runs: Vec<u64>,
    n_excluded: Vec<u64>,
    gating: Vec<String>,
}

impl VerdictRows {
    /// One statistic of result `r`: (name, value, se, limit), its verdict, whether it
    /// gates.
    fn push(
        &mut self,
        r: &crate::analysis::ChannelResult,
        (name, value, se, limit): (&str, f64, f64, f64),
        verdict: &str,
        gates: bool,
    ) {
        self.cell.push(r.cell_index);
        self.channel.push(r.channel.clone());
        self.kind.push(r.kind.name().to_string());
        self.statistic.push(name.to_string());
        self.value.push(value);
        self.se.push(se);
        self.limit.push(limit);
        self.verdict.push(verdict.to_string());
        self.n_runs.push(r.n_runs as u64);
        self.n_excluded.push(r.n_excluded as u64);
        self.gating
            .push(if gates { "yes" } else { "no" }.to_string());
    }
}

/// Every judged channel's checks and overall verdict (gating or not), and its
/// informative figures.
fn verdicts_table(a: &Analysis) -> Table {
    let mut rows = VerdictRows::default();
    for r in &a.results {
        let Some(v) = &r.verdict else {
            continue;
        };
        let always = a
            .cells
            .get(r.cell_index as usize)
            .is_some_and(crate::analysis::response_always_gated);
        let gates = !r.informative
            && (r.kind == crate::analysis::VerdictKind::Gust || a.response_gated || always);
        let overall = crate::stats::ensemble::Check {
            name: "overall".into(),
            value: f64::NAN,
            se: f64::NAN,
            limit: f64::NAN,
            pass: v.pass,
        };
        for c in v.checks.iter().chain(std::iter::once(&overall)) {
            let verdict = if c.pass { "pass" } else { "fail" };
            rows.push(r, (&c.name, c.value, c.se, c.limit), verdict, gates);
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
            rows.push(r, (n, value, f64::NAN, f64::NAN), "info", false);
        }
    }
    let mut t = Table::default();
    t.push("cell_index", Col::U64(rows.cell));
    t.push("channel", Col::Str(rows.channel));
    t.push("kind", Col::Str(rows.kind));
    t.push("statistic", Col::Str(rows.statistic));
    t.push("value", Col::F64(rows.value));
    t.push("se", Col::F64(rows.se));
    t.push("limit", Col::F64(rows.limit));
    t.push("verdict", Col::Str(rows.verdict));
    t.push("n_runs", Col::U64(rows.n_runs));
    t.push("n_excluded", Col::U64(rows.n_excluded));
    t.push("gating", Col::Str(rows.gating));
    t
}

/// Every spectral verdict's ensemble-mean PSD, band, expected and continuous theory per
/// frequency (channels judged on their moments only have no rows).
fn ensemble_psd_table(a: &Analysis) -> Table {
    let mut t = Table::default();
    let (mut cell, mut ch, mut f, mut pm, mut lo, mut hi, mut th) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut cont = vec![];
    let mut kind = vec![];
    for r in &a.results {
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
    t
}

/// `departures.parquet`: each nonlinear cell's departure from its linear twin per
/// response channel ([`crate::analysis::departure`]; no rows without twins).
fn departures_table(a: &Analysis) -> Table {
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
    t
}
