//! `check-series`: judge turbulence records made elsewhere (a Simulink log, JSBSim, a
//! flight test, a script) against Dryden or von Kármán theory with the statistics and the acceptance
//! rule of `analyze` ([`crate::stats::ensemble::compare`], docs/design/turbulence.md §3).
//!
//! The records are the runs of a long-form table ([`input`]); every record is one run of
//! an ensemble, sampled at `fs`. Theory is the expected Welch estimate of the *sampled*
//! process (docs/design/turbulence.md §3, "compare with the expected estimate"), built as
//! [`crate::analysis::reference::gust_reference`] builds it:
//! - [`Sampling::Exact`]: samples of the continuous process, aliasing included
//!   ([`SampledModel::Exact`]);
//! - [`Sampling::Zoh`]: the continuous filter driven by white noise held for `noise_dt`,
//!   sampled every 1/fs, a whole multiple of `noise_dt` ([`SampledModel::Zoh`],
//!   docs/design/turbulence.md §1.4).
//!
//! The records' start is unknown, so there is no start-up test; every other statistic of
//! §3.1 is judged (variance ratio, mean, band power, log-bias, sub-bands, coverage). The
//! library never prints.

pub mod input;
pub mod plot;

use crate::error::{require_positive, Error, Result};
use crate::stats::ensemble::{compare, CellSeries, CellVerdict, Reference, Tolerances};
use crate::turbulence::spectra::{psd_per_hz, sampled_autocovariance, SampledModel};
use crate::turbulence::{von_karman, Axis, DrydenParams, LengthConvention};
use crate::welch::{Welch, WelchConfig};
use std::path::Path;

pub use input::{read_records, records_from_batches, Records};

/// The spectrum the records are judged against (Dryden, or von Kármán:
/// docs/turbulence-von-karman.md).
pub use crate::turbulence::Spectrum;

/// How the records were sampled (which sampled process the theory describes).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Sampling {
    /// Samples of the continuous process (an exact discretisation, spectral synthesis).
    Exact,
    /// The continuous filter driven by unit-intensity white noise held for `noise_dt_s`
    /// (variance 1/noise_dt), sampled every 1/fs.
    Zoh {
        /// Hold time of the noise \[s\]; 1/fs must be a whole multiple of it.
        noise_dt_s: f64,
    },
}

/// One series to judge: a column of the file and the Dryden component it claims to be.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesSpec {
    /// Column name in the file.
    pub column: String,
    /// Gust component (u, v or w).
    pub axis: Axis,
    /// Intensity σ of that component [m/s].
    pub sigma_mps: f64,
    /// Scale length of that component \[m\], in `CheckOptions::length_convention`.
    pub length_m: f64,
}

impl SeriesSpec {
    /// The Dryden parameters of the series' component (σ and L of the other two axes
    /// are placeholders, never used), the length read in `convention`.
    pub fn params(&self, convention: LengthConvention) -> Result<DrydenParams> {
        require_positive(&format!("sigma of '{}'", self.column), self.sigma_mps)?;
        require_positive(&format!("length of '{}'", self.column), self.length_m)?;
        let a = self.axis.index();
        let (mut sigma, mut length) = ([1.0; 3], [1.0; 3]);
        sigma[a] = self.sigma_mps;
        length[a] = self.length_m;
        DrydenParams::new(sigma, length, convention)
    }
}

/// Settings shared by every series of one check ([`CheckOptions::new`] and the setters:
/// fields may be added).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CheckOptions {
    /// Sample rate of the records \[Hz\].
    pub fs_hz: f64,
    /// Airspeed the frozen field is flown at [m/s].
    pub speed_mps: f64,
    /// Spectrum of the theory.
    pub spectrum: Spectrum,
    /// Sampled process of the theory.
    pub sampling: Sampling,
    /// How the given scale lengths are to be read.
    pub length_convention: LengthConvention,
    /// Name of the run column.
    pub run_column: String,
    /// Welch segment length; `None`: the campaign default ([`default_welch_config`]).
    pub nperseg: Option<usize>,
}

