//! `beaver-mc check-series`: records made elsewhere against Dryden theory.

use anyhow::Result;
use beaver_mc::check_series::{
    check_series, plot::write_report, CheckOptions, Sampling, SeriesCheck, SeriesSpec, Spectrum,
};
use beaver_mc::names::Named;
use beaver_mc::turbulence::{Axis, LengthConvention};
use beaver_mc::Error;
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// A gust component.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum Component {
    /// Longitudinal (first-order Dryden form).
    U,
    /// Lateral (second-order form).
    V,
    /// Vertical (second-order form).
    W,
}

/// The theory's spectrum.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum SpectrumArg {
    /// Dryden, MIL-F-8785C form.
    Dryden,
    /// Von Kármán, MIL-F-8785C form (exact samples: the exact Bessel-K autocovariance;
    /// held noise: through the engine's rational filters, within their 1.5 % fit).
    VonKarman,
}

/// How the records were sampled.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum SamplingArg {
    /// Samples of the continuous process (exact discretisation, spectral synthesis).
    Exact,
    /// The continuous filter driven by white noise held for --noise-dt.
    Zoh,
}

/// Arguments of `check-series`.
#[derive(Debug, Args)]
pub struct CheckSeriesArgs {
    /// Parquet or CSV file in long form: one row per sample, a run column and the series
    /// columns; samples equally spaced at --fs (`.parquet`/`.pq` or the Parquet magic
    /// bytes: Parquet; otherwise CSV with a header row).
    file: PathBuf,
    /// Series column to judge (repeat for several; paired in order with --component).
    #[arg(long = "column", required = true)]
    columns: Vec<String>,
    /// Gust component of each --column (repeat, one per column).
    #[arg(long = "component", required = true, value_enum)]
    components: Vec<Component>,
    /// Sample rate of the records [Hz].
    #[arg(long, allow_negative_numbers = true)]
    fs: f64,
    /// Airspeed of the frozen field [m/s].
    #[arg(long, allow_negative_numbers = true)]
    speed: f64,
    /// Scale length of the component [m] (once for all columns, or once per column).
    #[arg(long = "length", required = true, allow_negative_numbers = true)]
    lengths: Vec<f64>,
    /// Intensity σ of the component [m/s] (once for all columns, or once per column).
    #[arg(long = "sigma", required = true, allow_negative_numbers = true)]
    sigmas: Vec<f64>,
    /// Spectrum of the theory.
    #[arg(long, value_enum, default_value = "dryden")]
    spectrum: SpectrumArg,
    /// The sampled process: exact samples (aliasing included) or the filter driven by
    /// noise held for --noise-dt.
    #[arg(long, value_enum, default_value = "exact")]
    sampling: SamplingArg,
    /// Hold time of the noise [s] (--sampling zoh; 1/fs must be a whole multiple of it).
    #[arg(long, allow_negative_numbers = true)]
    noise_dt: Option<f64>,
    /// How --length is read: mil-f-8785c, or mil-hdbk-1797 (v and w lengths half the
    /// 8785C ones, doubled here; docs/design/turbulence.md §1.1).
    #[arg(long, default_value = "mil-f-8785c")]
    length_convention: String,
    /// The column that tells the runs apart (one record per value, in row order).
    #[arg(long, default_value = "run_index")]
    run_column: String,
    /// Welch segment length [samples]; default 512 with 50 % overlap, the default of a
    /// campaign's `[campaign.psd]` (Hann window, test band 3·df … fs/4).
    #[arg(long)]
    nperseg: Option<usize>,
    /// Print the check as JSON (one result per column, with every statistic and its pass).
    #[arg(long)]
    json: bool,
    /// Also draw the PSDs against theory with the 99 % band into this folder
    /// (psd_series.svg/.png) with check.json.
    #[arg(long)]
    report: Option<PathBuf>,
}

/// One value for every column, or one per column.
fn per_column(what: &str, values: &[f64], n: usize) -> Result<Vec<f64>> {
    match values.len() {
        1 => Ok(vec![values[0]; n]),
        k if k == n => Ok(values.to_vec()),
        k => Err(Error::invalid(
            what,
            format!("give it once or once per --column ({n}), got {k}"),
        )
        .into()),
    }
}

impl CheckSeriesArgs {
    fn specs(&self) -> Result<Vec<SeriesSpec>> {
        let n = self.columns.len();
        if self.components.len() != n {
            return Err(Error::invalid(
                "component",
                format!(
                    "one --component per --column: {n} columns, {} components",
                    self.components.len()
                ),
            )
            .into());
        }
        let sigmas = per_column("sigma", &self.sigmas, n)?;
        let lengths = per_column("length", &self.lengths, n)?;
        Ok(self
            .columns
            .iter()
            .zip(&self.components)
            .zip(sigmas.into_iter().zip(lengths))
            .map(|((column, c), (sigma_mps, length_m))| SeriesSpec {
                column: column.clone(),
                axis: match c {
                    Component::U => Axis::U,
                    Component::V => Axis::V,
                    Component::W => Axis::W,
                },
                sigma_mps,
                length_m,
            })
            .collect())
    }

