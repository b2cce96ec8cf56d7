//! The report's linear-versus-nonlinear pages: per twin pair (a nonlinear cell and its
//! linear twin, [`super::departure`]) the two ensemble-mean PSDs of every response
//! channel drawn together over the linear theory with its 99 % band, and the table of
//! the departures.

use super::text::{esc, fmt};
use crate::analysis::departure::Departure;
use crate::analysis::{Analysis, ChannelResult, VerdictKind};
use crate::error::Result;
use crate::plot::{plot_err, FONT};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The twin pairs of `a`, in order: (nonlinear cell, linear cell).
pub fn pairs(a: &Analysis) -> Vec<(u64, u64)> {
    let mut p: Vec<(u64, u64)> = a
        .departures
        .iter()
        .map(|d| (d.nonlinear_cell, d.linear_cell))
        .collect();
    p.dedup();
    p
}

/// One panel: the linear theory (expected Welch estimate and its 99 % band, from the
/// linear cell's verdict), the linear and the nonlinear Monte-Carlo means.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    freqs: &[f64],
    d: &Departure,
    lin: Option<&ChannelResult>,
    legend: bool,
) -> Result<()> {
    let n = freqs
        .len()
        .min(d.psd_linear.len())
        .min(d.psd_nonlinear.len())
        .saturating_sub(1);
    if n < 4 {
        return Ok(());
    }
    // Bins 2 … N/2 − 1, as in the cells' PSD panels.
    let bins = crate::plot::Bins {
        freqs,
        js: (2..n).collect(),
    };
    let js = &bins.js;
    let theory = lin.and_then(|r| {
        let v = r.verdict.as_ref()?;
        (r.expected.len() > n).then_some((r, v))
    });
    let mut ys: Vec<f64> = js
        .iter()
        .flat_map(|&j| [d.psd_linear[j], d.psd_nonlinear[j]])
        .chain(theory.iter().flat_map(|(r, v)| {
            js.iter()
                .flat_map(move |&j| [v.band_lo * r.expected[j], v.band_hi * r.expected[j]])
        }))
        .filter(|&x| crate::plot::positive(x))
        .collect();
    ys.sort_by(f64::total_cmp);
    let (Some(&y0), Some(&y1)) = (ys.first(), ys.last()) else {
        return Ok(());
    };
    let colour = if d.significant {
        RGBColor(170, 60, 0)
    } else {
        RGBColor(40, 40, 40)
    };
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "{}: var ratio {:.3} ± {:.3} (ln), PSD bias {:+.3}",
                d.channel,
                d.log_variance_ratio.exp(),
                d.log_variance_ratio_se,
                d.psd_log_bias
            ),
            (FONT, 14).into_font().color(&colour),
        )
        .margin(6)
        .x_label_area_size(32)
        .y_label_area_size(62)
        .build_cartesian_2d(
            (freqs[2]..freqs[n - 1]).log_scale(),
            (y0 / 2.0..y1 * 2.0).log_scale(),
        )
        .map_err(plot_err)?;
    crate::plot::draw_psd_mesh(&mut chart, &d.channel)?;
    if let Some((r, v)) = theory {
        draw_linear_theory(&mut chart, &bins, r, v)?;
    }
    draw_twins(&mut chart, &bins, d)?;
    if legend {
        crate::plot::draw_legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    }
    Ok(())
}

/// The linear theory of a response channel: its expected Welch estimate and 99 % band.
fn draw_linear_theory<DB: DrawingBackend>(
    chart: &mut crate::plot::LogChart<DB>,
    bins: &crate::plot::Bins,
    r: &ChannelResult,
    v: &crate::stats::ensemble::CellVerdict,
) -> Result<()> {
    let band: Vec<(f64, f64)> = bins
        .line(|j| v.band_lo * r.expected[j])
        .into_iter()
        .chain(bins.line(|j| v.band_hi * r.expected[j]).into_iter().rev())
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(band, BLUE.mix(0.15))))
        .map_err(plot_err)?
        .label("linear theory, 99 % band")
        .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 16, y + 4)], BLUE.mix(0.15).filled()));
    chart
        .draw_series(LineSeries::new(
            bins.line(|j| r.expected[j]),
            BLACK.stroke_width(1),
        ))
        .map_err(plot_err)?
        .label("linear theory (expected Welch)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK));
    Ok(())
}

