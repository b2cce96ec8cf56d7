//! The Bode picture: for every output a magnitude panel (dB) above a phase panel (deg)
//! against log frequency [rad/s], labelled with the output's and the input's units;
//! SVG or PNG by the file's extension, with the embedded DejaVu Sans (as the report's
//! pictures), written atomically.

use super::{Bode, BodeInput};
use crate::dataset::parquet::write_atomic;
use crate::error::{Error, Result};
use crate::plot::{encode_png, plot_err, register_font, FONT};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Range of the finite values of `v`, padded.
fn range(v: &[f64], pad: f64) -> (f64, f64) {
    let f = v.iter().copied().filter(|x| x.is_finite());
    let lo = f.clone().fold(f64::INFINITY, f64::min);
    let hi = f.fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let p = ((hi - lo) * 0.05).max(pad);
    (lo - p, hi + p)
}

/// One panel: `y` against the frequencies.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    w: &[f64],
    y: &[f64],
    caption: &str,
    y_desc: &str,
    pad: f64,
) -> Result<()> {
    let (y0, y1) = range(y, pad);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 14))
        .margin(6)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d((w[0]..w[w.len() - 1]).log_scale(), y0..y1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("ω [rad/s]")
        .y_desc(y_desc)
        .x_label_formatter(&|x| format!("{x:.2}"))
        .label_style((FONT, 11))
        .axis_desc_style((FONT, 12))
        .draw()
        .map_err(plot_err)?;
    let pts: Vec<(f64, f64)> = w
        .iter()
        .zip(y)
        .filter(|(_, v)| v.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    chart
        .draw_series(LineSeries::new(pts, BLUE.stroke_width(2)))
        .map_err(plot_err)?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, b: &Bode, in_unit: &str) -> Result<()> {
    root.fill(&WHITE).map_err(plot_err)?;
    let title = format!("Bode: input {} [{in_unit}], {} model", b.input, b.model);
    let root = root.titled(&title, (FONT, 18)).map_err(plot_err)?;
    let cols = b.outputs.len().max(1);
    let areas = root.split_evenly((2, cols));
    for (k, (name, unit, r)) in b.outputs.iter().enumerate() {
        let unit = *unit;
        panel(
            &areas[k],
            &b.frequency_radps,
            &r.magnitude_db,
            &format!("|{name}/{}|", b.input),
            &format!("dB of ({unit})/({in_unit})"),
            1.0,
        )?;
        panel(
            &areas[cols + k],
            &b.frequency_radps,
            &r.phase_deg,
            &format!("arg {name}/{}", b.input),
            "phase [deg]",
            5.0,
        )?;
    }
    Ok(())
}

/// Most decades of frequency a picture spans (its log axis has a label per decade).
pub const MAX_PLOT_DECADES: f64 = 60.0;

/// Draw `b` into `path` (`.svg` or `.png`).
pub fn write_plot(b: &Bode, path: &Path) -> Result<()> {
    let w = &b.frequency_radps;
    if let (Some(&w0), Some(&w1)) = (w.first(), w.last()) {
        let decades = w1.log10() - w0.log10();
        if decades.is_nan() || decades > MAX_PLOT_DECADES {
            return Err(Error::invalid(
                "from/to",
                format!(
                    "a picture spans at most {MAX_PLOT_DECADES} decades of frequency, got {decades:.0} ({w0:e} to {w1:e} rad/s); the table has no limit"
                ),
            ));
        }
    }
    register_font();
    let in_unit = BodeInput::from_name(&b.input)
        .map(|i| i.unit())
        .unwrap_or("");
    let (w, h) = (360 * b.outputs.len().max(1) as u32, 640u32);
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let bytes = match ext.to_ascii_lowercase().as_str() {
        "svg" => {
            let mut svg = String::new();
            {
                let area = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                draw(&area, b, in_unit)?;
                area.present().map_err(plot_err)?;
            }
            svg.into_bytes()
        }
        "png" => {
            let mut rgb = vec![0u8; (w * h * 3) as usize];
            {
                let area = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                draw(&area, b, in_unit)?;
                area.present().map_err(plot_err)?;
            }
            encode_png(&rgb, w, h)?
        }
        _ => {
            return Err(Error::invalid(
                "out",
                format!("{}: expected a .svg or .png file", path.display()),
            ))
        }
    };
    write_atomic(path, &bytes)
}
