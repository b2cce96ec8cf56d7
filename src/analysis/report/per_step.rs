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

/// Mean square / σ² against the step, log–log: fixed-step cells (x = the step) and
/// adaptive cells (x = the minimum step) in panels of their own, so the two kinds of x
/// are never on one axis; in each the observed points per axis (a circle for per-step
/// noise, a triangle for per-step-scaled), the prediction as a curve, σ² as a line.
/// Cells at the same x (common random numbers: the same turbulence, other settings) are
/// drawn side by side, a few per cent apart, so none hides another.
pub fn per_step_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    name: &str,
    rows: &[PerStepRow],
) -> Result<()> {
    root.fill(&WHITE).map_err(plot_err)?;
    let (top, body) = root.split_vertically(34);
    top.draw(&Text::new(
        format!("{name}: per-step gust intensity (nominal σ² = 1)"),
        (10, 8),
        (FONT, 17).into_font(),
    ))
    .map_err(plot_err)?;
    let groups: Vec<(bool, Vec<&PerStepRow>)> = [true, false]
        .into_iter()
        .map(|fixed| {
            (
                fixed,
                rows.iter().filter(|r| r.fixed == fixed).collect::<Vec<_>>(),
            )
        })
        .filter(|(_, g)| !g.is_empty())
        .collect();
    let areas = body.split_evenly((1, groups.len().max(1)));
    let ys: Vec<f64> = rows
        .iter()
        .flat_map(|r| r.observed.into_iter().chain(r.predicted))
        .filter(|y| crate::plot::positive(*y))
        .collect();
    let (y0, _) = bounds(&ys, 1.0);
    for ((fixed, group), area) in groups.iter().zip(areas.iter()) {
        per_step_panel(area, *fixed, group, y0)?;
    }
    Ok(())
}

/// One panel of [`per_step_chart`]: the fixed-step or the adaptive cells.
fn per_step_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fixed: bool,
    rows: &[&PerStepRow],
    y0: f64,
) -> Result<()> {
    let xs: Vec<f64> = rows.iter().map(|r| r.step_s).filter(|x| *x > 0.0).collect();
    let (x0, x1) = bounds(&xs, 1.0);
    let (title, x_desc) = if fixed {
        ("fixed step", "step [s]")
    } else {
        ("adaptive steps", "min_step [s]")
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 15))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..2.0).log_scale())
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("gust mean square / σ²")
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&|x| tick(*x))
        .y_label_formatter(&|y| tick(*y))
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
    let shifted = side_by_side(rows);
    for (a, (c, g)) in colours.into_iter().zip(["ug", "vg", "wg"]).enumerate() {
        let mut pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.predicted[a] > 0.0)
            .map(|r| (r.step_s, r.predicted[a]))
            .collect();
        pts.sort_by(|p, q| p.0.total_cmp(&q.0));
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(plot_err)?
            .label(format!(
                "{g} predicted; observed: ● per-step, ▲ per-step-scaled"
            ))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], c.stroke_width(2)));
        for (r, x) in rows.iter().zip(&shifted) {
            if r.observed[a] > 0.0 {
                let p = (*x, r.observed[a]);
                if r.noise == NoiseMode::PerStepScaled.name() {
                    chart
                        .draw_series(std::iter::once(TriangleMarker::new(p, 6, c.filled())))
                        .map_err(plot_err)?;
                } else {
                    chart
                        .draw_series(std::iter::once(Circle::new(p, 4, c.filled())))
                        .map_err(plot_err)?;
                }
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FONT, 12))
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

/// The x of each row's points: the step, spread by 4 % a neighbour where several cells
/// share it (centred on the true x).
fn side_by_side(rows: &[&PerStepRow]) -> Vec<f64> {
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            let same: Vec<usize> = (0..rows.len())
                .filter(|&j| rows[j].step_s == r.step_s)
                .collect();
            let k = same.iter().position(|&j| j == i).unwrap_or(0) as f64;
            r.step_s * 1.04f64.powf(k - (same.len() as f64 - 1.0) / 2.0)
        })
        .collect()
}

/// A log axis' tick label: three significant digits, no trailing zeros.
fn tick(x: f64) -> String {
    if !(x.is_finite() && x > 0.0) {
        return String::new();
    }
    let digits = (2 - x.log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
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

#[cfg(test)]
mod tests {
    /// Tick labels of a log axis: 3 significant digits, no trailing zeros.
    #[test]
    fn tick_labels() {
        assert_eq!(super::tick(0.005), "0.005");
        assert_eq!(super::tick(0.0125), "0.0125");
        assert_eq!(super::tick(0.1), "0.1");
        assert_eq!(super::tick(2.0), "2");
        assert_eq!(super::tick(1.25), "1.25");
        assert_eq!(super::tick(f64::NAN), "");
    }
}