/// One series' verdict: its set-up, every statistic and the theory it was judged against.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SeriesResult {
    /// Column name.
    pub column: String,
    /// Gust component.
    pub component: Axis,
    /// σ [m/s].
    pub sigma_mps: f64,
    /// Scale length as given \[m\] (in the check's length convention).
    pub length_m: f64,
    /// Scale length in MIL-F-8785C form, the one the spectra use \[m\].
    pub length_8785c_m: f64,
    /// Records (runs) judged.
    pub n_records: usize,
    /// Samples per record.
    pub n_samples: usize,
    /// Welch segments per record.
    pub segments: usize,
    /// Expected mean square of the sampled process (r\[0\]) [(m/s)²].
    pub theory_mean_square: f64,
    /// Ensemble mean of the records' mean squares / σ².
    pub variance_ratio_observed: f64,
    /// The comparison: checks (value, SE, limit, pass), band, ν, ensemble-mean PSD;
    /// with the crossing, maxima, moment and marginal checks of `crossings`.
    pub verdict: CellVerdict,
    /// Level crossings, maxima, third and fourth moments and the marginal distribution
    /// against the sampled process (levels −4 … +4 σ of `sigma_mps`; docs/design/crossings.md).
    pub crossings: Option<crate::stats::crossings::judge::CrossingVerdict>,
    /// Expected Welch estimate per bin [(m/s)²/Hz].
    pub expected: Vec<f64>,
    /// Continuous Φ(f) per bin [(m/s)²/Hz] (drawn for reference, never judged).
    pub continuous: Vec<f64>,
}

/// Everything one check computed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SeriesCheck {
    /// Spectrum of the theory.
    pub spectrum: Spectrum,
    /// Sampled process of the theory.
    pub sampling: Sampling,
    /// Convention of the given lengths.
    pub length_convention: LengthConvention,
    /// Sample rate \[Hz\].
    pub fs_hz: f64,
    /// Airspeed [m/s].
    pub speed_mps: f64,
    /// Welch settings used.
    pub welch: WelchConfig,
    /// Bin frequencies \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// One result per series, in the order asked.
    pub results: Vec<SeriesResult>,
    /// Every verdict passed.
    pub pass: bool,
}

/// The Welch settings of a campaign that does not set them (`campaign.psd`: nperseg 512,
/// overlap 0.5), with `nperseg` replacing the segment length when given.
pub fn default_welch_config(nperseg: Option<usize>) -> WelchConfig {
    let d = crate::campaign::spec::PsdSection::default();
    let n = nperseg.unwrap_or(d.nperseg);
    WelchConfig {
        nperseg: n,
        noverlap: (d.overlap * n as f64).round() as usize,
    }
}

/// Smallest segment with a test band of at least two bins (3·df … fs/4).
pub const MIN_NPERSEG: usize = 16;
/// Largest segment: the expected Welch estimate costs nperseg² operations (about a
/// second at this bound), so a larger one would look like a hang.
pub const MAX_NPERSEG: usize = 32_768;
/// Most autocovariance lags the theory computes (record length × noise holds per
/// sample; 400 MB of f64): beyond it a one-line error instead of exhausting memory.
pub const MAX_THEORY_LAGS: usize = 50_000_000;

