//! The pictures' shared pieces, used by every picture of the crate (`report`, its
//! per-step, departure, variance and conformance pictures, `bode`, `check-series`): the
//! embedded font, the error conversion, PNG encoding, rendering to SVG and PNG at once
//! (`render!`), the PSD units, mesh and legend, and the PSD panels ([`psd`]).

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::sync::Once;

pub mod psd;
pub use psd::{write_psd_grid, LogChart, PsdPanel};

/// Render one picture with both backends into `dir/stem.svg` and `dir/stem.png`.
macro_rules! render {
    ($dir:expr, $stem:expr, $size:expr, |$area:ident| $body:expr) => {{
        let (w, h): (u32, u32) = $size;
        let mut svg = String::new();
        {
            let $area = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
            $body?;
            $area.present().map_err(crate::plot::plot_err)?;
        }
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        {
            let $area = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            $body?;
            $area.present().map_err(crate::plot::plot_err)?;
        }
        let svg_path = $dir.join(format!("{}.svg", $stem));
        let png_path = $dir.join(format!("{}.png", $stem));
        crate::dataset::parquet::write_atomic(&svg_path, svg.as_bytes())?;
        crate::dataset::parquet::write_atomic(&png_path, &crate::plot::encode_png(&rgb, w, h)?)?;
        vec![svg_path, png_path]
    }};
}
pub(crate) use render;

pub(crate) const FONT: &str = "sans-serif";

/// Register the embedded DejaVu Sans as [`FONT`] (once per process).
pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font parses by construction; were it not to, the plots would only
        // lose their text.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// A plotting error as the crate's error.
pub(crate) fn plot_err<E: std::fmt::Debug>(e: E) -> Error {
    Error::Plot {
        message: format!("{e:?}"),
    }
}

/// An 8-bit RGB image of `w` × `h` as PNG bytes.
pub(crate) fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(plot_err)?;
        wr.write_image_data(rgb).map_err(plot_err)?;
    }
    Ok(out)
}

/// Unit of a PSD of `channel`, from its name's unit suffix.
pub(crate) fn psd_unit(channel: &str) -> &'static str {
    if channel.ends_with("_mps") {
        "(m/s)²/Hz"
    } else if channel.ends_with("_radps") {
        "(rad/s)²/Hz"
    } else if channel.ends_with("_rad") {
        "rad²/Hz"
    } else if channel.ends_with("_g") {
        "g²/Hz"
    } else {
        "unit²/Hz"
    }
}

/// The mesh of a log–log PSD panel: f [Hz] against the density of `channel`.
pub(crate) fn draw_psd_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>,
    channel: &str,
) -> Result<()> {
    chart
        .configure_mesh()
        .x_desc("f [Hz]")
        .y_desc(psd_unit(channel))
        .x_labels(5)
        .max_light_lines(1)
        .x_label_formatter(&|x| format!("{x:.2}"))
        .label_style((FONT, 11))
        .axis_desc_style((FONT, 12))
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .draw()
        .map_err(plot_err)
}

/// The legend box, in one style for every picture.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font((FONT, 11))
        .draw()
        .map_err(plot_err)
}

/// The bins a log–log PSD panel draws (2 … N/2 − 1: DC, the bin the undetrended mean
/// leaks into through the Hann window and the Nyquist bin are left out) at their
/// frequencies.
pub(crate) struct Bins<'a> {
    pub(crate) freqs: &'a [f64],
    pub(crate) js: Vec<usize>,
}

impl Bins<'_> {
    /// (f, y(j)) of every bin whose value can be drawn on a log axis.
    pub(crate) fn line(&self, y: impl Fn(usize) -> f64) -> Vec<(f64, f64)> {
        self.js
            .iter()
            .map(|&j| (self.freqs[j], y(j)))
            .filter(|p| positive(p.1))
            .collect()
    }
}

/// Can the value be drawn on a log axis? Within 1e-300 … 1e300 only: an axis over
/// subnormal or overflowing spans has no tick values that can be computed (plotters
/// never finishes laying them out), so such values are left undrawn.
pub(crate) fn positive(x: f64) -> bool {
    x.is_finite() && (1e-300..=1e300).contains(&x)
}