/// The twins' Monte-Carlo mean PSDs, linear and nonlinear.
fn draw_twins<DB: DrawingBackend>(
    chart: &mut crate::plot::LogChart<DB>,
    bins: &crate::plot::Bins,
    d: &Departure,
) -> Result<()> {
    let (cl, cn) = (RGBColor(30, 100, 230), RGBColor(220, 90, 0));
    chart
        .draw_series(LineSeries::new(
            bins.line(|j| d.psd_linear[j]),
            cl.stroke_width(3),
        ))
        .map_err(plot_err)?
        .label(format!("linear cell {} (Monte Carlo)", d.linear_cell))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], cl.stroke_width(3)));
    chart
        .draw_series(LineSeries::new(
            bins.line(|j| d.psd_nonlinear[j]),
            cn.stroke_width(2),
        ))
        .map_err(plot_err)?
        .label(format!("nonlinear cell {} (Monte Carlo)", d.nonlinear_cell))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], cn.stroke_width(2)));
    Ok(())
}

/// The picture of twin pair (`nl`, `lin`): one panel per response channel, `cols` wide.
pub fn pair_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    a: &Analysis,
    (nl, lin): (u64, u64),
    cols: usize,
) -> Result<()> {
    root.fill(&WHITE).map_err(plot_err)?;
    let (top, body) = root.split_vertically(30);
    top.draw(&Text::new(
        format!(
            "{}: nonlinear cell {nl} and its linear twin, cell {lin} — response PSDs",
            a.name
        ),
        (10, 6),
        (FONT, 17).into_font(),
    ))
    .map_err(plot_err)?;
    let ds = of_pair(a, (nl, lin));
    let areas = body.split_evenly((ds.len().div_ceil(cols), cols));
    for (i, (d, area)) in ds.iter().zip(areas.iter()).enumerate() {
        let lin_result = a.results.iter().find(|r| {
            r.cell_index == lin && r.kind == VerdictKind::Response && r.channel == d.channel
        });
        panel(area, &a.frequencies_hz, d, lin_result, i == 0)?;
    }
    Ok(())
}

/// The departures of one twin pair.
pub fn of_pair(a: &Analysis, (nl, lin): (u64, u64)) -> Vec<&Departure> {
    a.departures
        .iter()
        .filter(|d| d.nonlinear_cell == nl && d.linear_cell == lin)
        .collect()
}

/// The HTML table of every departure.
pub fn departure_table(a: &Analysis) -> String {
    let mut h = String::from(
        "<h2>Nonlinear departure from the linear twin</h2>\n<p>Each nonlinear cell against the cell equal to it in every setting but the model. ln var ratio: mean of ln(var<sub>nl</sub>/var<sub>lin</sub>) over replicate pairs (common random numbers pair them run by run) ± its standard error; PSD bias and max: ln of the ratio of the ensemble-mean PSDs, averaged over and at its largest on the drawn bins. Informative: the departure is what is measured, not a verdict.</p>\n<table><tr><th>nonlinear</th><th>linear</th><th>channel</th><th>paired</th><th>n</th><th>ln var ratio</th><th>var ratio</th><th>mean nl − lin</th><th>PSD bias</th><th>PSD max |ln|</th><th>at [Hz]</th><th>significant (99 %, Student's t: variance or mean)</th></tr>\n",
    );
    for d in &a.departures {
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td class=l>{}</td><td>{}</td><td>{}</td><td>{} ± {}</td><td>{}</td><td>{} ± {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            d.nonlinear_cell,
            d.linear_cell,
            esc(&d.channel),
            if d.paired { "yes" } else { "no" },
            d.n,
            fmt(d.log_variance_ratio),
            fmt(d.log_variance_ratio_se),
            fmt(d.log_variance_ratio.exp()),
            fmt(d.mean_difference),
            fmt(d.mean_difference_se),
            fmt(d.psd_log_bias),
            fmt(d.psd_max_abs_log_ratio),
            fmt(d.psd_max_at_hz),
            if d.significant { "yes" } else { "no" }
        ));
    }
    h.push_str("</table>\n");
    h
}