impl CheckOptions {
    /// Records at `fs_hz` of a field flown at `speed_mps`, judged against the Dryden
    /// process sampled exactly, lengths in MIL-F-8785C's convention, runs in the column
    /// `run`, the default Welch segment (the `check-series` command's defaults).
    pub fn new(fs_hz: f64, speed_mps: f64) -> Self {
        CheckOptions {
            fs_hz,
            speed_mps,
            spectrum: Spectrum::Dryden,
            sampling: Sampling::Exact,
            length_convention: LengthConvention::Mil8785c,
            run_column: "run".into(),
            nperseg: None,
        }
    }
    /// The spectrum of the theory.
    pub fn spectrum(mut self, s: Spectrum) -> Self {
        self.spectrum = s;
        self
    }
    /// The sampled process of the theory.
    pub fn sampling(mut self, s: Sampling) -> Self {
        self.sampling = s;
        self
    }
    /// How the given scale lengths are to be read.
    pub fn length_convention(mut self, c: LengthConvention) -> Self {
        self.length_convention = c;
        self
    }
    /// The run column's name.
    pub fn run_column(mut self, name: &str) -> Self {
        self.run_column = name.to_string();
        self
    }
    /// The Welch segment length (None: the campaign default).
    pub fn nperseg(mut self, n: Option<usize>) -> Self {
        self.nperseg = n;
        self
    }
    /// Check the settings; returns the Welch settings and the theory's
    /// (sampled model, noise step [s], noise steps per output sample).
    fn validate(&self) -> Result<(WelchConfig, (SampledModel, f64, usize))> {
        require_positive("fs", self.fs_hz)?;
        require_positive("speed", self.speed_mps)?;
        let cfg = default_welch_config(self.nperseg);
        if !(MIN_NPERSEG..=MAX_NPERSEG).contains(&cfg.nperseg) {
            return Err(Error::invalid(
                "nperseg",
                format!(
                    "must be {MIN_NPERSEG} … {MAX_NPERSEG} (a test band 3·df … fs/4 of two bins or more; the expected estimate costs nperseg²), got {}",
                    cfg.nperseg
                ),
            ));
        }
        let dt = 1.0 / self.fs_hz;
        let model = match self.sampling {
            Sampling::Exact => (SampledModel::Exact, dt, 1),
            Sampling::Zoh { noise_dt_s } => {
                require_positive("noise-dt", noise_dt_s)?;
                // The rule of analysis::applicability::gust_applicability.
                let ratio = dt / noise_dt_s;
                let mstep = ratio.round() as usize;
                if mstep < 1 || (ratio - mstep as f64).abs() > 1e-9 {
                    return Err(Error::invalid(
                        "noise-dt",
                        format!(
                            "the output interval 1/fs = {dt} s must be a whole multiple of noise_dt = {noise_dt_s} s"
                        ),
                    ));
                }
                (SampledModel::Zoh, noise_dt_s, mstep)
            }
        };
        Ok((cfg, model))
    }
}

/// The theory of one series: the autocovariance R\[k\], k = 0..n, of the sampled process
/// at the output rate, and the continuous one-sided PSD at `freqs_hz` (drawn, never
/// judged). The one place a spectrum enters the check: von Kármán hooks in here.
pub fn spectrum_theory(
    spectrum: Spectrum,
    params: &DrydenParams,
    axis: Axis,
    v_mps: f64,
    (model, noise_dt_s, mstep): (SampledModel, f64, usize),
    n: usize,
    freqs_hz: &[f64],
) -> Result<(Vec<f64>, Vec<f64>)> {
    match spectrum {
        Spectrum::Dryden => {
            // As analysis::reference::gust_reference: at the noise step, then every
            // mstep-th lag (the output samples).
            let fine = sampled_autocovariance(params, axis, v_mps, noise_dt_s, model, n * mstep);
            let r = fine.iter().step_by(mstep).copied().collect();
            let continuous = freqs_hz
                .iter()
                .map(|&f| psd_per_hz(params, axis, f, v_mps))
                .collect();
            Ok((r, continuous))
        }
        Spectrum::VonKarman => {
            // Exact samples: the exact von Kármán autocovariance (Bessel-K form) at the
            // lags. Held noise: the exact spectrum has no finite filter to hold noise
            // through, so the engine's rational filters stand in for it (within their
            // 1.5 % fit, docs/turbulence-von-karman.md).
            let fine: Vec<f64> = match model {
                SampledModel::Exact => (0..n * mstep)
                    .map(|k| von_karman::autocovariance(params, axis, k as f64 * noise_dt_s, v_mps))
                    .collect(),
                SampledModel::Zoh => von_karman::ModalFilter::new(params, axis, v_mps)
                    .sampled_autocovariance(noise_dt_s, SampledModel::Zoh, n * mstep),
            };
            let r = fine.iter().step_by(mstep).copied().collect();
            let continuous = freqs_hz
                .iter()
                .map(|&f| von_karman::psd_per_hz(params, axis, f, v_mps))
                .collect();
            Ok((r, continuous))
        }
    }
}

