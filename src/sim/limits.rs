//! The documented range of every numeric setting of a run (docs/dataset.md "Limits"),
//! and the work budget of one run. A value outside its range is refused with a message
//! naming the key; the ranges keep every run's memory and time bounded (no setting can
//! make a run allocate without bound or take forever), while covering every set-up this
//! engine is for with a wide margin.

use crate::error::{Error, Result};

/// Inclusive range of a setting, with its unit for messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// Key (campaign key path; the CLI flag has the same name with '-').
    pub key: &'static str,
    /// Smallest value allowed.
    pub min: f64,
    /// Largest value allowed (may be +inf).
    pub max: f64,
    /// Unit, for messages.
    pub unit: &'static str,
}

impl Limit {
    /// `v` if it lies in the range, else an error naming the key, the range and `v`.
    pub fn check(&self, v: f64) -> Result<f64> {
        if v >= self.min && v <= self.max && !v.is_nan() {
            return Ok(v);
        }
        let u = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        Err(Error::invalid(
            self.key,
            format!(
                "must be in [{}, {}]{u}, got {}",
                num(self.min),
                num(self.max),
                num(v)
            ),
        ))
    }
}

/// A number as people write it: plain in [1e-4, 1e6), else with an exponent.
pub fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

const fn limit(key: &'static str, min: f64, max: f64, unit: &'static str) -> Limit {
    Limit {
        key,
        min,
        max,
        unit,
    }
}

/// Simulated time of a run.
pub const DURATION: Limit = limit("duration", 1e-3, 1e6, "s");
/// Output (recording) rate.
pub const OUTPUT_RATE: Limit = limit("output_rate", 1e-3, 1e4, "Hz");
/// Fixed step.
pub const STEP: Limit = limit("integrator.step", 1e-5, 10.0, "s");
/// Relative tolerance.
pub const RTOL: Limit = limit("integrator.rtol", 1e-13, 1.0, "");
/// Absolute tolerance.
pub const ATOL: Limit = limit("integrator.atol", 1e-15, 1e3, "");
/// Smallest adaptive step.
pub const MIN_STEP: Limit = limit("integrator.min_step", 0.0, 10.0, "s");
/// Largest adaptive step.
pub const MAX_STEP: Limit = limit("integrator.max_step", 1e-5, f64::INFINITY, "s");
/// First adaptive step.
pub const INITIAL_STEP: Limit = limit("integrator.initial_step", 1e-8, 10.0, "s");
/// Held-noise sample time.
pub const NOISE_DT: Limit = limit("turbulence.noise_dt", 1e-4, 10.0, "s");
/// Turbulence intensity (each axis).
pub const SIGMA: Limit = limit("turbulence.sigma", 0.0, 100.0, "m/s");
/// Turbulence scale length (each axis).
pub const LENGTH: Limit = limit("turbulence.length", 1.0, 1e5, "m");

/// Most samples one run may record (duration × output rate + 1): 38 channels of
/// 8 bytes each, so at most ~290 MB of record per run in memory.
pub const MAX_RECORDED_SAMPLES: f64 = 1e6;

/// Most integrator steps (accepted and rejected) one run may take before it ends with
/// the status `step_budget_exceeded`: 10⁷ is 20 minutes of rk4 at 0.1 ms on this
/// model, far beyond any set-up here, and bounds the time of a run.
pub const STEP_BUDGET: u64 = 10_000_000;

/// Check the recorded samples of a run of `duration_s` at `output_rate_hz`.
pub fn check_recorded_samples(duration_s: f64, output_rate_hz: f64) -> Result<()> {
    let n = duration_s * output_rate_hz + 1.0;
    if n <= MAX_RECORDED_SAMPLES {
        return Ok(());
    }
    Err(Error::invalid(
        "duration",
        format!(
            "{duration_s} s at {output_rate_hz} Hz records {n:.3e} samples per channel \
             ({:.1} GB per run), above the limit of {MAX_RECORDED_SAMPLES:.0e}; shorten \
             the run or lower the output rate",
            n * 38.0 * 8.0 / 1e9
        ),
    ))
}

/// Largest text file read whole: a campaign spec, an initial condition, a dataset's
/// manifest, marker or claim (16 MiB; the largest shipped file is a few kB).
pub const MAX_TEXT_FILE_BYTES: u64 = 16 << 20;

/// Why a file was not read.
#[derive(Debug)]
pub enum ReadRefusal {
    /// Opening or reading it failed (the OS's error).
    Io(std::io::Error),
    /// It is not what may be read (not a regular file, too large, not UTF-8): why.
    Refused(String),
}

/// Open `path` for reading only if it is a regular file: a FIFO, a device or a folder
/// is refused without blocking or reading (a FIFO is opened non-blocking, so a missing
/// writer cannot hang the open).
pub fn open_regular(path: &std::path::Path) -> std::result::Result<std::fs::File, ReadRefusal> {
    use std::os::unix::fs::OpenOptionsExt;
    let f = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(ReadRefusal::Io)?;
    let meta = f.metadata().map_err(ReadRefusal::Io)?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a folder"
        } else {
            use std::os::unix::fs::FileTypeExt;
            let t = meta.file_type();
            if t.is_fifo() {
                "a FIFO"
            } else if t.is_char_device() || t.is_block_device() {
                "a device"
            } else if t.is_socket() {
                "a socket"
            } else {
                "not a file"
            }
        };
        return Err(ReadRefusal::Refused(format!(
            "{kind}, not a regular file (only regular files are read)"
        )));
    }
    Ok(f)
}

/// The text of the regular file `path`, at most [`MAX_TEXT_FILE_BYTES`] long.
pub fn read_text_file(path: &std::path::Path) -> std::result::Result<String, ReadRefusal> {
    use std::io::Read;
    let f = open_regular(path)?;
    let mut bytes = vec![];
    f.take(MAX_TEXT_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(ReadRefusal::Io)?;
    if bytes.len() as u64 > MAX_TEXT_FILE_BYTES {
        return Err(ReadRefusal::Refused(format!(
            "larger than the {} MiB a text input may have",
            MAX_TEXT_FILE_BYTES >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|_| ReadRefusal::Refused("not UTF-8 text".into()))
}

impl ReadRefusal {
    /// As the library's error: an I/O failure as [`Error::Io`], a refusal as bad input
    /// about `what` (the file).
    pub fn into_error(self, path: &std::path::Path, what: &str) -> Error {
        match self {
            ReadRefusal::Io(source) => Error::io(path, source),
            ReadRefusal::Refused(why) => Error::invalid(what, format!("{}: {why}", path.display())),
        }
    }
}
