//! The PSD panels every picture of a spectrum shares: a judged channel's ensemble-mean
//! PSD against its expected Welch estimate with the 99 % band and the continuous theory,
//! log–log ([`write_psd_grid`]; `report` and `check-series --report` draw with it).

use super::{draw_legend, draw_psd_mesh, plot_err, positive, register_font, Bins, FONT};
use crate::error::Result;
use crate::stats::ensemble::CellVerdict;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// What one PSD panel draws: a judged channel's ensemble-mean PSD, its theory and band.
pub struct PsdPanel<'a> {
    /// Channel name (its unit suffix gives the axis unit).
    pub channel: &'a str,
    /// Gust or response (in the caption; "gust" labels the continuous theory Φ(f),
    /// anything else |G|²Φ).
    pub kind: &'a str,
    /// Runs in the ensemble.
    pub n_runs: usize,
    /// The comparison: ensemble-mean PSD, 99 % band factors, test band, pass.
    pub verdict: &'a CellVerdict,
    /// Expected Welch estimate per bin.
    pub expected: &'a [f64],
    /// Continuous theory per bin (drawn dashed; empty: not drawn).
    pub continuous: &'a [f64],
    /// A failure is informative (does not gate).
    pub informative: bool,
}

/// A log–log PSD chart.
pub type LogChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

/// One log–log PSD panel.
fn psd_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    freqs: &[f64],
    r: &PsdPanel,
    legend: bool,
) -> Result<()> {
    let v = r.verdict;
    // Bins 2 … N/2 − 1 ([`Bins`]; the Nyquist bin is not doubled in a one-sided
    // estimate).
    let n = freqs.len().min(r.expected.len()).min(v.psd_mean.len()) - 1;
    if n < 4 {
        return Ok(());
    }
    let bins = Bins {
        freqs,
        js: (2..n).collect(),
    };
    let js = &bins.js;
    let lo: Vec<f64> = js.iter().map(|&j| v.band_lo * r.expected[j]).collect();
    let hi: Vec<f64> = js.iter().map(|&j| v.band_hi * r.expected[j]).collect();
    let mut ys: Vec<f64> = js
        .iter()
        .flat_map(|&j| [v.psd_mean[j], r.expected[j]])
        .chain(lo.iter().copied())
        .chain(hi.iter().copied())
        .filter(|&x| positive(x))
        .collect();
    ys.sort_by(f64::total_cmp);
    let (Some(&y0), Some(&y1)) = (ys.first(), ys.last()) else {
        return Ok(());
    };
    let (x0, x1) = (freqs[2], freqs[n - 1]);
    let status = match (v.pass, r.informative) {
        (true, _) => "PASS",
        (false, false) => "FAIL",
        (false, true) => "FAIL (informative)",
    };
    let colour = if v.pass { RGBColor(0, 110, 0) } else { RED };
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("{} ({}, {} runs): {status}", r.channel, r.kind, r.n_runs),
            (FONT, 15).into_font().color(&colour),
        )
        .margin(6)
        .x_label_area_size(32)
        .y_label_area_size(62)
        .build_cartesian_2d((x0..x1).log_scale(), (y0 / 2.0..y1 * 2.0).log_scale())
        .map_err(plot_err)?;
    draw_psd_mesh(&mut chart, r.channel)?;
    let band: Vec<(f64, f64)> = js
        .iter()
        .zip(&lo)
        .map(|(&j, &y)| (freqs[j], y))
        .chain(js.iter().zip(&hi).rev().map(|(&j, &y)| (freqs[j], y)))
        .filter(|p| positive(p.1))
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(band, BLUE.mix(0.18))))
        .map_err(plot_err)?
        .label("99 % band")
        .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 16, y + 4)], BLUE.mix(0.18).filled()));
    draw_psd_lines(&mut chart, &bins, r, n)?;
    for &b in &v.band {
        if b < n && b >= 2 {
            let f = freqs[b];
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(f, y0 / 2.0), (f, y1 * 2.0)],
                    2,
                    3,
                    ShapeStyle::from(&RGBColor(170, 170, 170)),
                ))
                .map_err(plot_err)?;
        }
    }
    if legend {
        draw_legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    }
    Ok(())
}

/// A panel's lines over its bins (of `n`): the continuous theory (dashed, when there
/// is one), the Monte-Carlo mean and the expected Welch estimate.
fn draw_psd_lines<DB: DrawingBackend>(
    chart: &mut LogChart<DB>,
    bins: &Bins,
    r: &PsdPanel,
    n: usize,
) -> Result<()> {
    if r.continuous.len() >= n {
        chart
            .draw_series(DashedLineSeries::new(
                bins.line(|j| r.continuous[j]),
                6,
                4,
                ShapeStyle::from(&RGBColor(120, 120, 120)).stroke_width(1),
            ))
            .map_err(plot_err)?
            .label(if r.kind == "gust" {
                "continuous Φ(f)"
            } else {
                "continuous |G|²Φ"
            })
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], RGBColor(120, 120, 120)));
    }
    let mc = RGBColor(30, 100, 230);
    chart
        .draw_series(LineSeries::new(
            bins.line(|j| r.verdict.psd_mean[j]),
            mc.stroke_width(3),
        ))
        .map_err(plot_err)?
        .label("Monte-Carlo mean")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], mc.stroke_width(3)));
    chart
        .draw_series(LineSeries::new(
            bins.line(|j| r.expected[j]),
            BLACK.stroke_width(1),
        ))
        .map_err(plot_err)?
        .label("expected Welch (theory)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK));
    Ok(())
}

fn psd_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    freqs: &[f64],
    panels: &[PsdPanel],
    cols: usize,
) -> Result<()> {
    root.fill(&WHITE).map_err(plot_err)?;
    let (top, body) = root.split_vertically(30);
    top.draw(&Text::new(
        title.to_string(),
        (10, 6),
        (FONT, 17).into_font(),
    ))
    .map_err(plot_err)?;
    let rows = panels.len().div_ceil(cols);
    let areas = body.split_evenly((rows, cols));
    for (i, (p, a)) in panels.iter().zip(areas.iter()).enumerate() {
        psd_panel(a, freqs, p, i == 0)?;
    }
    Ok(())
}

/// A titled grid of PSD panels, `cols` wide, as `dir/stem.svg` and `dir/stem.png` (the
/// picture `report` draws of a cell; `check-series --report` draws its series with it).
pub fn write_psd_grid(
    dir: &Path,
    stem: &str,
    title: &str,
    freqs: &[f64],
    panels: &[PsdPanel],
    cols: usize,
) -> Result<Vec<PathBuf>> {
    register_font();
    let rows = panels.len().div_ceil(cols) as u32;
    Ok(crate::plot::render!(
        dir,
        stem,
        (1350, 30 + 330 * rows),
        |area| psd_grid(&area, title, freqs, panels, cols)
    ))
}
