//! `report`: plots (PNG and SVG) and an `index.html` of an analysed dataset.
//!
//! - `psd_cell{N}_gusts` / `psd_cell{N}_response`: the ensemble-mean PSD of every channel
//!   against its expected Welch estimate with the 99 % band (shaded) and the continuous
//!   theory (dashed: Φ(f) for gusts, |G(jω)|²Φ for the response), log–log, the test band
//!   between the dotted lines;
//! - `variance_vs_{factor}`: the gust mean square / σ² against every factor that varies
//!   between cells (min_step, noise_dt, integrator, noise, filter …), one line per
//!   combination of the other varying factors, with ±3.26·SE bars where theory applies;
//! - `departure_cell{N}_vs_cell{M}`: a nonlinear cell's response PSDs drawn with its
//!   linear twin's over the linear theory ([`super::report_departure`]);
//! - `index.html`: the cells, the verdict table, the departures and the pictures.
//!
//! Every file is written atomically; the plots use an embedded DejaVu Sans, so they do
//! not depend on the fonts of the machine.

use super::{Analysis, ChannelResult, VerdictKind};
use crate::dataset::parquet::write_atomic;
use crate::error::Result;
use crate::stats::ensemble::CellVerdict;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

pub(crate) use super::plot_style::{
    draw_legend, draw_psd_mesh, encode_png, plot_err, positive, register_font, Bins, FONT,
};

/// Render one picture with both backends into `dir/stem.svg` and `dir/stem.png`.
macro_rules! render {
    ($dir:expr, $stem:expr, $size:expr, |$area:ident| $body:expr) => {{
        let (w, h): (u32, u32) = $size;
        let mut svg = String::new();
        {
            let $area = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
            $body?;
            $area.present().map_err(plot_err)?;
        }
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        {
            let $area = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            $body?;
            $area.present().map_err(plot_err)?;
        }
        let svg_path = $dir.join(format!("{}.svg", $stem));
        let png_path = $dir.join(format!("{}.png", $stem));
        write_atomic(&svg_path, svg.as_bytes())?;
        write_atomic(&png_path, &encode_png(&rgb, w, h)?)?;
        vec![svg_path, png_path]
    }};
}

/// What one PSD panel draws: a judged channel's ensemble-mean PSD, its theory and band.
pub(crate) struct PsdPanel<'a> {
    /// Channel name (its unit suffix gives the axis unit).
    pub channel: &'a str,
    /// Gust or response (in the caption and the legend).
    pub kind: VerdictKind,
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

impl<'a> PsdPanel<'a> {
    /// The panel of a judged result (none without a verdict).
    fn of(r: &'a ChannelResult, informative: bool) -> Option<Self> {
        r.verdict.as_ref().map(|verdict| PsdPanel {
            channel: &r.channel,
            kind: r.kind,
            n_runs: r.n_runs,
            verdict,
            expected: &r.expected,
            continuous: &r.continuous,
            informative,
        })
    }
}

/// A log–log PSD chart.
pub(crate) type LogChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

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
            .label(if r.kind == VerdictKind::Gust {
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
pub(crate) fn write_psd_grid(
    dir: &Path,
    stem: &str,
    title: &str,
    freqs: &[f64],
    panels: &[PsdPanel],
    cols: usize,
) -> Result<Vec<PathBuf>> {
    register_font();
    let rows = panels.len().div_ceil(cols) as u32;
    Ok(render!(
        dir,
        stem,
        (1350, 30 + 330 * rows),
        |area| psd_grid(&area, title, freqs, panels, cols)
    ))
}

/// Settings that differ between cells: key → value per cell (as text).
fn varying_factors(a: &Analysis) -> Vec<(String, Vec<serde_json::Value>)> {
    let objs: Vec<serde_json::Map<String, serde_json::Value>> = a
        .cells
        .iter()
        .filter_map(|c| serde_json::to_value(c).ok()?.as_object().cloned())
        .collect();
    let Some(first) = objs.first() else {
        return vec![];
    };
    first
        .keys()
        .filter(|k| *k != "cell_index")
        .filter(|k| objs.iter().any(|o| o.get(*k) != first.get(*k)))
        .map(|k| {
            (
                k.clone(),
                objs.iter()
                    .map(|o| o.get(k).cloned().unwrap_or_default())
                    .collect(),
            )
        })
        .collect()
}

pub(super) fn value_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            format!("{x}")
        }
        serde_json::Value::Null => "n/a".into(),
        other => other.to_string(),
    }
}

pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

pub(super) fn fmt(x: f64) -> String {
    if x.is_finite() {
        format!("{x:+.4}")
    } else {
        "–".into()
    }
}

/// A picture of the report: its file stem and caption.
pub(super) type Picture = (String, String);