    fn options(&self) -> Result<CheckOptions> {
        let sampling = match (self.sampling, self.noise_dt) {
            (SamplingArg::Exact, None) => Sampling::Exact,
            (SamplingArg::Exact, Some(_)) => {
                return Err(Error::invalid("noise-dt", "applies to --sampling zoh only").into())
            }
            (SamplingArg::Zoh, Some(noise_dt_s)) => Sampling::Zoh { noise_dt_s },
            (SamplingArg::Zoh, None) => {
                return Err(
                    Error::invalid("noise-dt", "--sampling zoh needs --noise-dt SECONDS").into(),
                )
            }
        };
        Ok(CheckOptions::new(self.fs, self.speed)
            .spectrum(match self.spectrum {
                SpectrumArg::Dryden => Spectrum::Dryden,
                SpectrumArg::VonKarman => Spectrum::VonKarman,
            })
            .sampling(sampling)
            .length_convention(LengthConvention::from_name(
                "length-convention",
                &self.length_convention,
            )?)
            .run_column(&self.run_column)
            .nperseg(self.nperseg))
    }
}

/// Run `check-series`: exit 0 when every verdict passes, 1 otherwise (2 on bad input,
/// through the error).
pub fn run_check_series(a: &CheckSeriesArgs) -> Result<u8> {
    let opts = a.options()?;
    let check = check_series(&a.file, &a.specs()?, &opts)?;
    let wrote = match &a.report {
        Some(dir) => {
            let title = format!("{}: PSD vs Dryden theory", a.file.display());
            Some((dir, write_report(&check, &title, dir)?.len()))
        }
        None => None,
    };
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&check)?);
    } else {
        print_table(&a.file, &check)?;
        if let Some((dir, n)) = wrote {
            outln!("wrote {n} files into {}", dir.display());
        }
    }
    Ok(if check.pass { 0 } else { 1 })
}

/// The verdict table (as `analyze` prints it) and the overall line.
fn print_table(file: &std::path::Path, c: &SeriesCheck) -> Result<()> {
    let sampling = match c.sampling {
        Sampling::Exact => "exact samples".to_string(),
        Sampling::Zoh { noise_dt_s } => format!("zoh, noise held {noise_dt_s} s"),
    };
    outln!(
        "{}: fs {} Hz, V {} m/s, dryden ({sampling}), lengths {}, welch nperseg {} noverlap {}",
        file.display(),
        c.fs_hz,
        c.speed_mps,
        c.length_convention.name(),
        c.welch.nperseg,
        c.welch.noverlap
    );
    outln!(
        "{:<12} {:>4} {:>5} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7}  verdict",
        "column",
        "comp",
        "recs",
        "n",
        "var-1",
        "mean/s",
        "bandpow",
        "logbias",
        "worstsub",
        "cover"
    );
    let num = |x: f64| {
        if x.is_finite() {
            format!("{x:+.4}")
        } else {
            "n/a".into()
        }
    };
    for r in &c.results {
        let v = &r.verdict;
        let g = |n: &str| v.value(n);
        let worst = v.worst_sub_band().map_or(f64::NAN, |c| c.value);
        let failed = v.failed();
        let cover = g("coverage");
        outln!(
            "{:<12} {:>4} {:>5} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7}  {}",
            r.column,
            format!("{:?}", r.component).to_lowercase(),
            r.n_records,
            r.n_samples,
            num(g("variance_ratio")),
            num(g("mean_over_sigma")),
            num(g("band_power")),
            num(g("log_bias")),
            num(worst),
            if cover.is_finite() {
                format!("{cover:.3}")
            } else {
                "n/a".into()
            },
            if v.pass {
                "PASS".to_string()
            } else {
                format!("FAIL ({})", failed.join(", "))
            }
        );
    }
    print_crossings(c)?;
    outln!("overall: {}", if c.pass { "PASS" } else { "FAIL" });
    Ok(())
}

/// One line per crossing, maxima, moment and distribution check of every column, each
/// naming what it measures (and where, for the level and bin checks).
fn print_crossings(c: &SeriesCheck) -> Result<()> {
    outln!(
        "{:<12} {:<11} {:>9} {:>8} {:>8}  verdict",
        "column",
        "check",
        "value",
        "se",
        "limit"
    );
    for r in &c.results {
        let Some(cv) = &r.crossings else { continue };
        for k in &cv.checks {
            let at = |stat: &str| {
                cv.worst_level(stat).map_or(String::new(), |l| {
                    if l.upper_sigma.is_nan() {
                        format!(", worst at {:+.1} σ", l.level_sigma)
                    } else {
                        format!(
                            ", worst bin [{:+.1}, {:+.1}) σ",
                            l.level_sigma, l.upper_sigma
                        )
                    }
                })
            };
            let what = match k.name.as_str() {
                "crossings" => format!("ln(counted/expected up-crossings){}", at("up_crossings")),
                "marginal" => format!(
                    "ln(observed/Gaussian fraction of samples){}",
                    at("bin_fraction")
                ),
                "n0_sampled" => format!(
                    "ln(up-crossings of the mean / arccos(ρ)/2π per sample = {:.4})",
                    cv.n0_sampled_per_sample
                ),
                "maxima" => "ln(counted/expected local maxima)".to_string(),
                "skewness" => "mean (x − μ)³/σ³ about the theoretical mean".to_string(),
                "kurtosis" => "mean (x − μ)⁴/(3σ⁴) − 1 about the theoretical mean".to_string(),
                other => other.to_string(),
            };
            let num = |x: f64| {
                if x.is_finite() {
                    format!("{x:+.4}")
                } else {
                    "n/a".into()
                }
            };
            outln!(
                "{:<12} {:<11} {:>9} {:>8} {:>8}  {}  {what}",
                r.column,
                k.name,
                num(k.value),
                if k.se.is_finite() {
                    format!("{:.4}", k.se)
                } else {
                    "n/a".into()
                },
                if k.limit.is_finite() {
                    format!("{:.4}", k.limit)
                } else {
                    "n/a".into()
                },
                if k.pass { "PASS" } else { "FAIL" }
            );
        }
    }
    Ok(())
}
