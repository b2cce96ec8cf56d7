//! The report's per-step pages: the gust intensity a per-step (historical) set-up
//! really flies through against its step or minimum step, with the prediction as a
//! curve and the nominal Dryden σ² as a line, and the "historical set-up" table (cell,
//! integrator, step / min_step, effective σ² ratio, verdict).

use super::text::{esc, fmt};
use crate::analysis::{Analysis, VerdictKind};
use crate::error::Result;
use crate::plot::{plot_err, FONT};
use crate::sim::NoiseMode;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One per-step cell, over its three gust axes.
#[derive(Debug, Clone)]
pub struct PerStepRow {
    /// Cell.
    pub cell_index: u64,
    /// Integrator name.
    pub integrator: String,
    /// Noise mode name.
    pub noise: String,
    /// The step [s] (fixed-step runs) or the minimum step [s] (adaptive).
    pub step_s: f64,
    /// Whether `step_s` is a fixed step.
    pub fixed: bool,
    /// Observed mean square / σ², per axis u, v, w.
    pub observed: [f64; 3],
    /// Predicted mean square / σ², per axis.
    pub predicted: [f64; 3],
    /// The verdict over the three axes: PASS, FAIL, or with "(informative)".
    pub verdict: String,
}

/// The per-step cells of `a` that have a prediction.
pub fn per_step_rows(a: &Analysis) -> Vec<PerStepRow> {
    let mut rows = vec![];
    for cell in a.cells.iter().filter(|c| c.noise != NoiseMode::Held) {
        let gusts: Vec<_> = a
            .results
            .iter()
            .filter(|r| r.cell_index == cell.cell_index && r.kind == VerdictKind::Gust)
            .filter(|r| r.variance_ratio_predicted.is_finite())
            .collect();
        if gusts.len() != 3 {
            continue;
        }
        let pass = gusts
            .iter()
            .all(|r| r.verdict.as_ref().is_some_and(|v| v.pass));
        let informative = gusts.iter().any(|r| r.informative);
        let fixed = cell.step_s.is_finite();
        rows.push(PerStepRow {
            cell_index: cell.cell_index,
            integrator: cell.integrator.name().to_string(),
            noise: cell.noise.name().to_string(),
            step_s: if fixed { cell.step_s } else { cell.min_step_s },
            fixed,
            observed: std::array::from_fn(|i| gusts[i].variance_ratio_observed),
            predicted: std::array::from_fn(|i| gusts[i].variance_ratio_predicted),
            verdict: format!(
                "{}{}",
                if pass { "PASS" } else { "FAIL" },
                if informative { " (informative)" } else { "" }
            ),
        });
    }
    rows
}

/// Mean square / σ² against step (fixed) or minimum step (adaptive), log–log: the
/// observed points per axis, the prediction as a curve per group, σ² as a line.
pub fn per_step_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    name: &str,
    rows: &[PerStepRow],
) -> Result<()> {
    root.fill(&WHITE).map_err(plot_err)?;
    let xs: Vec<f64> = rows.iter().map(|r| r.step_s).filter(|x| *x > 0.0).collect();
    let ys: Vec<f64> = rows
        .iter()
        .flat_map(|r| r.observed.into_iter().chain(r.predicted))
        .filter(|y| crate::plot::positive(*y))
        .collect();
    let (x0, x1) = bounds(&xs, 1.0);
    let (y0, _) = bounds(&ys, 1.0);
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("{name}: per-step gust intensity vs step / min_step (nominal σ² = 1)"),
            (FONT, 17),
        )
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..2.0).log_scale())
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("step (fixed) or min_step (adaptive) [s]")
        .y_desc("gust mean square / σ²")
        .x_label_formatter(&|x| format!("{x:.3}"))
        .y_label_formatter(&|y| format!("{y:.3}"))
        .label_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    chart
        .draw_series(LineSeries::new(
            [(x0, 1.0), (x1, 1.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(plot_err)?
        .label("nominal Dryden σ²")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK));
    let colours = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
    ];
    for (a, (c, g)) in colours.into_iter().zip(["ug", "vg", "wg"]).enumerate() {
        for fixed in [true, false] {
            let mut pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.fixed == fixed && r.predicted[a] > 0.0)
                .map(|r| (r.step_s, r.predicted[a]))
                .collect();
            pts.sort_by(|p, q| p.0.total_cmp(&q.0));
            let style = c.stroke_width(if fixed { 2 } else { 1 });
            let s = chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(plot_err)?;
            if fixed {
                s.label(format!("{g} predicted (thin: adaptive)"))
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], c));
            }
        }
        let obs = rows
            .iter()
            .filter(|r| r.observed[a] > 0.0)
            .map(|r| Circle::new((r.step_s, r.observed[a]), 4, c.filled()));
        chart.draw_series(obs).map_err(plot_err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::MiddleRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

/// A log axis's bounds around `v` (with `fallback` when empty): a factor 1.5 margin.
fn bounds(v: &[f64], fallback: f64) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(0.0f64, f64::max);
    if lo.is_finite() && hi > 0.0 {
        (lo / 1.5, hi * 1.5)
    } else {
        (fallback / 10.0, fallback * 10.0)
    }
}

/// The "historical set-up" table.
pub fn per_step_table(rows: &[PerStepRow]) -> String {
    let mut h = String::from(
        "<h2>Historical set-up: per-step noise</h2>\n<p>The white noise changes at every accepted integrator step: the gusts' intensity is set by the steps, not by the spectrum. Effective σ² ratio = the gust mean square over the nominal Dryden σ² (observed / predicted, per axis u, v, w). Fixed steps are judged against the per-step process's exact theory; variable steps against each run's own prediction over its steps, informatively (an adaptive controller's steps depend on the samples they hold).</p>\n<table><tr><th>cell</th><th>integrator</th><th>noise</th><th>step / min_step [s]</th><th>effective σ² ratio u</th><th>v</th><th>w</th><th>verdict</th></tr>\n",
    );
    for r in rows {
        let cls = if r.verdict.starts_with("PASS") {
            "pass"
        } else {
            "fail"
        };
        let ratio = |a: usize| format!("{} / {}", fmt(r.observed[a]), fmt(r.predicted[a]));
        h.push_str(&format!(
            "<tr><td>{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{} ({})</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{cls}\">{}</td></tr>\n",
            r.cell_index,
            esc(&r.integrator),
            esc(&r.noise),
            fmt(r.step_s),
            if r.fixed { "step" } else { "min_step" },
            ratio(0),
            ratio(1),
            ratio(2),
            esc(&r.verdict)
        ));
    }
    h.push_str("</table>\n");
    h
}