/// Write the plots and `index.html` of analysis `a` into `out`; returns the files written.
pub fn write_report(a: &Analysis, out: &Path) -> Result<Vec<PathBuf>> {
    register_font();
    let mut pics = Pictures {
        a,
        out,
        factors: varying_factors(a),
        files: vec![],
        pictures: vec![],
    };
    pics.psd()?;
    pics.variance()?;
    let Pictures {
        factors,
        mut files,
        mut pictures,
        ..
    } = pics;
    let per_step = super::report_per_step::per_step_rows(a);
    if !per_step.is_empty() {
        files.extend(render!(out, "per_step_intensity", (1350, 520), |area| {
            super::report_per_step::per_step_chart(&area, &a.name, &per_step)
        }));
        pictures.push((
            "per_step_intensity".into(),
            "per-step noise: gust mean square / σ² vs step or min_step, with the prediction and the nominal σ²".into(),
        ));
    }
    for pair in super::report_departure::pairs(a) {
        let stem = format!("departure_cell{}_vs_cell{}", pair.0, pair.1);
        let rows = super::report_departure::of_pair(a, pair).len().div_ceil(3) as u32;
        files.extend(render!(out, stem, (1350, 30 + 330 * rows), |area| {
            super::report_departure::pair_grid(&area, a, pair, 3)
        }));
        pictures.push((
            stem,
            format!(
                "nonlinear cell {} and its linear twin, cell {}: response PSDs over the linear theory",
                pair.0, pair.1
            ),
        ));
    }
    let mut h = String::new();
    super::report_index::head(a, &mut h);
    if !per_step.is_empty() {
        h.push_str(&super::report_per_step::per_step_table(&per_step));
    }
    files.extend(super::report_conformance::section(a, out, &mut h)?);
    super::report_index::tables(a, &factors, &pictures, &mut h);
    let index = out.join("index.html");
    write_atomic(&index, h.as_bytes())?;
    files.push(index);
    Ok(files)
}

/// "factor=value, …" of cell `i` over the factors that vary ("all runs" when none does).
fn cell_label(factors: &[(String, Vec<serde_json::Value>)], i: usize) -> String {
    let l = factors
        .iter()
        .map(|(k, vs)| format!("{k}={}", value_text(&vs[i])))
        .collect::<Vec<_>>()
        .join(", ");
    if l.is_empty() {
        "all runs".into()
    } else {
        l
    }
}

/// The pictures of a report being written: the files and (stem, caption) so far.
struct Pictures<'a> {
    a: &'a Analysis,
    out: &'a Path,
    /// The factors that vary between cells, with each cell's value.
    factors: Vec<(String, Vec<serde_json::Value>)>,
    files: Vec<PathBuf>,
    pictures: Vec<Picture>,
}

impl Pictures<'_> {
    /// The PSD grids of every cell: its gust channels and its response channels.
    fn psd(&mut self) -> Result<()> {
        let (a, out, factors) = (self.a, self.out, &self.factors);
        for (i, cell) in a.cells.iter().enumerate() {
            let ci = cell.cell_index;
            for (kind, cols, what) in [
                (VerdictKind::Gust, 3usize, "gusts"),
                (VerdictKind::Response, 3, "response"),
            ] {
                let rs: Vec<&ChannelResult> = a
                    .results
                    .iter()
                    .filter(|r| r.cell_index == ci && r.kind == kind)
                    // Channels judged on their moments alone have no spectrum to draw.
                    .filter(|r| r.verdict.as_ref().is_some_and(|v| !v.psd_mean.is_empty()))
                    .collect();
                if rs.is_empty() {
                    continue;
                }
                let stem = format!("psd_cell{ci}_{what}");
                let title = format!(
                    "{} cell {ci} ({}): {} PSD vs {}",
                    a.name,
                    cell_label(factors, i),
                    what,
                    if kind == VerdictKind::Gust && cell.spectrum.is_dryden() {
                        "Dryden theory"
                    } else if kind == VerdictKind::Gust {
                        "its von Kármán filters (dashed: the exact spectrum)"
                    } else {
                        "linear-model prediction"
                    }
                );
                let panels: Vec<PsdPanel> = rs
                    .iter()
                    .filter_map(|r| {
                        PsdPanel::of(r, r.kind == VerdictKind::Response && !a.response_gated)
                    })
                    .collect();
                self.files.extend(write_psd_grid(
                    out,
                    &stem,
                    &title,
                    &a.frequencies_hz,
                    &panels,
                    cols,
                )?);
                self.pictures.push((stem, title));
            }
        }
        Ok(())
    }

    /// The gust mean square / σ² charts: over the cells when no factor varies, else one
    /// against each varying factor.
    fn variance(&mut self) -> Result<()> {
        let (a, out, factors) = (self.a, self.out, &self.factors);
        let any_turb = a
            .results
            .iter()
            .any(|r| r.variance_ratio_observed.is_finite());
        if !any_turb {
            return Ok(());
        }
        if factors.is_empty() {
            let vals = vec![serde_json::Value::String("all runs".into()); a.cells.len()];
            self.files
                .extend(render!(out, "variance", (1350, 420), |area| {
                    super::report_variance::variance_chart(&area, a, "cell", &vals, &[])
                }));
            self.pictures
                .push(("variance".into(), "gust mean square / σ²".into()));
        }
        for (k, vals) in factors {
            let others: Vec<(String, Vec<serde_json::Value>)> =
                factors.iter().filter(|(o, _)| o != k).cloned().collect();
            let stem = format!("variance_vs_{k}");
            self.files.extend(render!(out, stem, (1350, 420), |area| {
                super::report_variance::variance_chart(&area, a, k, vals, &others)
            }));
            self.pictures
                .push((stem, format!("gust mean square / σ² vs {k}")));
        }
        Ok(())
    }
}