/// Judge the series `specs` of the file at `path`.
pub fn check_series(path: &Path, specs: &[SeriesSpec], opts: &CheckOptions) -> Result<SeriesCheck> {
    opts.validate()?;
    for s in specs {
        s.params(opts.length_convention)?;
    }
    let columns: Vec<&str> = specs.iter().map(|s| s.column.as_str()).collect();
    let records = read_records(path, &opts.run_column, &columns)?;
    check_records(&records, specs, opts)
}

/// Judge records already read (`records.series[i]` belongs to `specs[i]`).
pub fn check_records(
    records: &Records,
    specs: &[SeriesSpec],
    opts: &CheckOptions,
) -> Result<SeriesCheck> {
    check_borrowed(&records.runs, &records.series, specs, opts)
}

/// Judge records held elsewhere, without copying them: `series[i][k]` is run `k`'s
/// record of `specs[i]`, `runs[k]` its name (the Python package passes numpy buffers).
/// The same verdicts and numbers as [`check_records`] of the same values.
pub fn check_slices(
    runs: &[String],
    series: &[Vec<&[f64]>],
    specs: &[SeriesSpec],
    opts: &CheckOptions,
) -> Result<SeriesCheck> {
    check_borrowed(runs, series, specs, opts)
}

fn check_borrowed<S: AsRef<[f64]>>(
    runs: &[String],
    all_series: &[Vec<S>],
    specs: &[SeriesSpec],
    opts: &CheckOptions,
) -> Result<SeriesCheck> {
    let (cfg, model) = opts.validate()?;
    if specs.is_empty() {
        return Err(Error::invalid("column", "no column to check"));
    }
    if all_series.len() != specs.len() {
        return Err(Error::invalid(
            "records",
            format!("{} series for {} columns", all_series.len(), specs.len()),
        ));
    }
    let mut welch = Welch::new(cfg)?;
    let mut results = vec![];
    for (spec, series) in specs.iter().zip(all_series) {
        let n = validate_records(spec, runs, series, &cfg)?;
        results.push(judge_series(spec, series, n, opts, model, &mut welch)?);
    }
    Ok(SeriesCheck {
        spectrum: opts.spectrum,
        sampling: opts.sampling,
        length_convention: opts.length_convention,
        fs_hz: opts.fs_hz,
        speed_mps: opts.speed_mps,
        welch: cfg,
        frequencies_hz: cfg.frequencies(opts.fs_hz),
        pass: results.iter().all(|r| r.verdict.pass),
        results,
    })
}

/// At least 2 records, all of one length, at least one segment long, finite samples.
/// Returns the length. Records of different lengths are refused rather than cut to the
/// shortest: a short record usually means a run that stopped, not one to judge.
fn validate_records<S: AsRef<[f64]>>(
    spec: &SeriesSpec,
    runs: &[String],
    series: &[S],
    cfg: &WelchConfig,
) -> Result<usize> {
    let col = &spec.column;
    if series.len() < 2 {
        return Err(Error::invalid(
            "records",
            format!(
                "column '{col}': {} record(s), an ensemble needs at least 2 (distinct values of the run column)",
                series.len()
            ),
        ));
    }
    if series.len() != runs.len() {
        return Err(Error::invalid(
            "records",
            format!(
                "column '{col}': {} records for {} run names",
                series.len(),
                runs.len()
            ),
        ));
    }
    let n = series[0].as_ref().len();
    if let Some((i, s)) = series
        .iter()
        .enumerate()
        .find(|(_, s)| s.as_ref().len() != n)
    {
        return Err(Error::invalid(
            "records",
            format!(
                "column '{col}': records of different lengths (run {} has {n} samples, run {} has {}); cut them to a common length first",
                runs[0],
                runs[i],
                s.as_ref().len()
            ),
        ));
    }
    if n < cfg.nperseg {
        return Err(Error::RecordsTooShort {
            column: col.to_string(),
            samples: n,
            nperseg: cfg.nperseg,
        });
    }
    for (i, s) in series.iter().enumerate() {
        let s = s.as_ref();
        if let Some(k) = s.iter().position(|x| !x.is_finite()) {
            return Err(Error::invalid(
                "records",
                format!(
                    "column '{col}': run {} sample {k} is {} (missing or not finite)",
                    runs[i], s[k]
                ),
            ));
        }
    }
    Ok(n)
}

