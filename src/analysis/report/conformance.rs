//! The report's conformance table (issue 21): per generator × sample time × airspeed,
//! the gust verdicts and their deviations — which discrete Dryden forms reproduce the
//! Dryden spectrum and where each breaks (docs/generators.md). Shown when the campaign
//! varies the filter or the noise.

use super::text::{esc, fmt};
use crate::analysis::{Analysis, ChannelResult, VerdictKind};
use crate::sim::NoiseMode;

/// One gust channel of one cell.
#[derive(Debug, Clone)]
pub struct ConformanceRow {
    /// Cell.
    pub cell_index: u64,
    /// Generator: the filter, or `filter + noise` when the noise is not held.
    pub generator: String,
    /// Sample time [s]: noise_dt (held noise), the fixed step (per-step noise).
    pub dt_s: f64,
    /// Design airspeed [m/s].
    pub speed_mps: f64,
    /// Channel.
    pub channel: String,
    /// Observed mean square / σ².
    pub ms_over_sigma2: f64,
    /// Deviations tested: variance ratio − 1, log-bias, the worst sub-band log-bias
    /// (largest |·|) and its name; NaN / empty where not computed.
    pub variance_dev: f64,
    /// See `variance_dev`.
    pub log_bias: f64,
    /// See `variance_dev`.
    pub worst_sub: (String, f64),
    /// PASS, FAIL, or the reason there is no verdict.
    pub verdict: String,
}

/// Does the campaign vary the filter or the noise (the table's condition)?
pub fn shown(a: &Analysis) -> bool {
    let first = match a.cells.first() {
        Some(c) => c,
        None => return false,
    };
    a.cells
        .iter()
        .any(|c| c.filter != first.filter || c.noise != first.noise)
}

fn check(r: &ChannelResult, name: &str) -> f64 {
    r.verdict.as_ref().map_or(f64::NAN, |v| v.value(name))
}

/// The rows, cell by cell, gust channels u, v, w.
pub fn rows(a: &Analysis) -> Vec<ConformanceRow> {
    let mut out = vec![];
    for cell in &a.cells {
        let held = cell.noise == NoiseMode::Held;
        let generator = if held {
            cell.filter.name().to_string()
        } else {
            format!("{} + {} noise", cell.filter.name(), cell.noise.name())
        };
        let dt_s = if held { cell.noise_dt_s } else { cell.step_s };
        for r in a
            .results
            .iter()
            .filter(|r| r.cell_index == cell.cell_index && r.kind == VerdictKind::Gust)
        {
            let worst_sub = r
                .verdict
                .as_ref()
                .and_then(|v| v.worst_sub_band())
                .map_or((String::new(), f64::NAN), |c| {
                    (c.name.trim_start_matches("log_bias_").to_string(), c.value)
                });
            let verdict = match &r.verdict {
                Some(v) if v.pass => "PASS".to_string(),
                Some(_) => "FAIL".to_string(),
                None => format!("n/a: {}", r.note),
            };
            out.push(ConformanceRow {
                cell_index: cell.cell_index,
                generator: generator.clone(),
                dt_s,
                speed_mps: cell.speed_mps,
                channel: r.channel.clone(),
                ms_over_sigma2: r.variance_ratio_observed,
                variance_dev: check(r, "variance_ratio"),
                log_bias: check(r, "log_bias"),
                worst_sub,
                verdict,
            });
        }
    }
    out
}

/// The HTML table (with its explanation).
pub fn table(rows: &[ConformanceRow]) -> String {
    let mut h = String::from(
        "<h2>Conformance of the generators</h2>\n<p>Each generator judged against Dryden theory as it is sampled: the discrete forms (<code>discrete</code>, <code>hdbk-1797-discrete</code>, <code>jsbsim-tustin</code>, <code>forward-euler</code>) as exact samples of the continuous process, held noise as the ZOH-driven filters, per-step noise against its own per-step process (its intensity follows the step: mean square / σ² shows how far from σ² it lands). Deviations: variance ratio − 1, log-bias over the test band, the worst of the four sub-bands (largest |log-bias|). Forms and sources: docs/generators.md.</p>\n<table><tr><th>cell</th><th>generator</th><th>dt [s]</th><th>V [m/s]</th><th>channel</th><th>mean square / σ²</th><th>variance ratio − 1</th><th>log-bias</th><th>worst sub-band</th><th>verdict</th></tr>\n",
    );
    for r in rows {
        let class = match r.verdict.as_str() {
            "PASS" => "pass",
            "FAIL" => "fail",
            _ => "",
        };
        h.push_str(&format!(
            "<tr><td>{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{} {}</td><td class=\"l {class}\">{}</td></tr>\n",
            r.cell_index,
            esc(&r.generator),
            r.dt_s,
            r.speed_mps,
            esc(&r.channel),
            fmt(r.ms_over_sigma2),
            fmt(r.variance_dev),
            fmt(r.log_bias),
            esc(&r.worst_sub.0),
            fmt(r.worst_sub.1),
            esc(&r.verdict),
        ));
    }
    h.push_str("</table>\n");
    h
}

/// The table as Markdown (for docs/results.md and the terminal).
pub fn markdown(rows: &[ConformanceRow]) -> String {
    let mut s = String::from("| generator | dt [s] | V [m/s] | channel | ms/σ² | var − 1 | log-bias | worst sub-band | verdict |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.3} | {:+.3} | {:+.3} | {} {:+.3} | {} |\n",
            r.generator,
            r.dt_s,
            r.speed_mps,
            r.channel,
            r.ms_over_sigma2,
            r.variance_dev,
            r.log_bias,
            r.worst_sub.0,
            r.worst_sub.1,
            r.verdict
        ));
    }
    s
}

/// When [`shown`]: append the table to the report's HTML `h` and write it as
/// `conformance.md` into `out`; returns that file.
pub fn section(
    a: &Analysis,
    out: &std::path::Path,
    h: &mut String,
) -> crate::error::Result<Option<std::path::PathBuf>> {
    if !shown(a) {
        return Ok(None);
    }
    let rows = rows(a);
    h.push_str(&table(&rows));
    let p = out.join("conformance.md");
    crate::dataset::parquet::write_atomic(&p, markdown(&rows).as_bytes())?;
    Ok(Some(p))
}
