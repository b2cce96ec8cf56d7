//! The report's gust mean square / σ² charts ([`super::report::write_report`]): one
//! panel per axis (u, v, w), the values of one varying factor along x, a line per
//! combination of the other varying factors, ±3.26·SE bars where theory applies, the
//! ±3 % band about 1 shaded; a log axis when the values span more than a decade.

use super::text::value_text;
use super::Analysis;
use crate::error::Result;
use crate::plot::{draw_legend, plot_err, FONT};
use crate::sim::GUST_CHANNELS as GUSTS;
use crate::stats::ensemble::Z_ACCEPT;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;

/// (observed mean square / σ², its standard error) by (cell, gust axis).
type Points = BTreeMap<(u64, usize), (f64, f64)>;

/// Per cell and gust axis: (mean square / σ², its SE).
fn variance_points(a: &Analysis) -> Points {
    let mut m = BTreeMap::new();
    for r in &a.results {
        let Some(ax) = GUSTS.iter().position(|g| *g == r.channel) else {
            continue;
        };
        let se = r
            .verdict
            .as_ref()
            .and_then(|v| v.checks.iter().find(|c| c.name == "variance_ratio"))
            .map_or(f64::NAN, |c| c.se);
        m.insert((r.cell_index, ax), (r.variance_ratio_observed, se));
    }
    m
}

