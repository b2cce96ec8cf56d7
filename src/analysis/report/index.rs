//! The `index.html` of a report ([`super::report::write_report`]): the summary, the
//! cells and their varying factors, the verdict table (every check with its standard
//! error and limit), the departures and the pictures.

use super::text::{esc, fmt, value_text, Picture};
use super::Analysis;

/// The page's head and its summary: blocks, runs by status, the overall verdicts.
pub(super) fn head(a: &Analysis, h: &mut String) {
    h.push_str("<!doctype html>\n<html><head><meta charset=\"utf-8\">\n");
    h.push_str(&format!(
        "<title>beaver-mc report: {}</title>\n",
        esc(&a.name)
    ));
    h.push_str("<style>body{font-family:sans-serif;margin:1.5em;max-width:1400px}table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#eee}td.l{text-align:left}.pass{background:#e3f4e3}.fail{background:#f8d7d7}img{max-width:100%;border:1px solid #ddd;margin:6px 0}</style>\n</head><body>\n");
    h.push_str(&format!("<h1>beaver-mc report: {}</h1>\n", esc(&a.name)));
    h.push_str(&format!(
        "<p>Blocks committed: {}/{}. Runs by status: {}. Non-completed runs are excluded from every statistic and counted per cell.</p>\n",
        a.blocks[0],
        a.blocks[1],
        esc(&a
            .runs_by_status
            .iter()
            .map(|(k, v)| format!("{k}: {v}"))
            .collect::<Vec<_>>()
            .join(", "))
    ));
    h.push_str(&format!(
        "<p><b>Overall (gust channels{}): {}</b>. Aircraft response vs linear model: {}{}.</p>\n",
        if a.response_gated {
            " and response"
        } else {
            ""
        },
        if a.pass { "PASS" } else { "FAIL" },
        if a.pass_response { "PASS" } else { "FAIL" },
        if a.response_gated {
            ""
        } else {
            " (informative)"
        }
    ));
    if !a.response_gated {
        h.push_str("<p>The aircraft-response verdicts compare the nonlinear model with its linearisation at the trim; they are informative (not part of the overall verdict, <code>--gate-response</code> makes them count) because the nonlinear response departs from the linear one at second order in the turbulence: the excess power grows as σ² and shows first where a linear spectrum falls steeply (yaw rate at high frequency).</p>\n");
    }
}

/// The cells, the verdicts, the departures and the pictures, and the page's end.
pub(super) fn tables(
    a: &Analysis,
    factors: &[(String, Vec<serde_json::Value>)],
    pictures: &[Picture],
    h: &mut String,
) {
    h.push_str("<h2>Cells</h2>\n<table><tr><th>cell</th>");
    for (k, _) in factors {
        h.push_str(&format!("<th>{}</th>", esc(k)));
    }
    h.push_str("</tr>\n");
    for (i, c) in a.cells.iter().enumerate() {
        h.push_str(&format!("<tr><td>{}</td>", c.cell_index));
        for (_, vs) in factors {
            h.push_str(&format!("<td class=l>{}</td>", esc(&value_text(&vs[i]))));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n<h2>Verdicts</h2>\n<p>Each statistic: value, standard error, limit max(3.26·SE, tolerance) (docs/design/turbulence.md §3.1); coverage: fraction of band bins inside the per-bin 99 % χ² band.</p>\n");
    verdicts(a, h);
    if !a.departures.is_empty() {
        h.push_str(&super::departure::departure_table(a));
    }
    h.push_str("<h2>Pictures</h2>\n");
    for (stem, cap) in pictures {
        h.push_str(&format!(
            "<h3>{}</h3>\n<a href=\"{stem}.png\"><img src=\"{stem}.svg\" alt=\"{}\"></a>\n",
            esc(cap),
            esc(cap)
        ));
    }
    h.push_str("</body></html>\n");
}

/// The names of every check any verdict made, in the order they first appear.
fn check_names(a: &Analysis) -> Vec<String> {
    let mut v: Vec<String> = vec![];
    for r in &a.results {
        if let Some(vd) = &r.verdict {
            for c in &vd.checks {
                if !v.contains(&c.name) {
                    v.push(c.name.clone());
                }
            }
        }
    }
    v
}

/// The verdict table: a row per judged channel, a column per check.
fn verdicts(a: &Analysis, h: &mut String) {
    let names = check_names(a);
    h.push_str(
        "<table><tr><th>cell</th><th>channel</th><th>kind</th><th>runs</th><th>excluded</th>",
    );
    for n in &names {
        h.push_str(&format!("<th>{}</th>", esc(n)));
    }
    h.push_str("<th>verdict</th></tr>\n");
    for r in &a.results {
        h.push_str(&format!(
            "<tr><td>{}</td><td class=l>{}</td><td class=l>{}</td><td>{}</td><td>{}</td>",
            r.cell_index,
            esc(&r.channel),
            esc(r.kind.name()),
            r.n_runs,
            r.n_excluded
        ));
        match &r.verdict {
            Some(v) => {
                for n in &names {
                    match v.checks.iter().find(|c| &c.name == n) {
                        Some(c) => {
                            let cls = if c.pass { "pass" } else { "fail" };
                            let se = if c.se.is_finite() {
                                format!(" ± {:.4}", c.se)
                            } else {
                                String::new()
                            };
                            h.push_str(&format!(
                                "<td class={cls} title=\"limit {:.4}\">{}{se}</td>",
                                c.limit,
                                fmt(c.value)
                            ));
                        }
                        None => h.push_str("<td></td>"),
                    }
                }
                let cls = if v.pass { "pass" } else { "fail" };
                h.push_str(&format!(
                    "<td class={cls}>{}</td></tr>\n",
                    if v.pass { "PASS" } else { "FAIL" }
                ));
            }
            None => h.push_str(&format!(
                "<td class=l colspan={}>n/a: {} (mean square / σ² = {})</td></tr>\n",
                names.len() + 1,
                esc(&r.note),
                fmt(r.variance_ratio_observed)
            )),
        }
    }
    h.push_str("</table>\n");
}
