//! Gain and phase margins of a loop transfer function L(jω): the crossovers found on a
//! logarithmic grid and refined by bisection.

use nalgebra::Complex;

/// Gain and phase margins of a loop (none: no such crossover in the band).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Margins {
    /// Gain margin −20 log10 |L| at the phase crossover \[dB\] (of the crossovers the
    /// one nearest 0 dB: negative where a gain reduction destabilises).
    pub gain_margin_db: Option<f64>,
    /// Where L crosses the negative real axis \[rad/s\].
    pub phase_crossover_radps: Option<f64>,
    /// Phase margin 180° + arg L at |L| = 1, wrapped to (−180°, 180°] \[deg\] (of the
    /// crossovers the one of the smallest magnitude).
    pub phase_margin_deg: Option<f64>,
    /// Where |L| = 1 \[rad/s\].
    pub gain_crossover_radps: Option<f64>,
}

/// Bisection of the sign change of `f` between `lo` and `hi` (log ω), 60 halvings.
fn bisect(f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let mut flo = f(lo);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        let fm = f(mid);
        if (fm < 0.0) == (flo < 0.0) {
            (lo, flo) = (mid, fm);
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The margins of `l` over [`from_radps`, `to_radps`] on `points` log-spaced
/// frequencies (each crossover bracketed by two grid points, then bisected).
pub fn margins(
    l: &dyn Fn(f64) -> Complex<f64>,
    from_radps: f64,
    to_radps: f64,
    points: usize,
) -> Margins {
    let (a, b) = (from_radps.ln(), to_radps.ln());
    let grid: Vec<f64> = (0..points)
        .map(|i| a + (b - a) * i as f64 / (points - 1) as f64)
        .collect();
    let at = |lw: f64| l(lw.exp());
    let gain = |lw: f64| at(lw).norm().ln();
    let imag = |lw: f64| at(lw).im;
    let mut pm: Option<(f64, f64)> = None;
    let mut gm: Option<(f64, f64)> = None;
    for w in grid.windows(2) {
        let (l0, l1) = (at(w[0]), at(w[1]));
        if (l0.norm().ln() < 0.0) != (l1.norm().ln() < 0.0) {
            let lw = bisect(&gain, w[0], w[1]);
            let phase = at(lw).arg().to_degrees();
            let m = 180.0 + phase;
            let m = if m > 180.0 { m - 360.0 } else { m };
            if pm.is_none_or(|(p, _)| m.abs() < p.abs()) {
                pm = Some((m, lw.exp()));
            }
        }
        if (l0.im < 0.0) != (l1.im < 0.0) && (l0.re < 0.0 || l1.re < 0.0) {
            let lw = bisect(&imag, w[0], w[1]);
            let lx = at(lw);
            if lx.re < 0.0 {
                let g = -20.0 * lx.norm().log10();
                if gm.is_none_or(|(p, _)| g.abs() < p.abs()) {
                    gm = Some((g, lw.exp()));
                }
            }
        }
    }
    Margins {
        gain_margin_db: gm.map(|g| g.0),
        phase_crossover_radps: gm.map(|g| g.1),
        phase_margin_deg: pm.map(|p| p.0),
        gain_crossover_radps: pm.map(|p| p.1),
    }
}