/// One series against its theory (the BandLimited branch of analysis::judge::judge_gust,
/// without the start-up test).
fn judge_series<S: AsRef<[f64]>>(
    spec: &SeriesSpec,
    series: &[S],
    n: usize,
    opts: &CheckOptions,
    model: (SampledModel, f64, usize),
    welch: &mut Welch,
) -> Result<SeriesResult> {
    let a = spec.axis.index();
    let params = spec.params(opts.length_convention)?;
    let cfg = *welch.config();
    let v = opts.speed_mps;
    let lags = cfg.nperseg.max(n);
    if lags.saturating_mul(model.2) > MAX_THEORY_LAGS {
        return Err(Error::TheoryTooLong {
            lags,
            holds: model.2,
            max: MAX_THEORY_LAGS,
        });
    }
    let freqs = cfg.frequencies(opts.fs_hz);
    let (r, continuous) =
        spectrum_theory(opts.spectrum, &params, spec.axis, v, model, lags, &freqs)?;
    let expected = welch.expected(&r, opts.fs_hz)?;
    let nf = n as f64;
    let means: Vec<f64> = series
        .iter()
        .map(|s| s.as_ref().iter().sum::<f64>() / nf)
        .collect();
    let mean_squares: Vec<f64> = series
        .iter()
        .map(|s| s.as_ref().iter().map(|x| x * x).sum::<f64>() / nf)
        .collect();
    let psds: Vec<Vec<f64>> = series
        .iter()
        .map(|s| welch.psd(s.as_ref(), opts.fs_hz))
        .collect();
    let cs = CellSeries {
        means: &means,
        mean_squares: &mean_squares,
        psds: &psds,
        n_samples: n,
        segments: cfg.segments(n),
    };
    let reference = Reference {
        r: Some(&r),
        expected: &expected,
        sigma: spec.sigma_mps,
        startup: None,
        tol: Tolerances::GUST,
        expected_mean_square: None,
    };
    let mut verdict = compare(&cs, &reference, welch);
    let crossings = judge_crossings(series, spec.sigma_mps, &r, &mut verdict);
    let s2 = spec.sigma_mps * spec.sigma_mps;
    Ok(SeriesResult {
        column: spec.column.clone(),
        component: spec.axis,
        sigma_mps: spec.sigma_mps,
        length_m: spec.length_m,
        length_8785c_m: params.length()[a],
        n_records: series.len(),
        n_samples: n,
        segments: cs.segments,
        theory_mean_square: r[0],
        variance_ratio_observed: mean_squares.iter().sum::<f64>() / series.len() as f64 / s2,
        verdict,
        crossings,
        expected,
        continuous,
    })
}

/// The crossing judgement of `series` (levels −4 … +4 in steps of 0.5 of the given σ,
/// moments about the theoretical mean 0) against the sampled process of autocovariance
/// `r`, its checks added to `verdict` (as `analyze` does for a gust channel).
fn judge_crossings<S: AsRef<[f64]>>(
    series: &[S],
    sigma_mps: f64,
    r: &[f64],
    verdict: &mut CellVerdict,
) -> Option<crate::stats::crossings::judge::CrossingVerdict> {
    use crate::stats::crossings::{count::count, default_levels_sigma, judge};
    if r.len() < 3 {
        return None;
    }
    let levels: Vec<f64> = default_levels_sigma()
        .iter()
        .map(|a| a * sigma_mps)
        .collect();
    let counted: Vec<_> = series
        .iter()
        .map(|s| count(s.as_ref(), &levels, 0.0, sigma_mps))
        .collect();
    let refs: Vec<_> = counted.iter().collect();
    let theory = judge::GaussTheory {
        mean: 0.0,
        r0: r[0],
        r1: r[1],
        r2: r[2],
    };
    let cv = judge::judge(&refs, &levels, sigma_mps, &theory)?;
    for c in &cv.checks {
        verdict.pass &= c.pass;
        verdict.checks.push(c.clone());
    }
    Some(cv)
}