/// The distinct values of the factor: numbers in numeric order, anything else (n/a,
/// names) after them in order of appearance.
fn categories(values: &[serde_json::Value]) -> Vec<serde_json::Value> {
    let mut cats: Vec<serde_json::Value> = vec![];
    for v in values {
        if !cats.contains(v) {
            cats.push(v.clone());
        }
    }
    cats.sort_by(|x, y| match (x.as_f64(), y.as_f64()) {
        (Some(a), Some(b)) => a.total_cmp(&b),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    cats
}

/// The cells grouped by the other varying factors ("k=v, …" → cell positions).
fn groups(
    n_cells: usize,
    others: &[(String, Vec<serde_json::Value>)],
) -> BTreeMap<String, Vec<usize>> {
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for i in 0..n_cells {
        let key = others
            .iter()
            .map(|(k, vs)| format!("{k}={}", value_text(&vs[i])))
            .collect::<Vec<_>>()
            .join(", ");
        groups.entry(key).or_default().push(i);
    }
    groups
}

/// The y axis: linear, or log10 when the values span more than a decade (per-step noise
/// next to held), and its range.
#[derive(Clone, Copy)]
struct YAxis {
    log: bool,
    floor: f64,
    y0: f64,
    y1: f64,
    pad: f64,
}

impl YAxis {
    fn of(pts: &Points) -> Self {
        let vals: Vec<f64> = pts
            .values()
            .map(|p| p.0)
            .filter(|x| x.is_finite() && *x > 0.0)
            .collect();
        let vmin = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let vmax = vals.iter().copied().fold(1.0, f64::max);
        let mut y = YAxis {
            log: vmin.is_finite() && vmin < 0.1 * vmax,
            floor: vmin / 3.0,
            y0: 0.0,
            y1: 0.0,
            pad: 0.0,
        };
        let mut ys: Vec<f64> = pts
            .values()
            .flat_map(|(r, se)| {
                let e = if se.is_finite() { Z_ACCEPT * se } else { 0.0 };
                [y.tr(r - e), y.tr(r + e)]
            })
            .filter(|x| x.is_finite())
            .chain([y.tr(0.97), y.tr(1.03)])
            .collect();
        ys.sort_by(f64::total_cmp);
        (y.y0, y.y1) = (ys[0], ys[ys.len() - 1]);
        y.pad = 0.08 * (y.y1 - y.y0).max(0.02);
        y
    }

    /// A value's position on the axis.
    fn tr(self, y: f64) -> f64 {
        if self.log {
            y.max(self.floor).log10()
        } else {
            y
        }
    }
}

/// One chart of the gust mean square / σ² against `factor` (cell values `values`), a
/// line per combination of the `others`.
pub(super) fn variance_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    a: &Analysis,
    factor: &str,
    values: &[serde_json::Value],
    others: &[(String, Vec<serde_json::Value>)],
) -> Result<()> {
    root.fill(&WHITE).map_err(plot_err)?;
    let cats = categories(values);
    let labels: Vec<String> = cats.iter().map(value_text).collect();
    let groups = groups(values.len(), others);
    let pts = variance_points(a);
    let y = YAxis::of(&pts);
    let (top, body) = root.split_vertically(30);
    top.draw(&Text::new(
        format!("{}: gust mean square / σ² vs {factor}", a.name),
        (10, 6),
        (FONT, 17).into_font(),
    ))
    .map_err(plot_err)?;
    let panels = body.split_evenly((1, 3));
    let n_cat = cats.len() as f64;
    for (ax, area) in panels.iter().enumerate() {
        let mut chart = ChartBuilder::on(area)
            .caption(GUSTS[ax], (FONT, 15))
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(52)
            .build_cartesian_2d(-0.5..n_cat - 0.5, (y.y0 - y.pad)..(y.y1 + y.pad))
            .map_err(plot_err)?;
        mesh(&mut chart, factor, &labels, y)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(-0.5, y.tr(0.97)), (n_cat - 0.5, y.tr(1.03))],
                RGBColor(0, 150, 0).mix(0.12).filled(),
            )))
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(
                vec![(-0.5, y.tr(1.0)), (n_cat - 0.5, y.tr(1.0))],
                RGBColor(0, 120, 0),
            ))
            .map_err(plot_err)?;
        for (gi, (gname, members)) in groups.iter().enumerate() {
            let off = if groups.len() > 1 {
                0.25 * (gi as f64 / (groups.len() - 1) as f64 - 0.5)
            } else {
                0.0
            };
            let line: Vec<(f64, f64, f64)> = {
                let mut line: Vec<(f64, f64, f64)> = members
                    .iter()
                    .filter_map(|&i| {
                        let x = cats.iter().position(|c| *c == values[i])? as f64 + off;
                        let (r, se) = *pts.get(&(a.cells[i].cell_index, ax))?;
                        r.is_finite().then_some((x, r, se))
                    })
                    .collect();
                line.sort_by(|p, q| p.0.total_cmp(&q.0));
                line
            };
            let label = (ax == 0 && !gname.is_empty()).then_some(gname.as_str());
            draw_group(&mut chart, &line, Palette99::pick(gi).to_rgba(), label, y)?;
        }
        if ax == 0 && groups.len() > 1 {
            draw_legend(&mut chart, SeriesLabelPosition::MiddleLeft)?;
        }
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The mesh of one panel: the factor's values as x labels, the y axis linear or log.
fn mesh<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    factor: &str,
    labels: &[String],
    y: YAxis,
) -> Result<()> {
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(labels.len() + 1)
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        })
        .x_desc(factor)
        .y_desc(if y.log {
            "mean square / σ² (log scale)"
        } else {
            "mean square / σ²"
        })
        .y_label_formatter(&|v| {
            if y.log {
                format!("{:.3}", 10f64.powf(*v))
            } else {
                format!("{v:.2}")
            }
        })
        .label_style((FONT, 11))
        .axis_desc_style((FONT, 12))
        .draw()
        .map_err(plot_err)
}

/// One group's line, points and ±3.26·SE bars (`line`: x, value, SE), labelled in the
/// legend when `label` is given.
fn draw_group<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    line: &[(f64, f64, f64)],
    colour: RGBAColor,
    label: Option<&str>,
    y: YAxis,
) -> Result<()> {
    let s = chart
        .draw_series(LineSeries::new(
            line.iter().map(|p| (p.0, y.tr(p.1))),
            colour.stroke_width(2),
        ))
        .map_err(plot_err)?;
    if let Some(l) = label {
        s.label(l.to_string()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
        });
    }
    chart
        .draw_series(
            line.iter()
                .map(|p| Circle::new((p.0, y.tr(p.1)), 3, colour.filled())),
        )
        .map_err(plot_err)?;
    chart
        .draw_series(line.iter().filter(|p| p.2.is_finite()).map(|p| {
            ErrorBar::new_vertical(
                p.0,
                y.tr(p.1 - Z_ACCEPT * p.2),
                y.tr(p.1),
                y.tr(p.1 + Z_ACCEPT * p.2),
                colour.stroke_width(1),
                6,
            )
        }))
        .map_err(plot_err)?;
    Ok(())
}
