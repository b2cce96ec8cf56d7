//! The library's error type.
//!
//! # Design
//!
//! One enum, [`Error`], one variant per cause (the "one error type" of jiff's
//! `error/mod.rs`: finer error types per function compose badly, and a caller —
//! the CLI, a Python binding — wants one thing to match on). Nothing in the library
//! panics on user input; every fallible public function returns [`Result`].
//!
//! - **Fields, not text.** Each variant carries what went wrong as data: the campaign
//!   file and the TOML key path ([`Error::Spec`]), the damaged parts as the structured
//!   [`Damage`] list ([`Error::Damaged`]), the committed and total blocks of an
//!   incomplete dataset ([`Error::DatasetIncomplete`]), the numerics versions found and
//!   made ([`Error::NumericsMismatch`]), the limit a trim runs into ([`TrimLimit`]), the
//!   path and the OS error of an I/O failure ([`Error::Io`]). A caller reads the fields;
//!   the message ([`std::fmt::Display`]) is made from them, in one line, and says the
//!   fact only. As globset's `Error { glob, kind }` keeps the offending glob beside the
//!   kind of failure, the offending file or key is a field beside the cause.
//! - **`Clone`.** An error can be kept and handed on: the trims of a campaign are cached
//!   per operating point as `Result<TrimPoint, Error>`, and a failed trim becomes every
//!   run's status message. The sources that are not `Clone` themselves
//!   ([`std::io::Error`], the Parquet/Arrow/JSON errors) are held in an [`Arc`], as jiff
//!   holds its inner error (cheap clones).
//! - **[`Error::kind`]** gives an [`ErrorKind`]: a small `Copy` enum, one value per kind
//!   of cause, `#[non_exhaustive]` so that new kinds can come. It is what a caller
//!   branches on when the fields do not matter — the CLI's exit status (3 for
//!   [`ErrorKind::Io`], 2 for the others, `src/main.rs`), a binding's exception class.
//!   An error that wraps another ([`Error::CellTrim`]) has the kind of its cause, as
//!   jiff's predicates look at the root of the chain.
//! - **Sources.** A variant holding another error returns it from
//!   [`std::error::Error::source`] and also spells it in its message (the CLI prints
//!   the chain on one line and skips a cause already spelled).
//! - **No advice about the command line.** The library is called without flags (from
//!   Rust, from Python), so its messages never say `--resume`, `--out` or
//!   `--allow-partial`. The CLI adds that advice when it prints an error
//!   (`src/cli/advice.rs`): e.g. [`Error::DatasetIncomplete`] reads "DIR: dataset
//!   incomplete: 3/24 blocks committed", and the CLI prints it followed by "(run the
//!   campaign again with --resume, or analyze with --allow-partial)".

use std::sync::Arc;

mod controller;
mod damage;
pub use controller::ControllerFault;
pub use damage::Damage;

/// Result alias for the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in beaver-mc.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A user-supplied value is out of its domain (NaN, negative, …).
    #[error("invalid {what}: {why}")]
    InvalidInput {
        /// The offending quantity, e.g. `speed` or `turbulence.sigma_u`.
        what: String,
        /// Why it is rejected, with the value.
        why: String,
    },
    /// Records to be judged (`check_series`) are shorter than one Welch segment.
    #[error("invalid records: column '{column}': records of {samples} samples are shorter than one Welch segment (nperseg {nperseg})")]
    RecordsTooShort {
        /// The column.
        column: String,
        /// Samples per record.
        samples: usize,
        /// The Welch segment's length \[samples\].
        nperseg: usize,
    },
    /// The theory of records whose noise is held for a fraction of a sample
    /// (`check_series`, zero-order hold) needs more autocovariance lags than computed.
    #[error("invalid noise-dt: {lags} samples × {holds} noise holds per sample need more than {max} theory lags; cut the records")]
    TheoryTooLong {
        /// Samples the theory spans (the longer of the record and the Welch segment).
        lags: usize,
        /// Noise holds per sample.
        holds: usize,
        /// The most lags computed.
        max: usize,
    },
    /// The requested steady flight condition does not exist for this aircraft.
    #[error("trim impossible: {limit}")]
    TrimImpossible {
        /// The limit the only equilibrium runs into, with the values.
        limit: TrimLimit,
    },
    /// Newton's method failed to reach the residual tolerance.
    #[error("trim did not converge after {iterations} iterations (max residual {residual:.3e} > {tolerance:.0e}): {why}")]
    TrimNoConvergence {
        /// Iterations taken.
        iterations: usize,
        /// Final max-norm residual of the six force/moment equations.
        residual: f64,
        /// Required tolerance.
        tolerance: f64,
        /// What happened.
        why: String,
    },
    /// An operating point of a campaign cannot be trimmed, so the campaign is refused
    /// before anything is written. Its [`kind`](Error::kind) is the kind of the trim's
    /// failure.
    #[error("{file}: cell {cell} (speed {speed_mps} m/s, altitude {altitude_m} m, flaps {flaps_rad} rad, rpm {rpm}, gamma {gamma_rad} rad) cannot be trimmed: {source}")]
    CellTrim {
        /// The campaign file.
        file: String,
        /// The cell's index.
        cell: u64,
        /// Its airspeed [m/s].
        speed_mps: f64,
        /// Its altitude \[m\].
        altitude_m: f64,
        /// Its flap deflection \[rad\].
        flaps_rad: f64,
        /// Its engine speed \[RPM\].
        rpm: f64,
        /// Its flight-path angle \[rad\].
        gamma_rad: f64,
        /// Why the trim failed ([`Error::TrimImpossible`] or
        /// [`Error::TrimNoConvergence`]).
        source: Box<Error>,
    },
    /// A campaign file is malformed: the file, the key path and what was expected.
    #[error("{file}: {}{message}", key_prefix(key))]
    Spec {
        /// The campaign file (as named by the caller).
        file: String,
        /// The TOML key path at fault, e.g. `campaign.replicates` or
        /// `cells[1].integrator.step` (none: the file as a whole, e.g. a TOML syntax
        /// error, whose message gives line and column, or bytes that are not text).
        key: Option<String>,
        /// What is wrong, with the value.
        message: String,
    },
    /// A file's bytes could not be encoded or decoded: Parquet, Arrow, JSON.
    #[error("output: {}{source}", path_prefix(path))]
    Format {
        /// The file concerned (none: a table in memory).
        path: Option<String>,
        /// The codec's error.
        source: Arc<dyn std::error::Error + Send + Sync>,
    },
    /// A file or table decodes but lacks what it must hold or contradicts itself (a
    /// column missing, a key missing, columns of unequal length, fewer PSDs than runs).
    #[error("output: {}{what}", path_prefix(path))]
    Content {
        /// The file concerned (none: not tied to one file).
        path: Option<String>,
        /// What is missing or inconsistent.
        what: String,
    },
    /// Drawing a plot failed.
    #[error("output: plot: {message}")]
    Plot {
        /// The plotting library's error (its `Debug` text).
        message: String,
    },
    /// A dataset is damaged (a part missing, truncated, not the one recorded, still
    /// staged or not committed, or a block of another numerics version): refused,
    /// never analysed. The message names the first problem.
    #[error("{dir}: damaged dataset: {}{}", first(problems), more_blocks(*blocks))]
    Damaged {
        /// The dataset folder.
        dir: String,
        /// Every problem that makes the dataset unusable, block by block (the parts no
        /// marker names last); never empty.
        problems: Vec<Damage>,
        /// How many blocks are damaged (the parts no marker names count as one).
        blocks: usize,
    },
    /// A dataset is analysed before every block is committed.
    #[error("{dir}: dataset incomplete: {committed}/{total} blocks committed")]
    DatasetIncomplete {
        /// The dataset folder.
        dir: String,
        /// Blocks committed.
        committed: u64,
        /// Blocks of the campaign.
        total: u64,
    },
    /// A campaign folder was started, or one of its blocks made, by a build of another
    /// numerics version: continuing would mix runs whose numbers differ.
    #[error("{dir}: {} a build of numerics version {found} and this build makes version {this} (its runs' numbers differ)", numerics_subject(*block))]
    NumericsMismatch {
        /// The campaign folder.
        dir: String,
        /// The block made by the other build (none: the folder's campaign claim).
        block: Option<u64>,
        /// The numerics version found.
        found: u32,
        /// This build's numerics version.
        this: u32,
    },
    /// A campaign is run, without resuming, into a folder that holds a dataset already.
    #[error("{dir} already holds a dataset")]
    DatasetExists {
        /// The folder.
        dir: String,
    },
    /// A folder holds another campaign (another spec) than the one to be run into it.
    #[error("{dir}: {}", held_text(held, this_sha256))]
    OtherCampaign {
        /// The folder.
        dir: String,
        /// The campaign it holds, as its manifest or claim names it (none: only its
        /// block markers tell, by another spec hash).
        held: Option<HeldCampaign>,
        /// SHA-256 of the spec to be run, hex.
        this_sha256: String,
    },
    /// The pool of worker threads could not be made. (The message's "numerical failure"
    /// is the wording of the variant this one replaced, kept so that the CLI's messages
    /// stay as they were.)
    #[error("numerical failure: {source}")]
    WorkerPool {
        /// The number of threads asked for.
        threads: usize,
        /// Rayon's error.
        source: Arc<rayon::ThreadPoolBuildError>,
    },
    /// A controller ([`crate::control`]) is refused: the loop it belongs to and why.
    #[error("controller '{loop_name}': {fault}")]
    Controller {
        /// The loops, as named in the spec (`altitude-hold + yaw-damper`).
        loop_name: String,
        /// What is wrong.
        fault: ControllerFault,
    },
    /// File or stream I/O (disk full, permission denied …): the path and the OS's
    /// message, once.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: String,
        /// The underlying error (also the error's source; the CLI prints it once).
        source: Arc<std::io::Error>,
    },
}

/// The kind of an [`Error`]: what a caller branches on when the fields do not matter
/// (the CLI's exit status, a binding's exception class). One value per kind of cause;
/// more may come.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// [`Error::InvalidInput`], [`Error::RecordsTooShort`], [`Error::TheoryTooLong`]: a
    /// value out of its domain.
    InvalidInput,
    /// [`Error::TrimImpossible`].
    TrimImpossible,
    /// [`Error::TrimNoConvergence`].
    TrimNoConvergence,
    /// [`Error::Spec`].
    Spec,
    /// [`Error::Format`] and [`Error::Content`]: a file's content is not usable.
    Format,
    /// [`Error::Plot`].
    Plot,
    /// [`Error::Damaged`].
    Damaged,
    /// [`Error::DatasetIncomplete`].
    DatasetIncomplete,
    /// [`Error::NumericsMismatch`].
    NumericsMismatch,
    /// [`Error::OtherCampaign`].
    OtherCampaign,
    /// [`Error::DatasetExists`].
    DatasetExists,
    /// [`Error::WorkerPool`].
    WorkerPool,
    /// [`Error::Controller`].
    Controller,
    /// [`Error::Io`]: reading or writing failed; the input was fine.
    Io,
}

/// The campaign a folder holds, as its manifest or campaign claim names it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HeldCampaign {
    /// Its name.
    pub name: String,
    /// SHA-256 of its spec, hex.
    pub spec_sha256: String,
}

/// Why no steady flight exists at a requested condition: the limit the only
/// equilibrium found runs into, with the values.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum TrimLimit {
    /// The climb needs more manifold pressure than the engine's take-off rating.
    TakeOffRating {
        /// Flight-path angle \[rad\].
        gamma_rad: f64,
        /// Airspeed [m/s].
        v_mps: f64,
        /// Altitude \[m\].
        h_m: f64,
        /// Engine speed \[RPM\].
        rpm: f64,
        /// Manifold pressure needed \[inHg\].
        needed_inhg: f64,
        /// The take-off rating \[inHg\].
        limit_inhg: f64,
    },
    /// The descent needs less manifold pressure than closed throttle gives.
    ClosedThrottle {
        /// Flight-path angle \[rad\].
        gamma_rad: f64,
        /// Airspeed [m/s].
        v_mps: f64,
        /// Manifold pressure needed \[inHg\].
        needed_inhg: f64,
        /// Closed throttle \[inHg\].
        limit_inhg: f64,
    },
    /// The angle of attack is outside the attached-flow range of the aerodynamic model
    /// (stall).
    AttachedFlow {
        /// Angle of attack found \[rad\].
        alpha_rad: f64,
        /// The range's lower end \[rad\].
        min_rad: f64,
        /// The range's upper end \[rad\].
        max_rad: f64,
    },
    /// Sideslip or bank beyond a physical steady flight.
    Attitude {
        /// Sideslip found \[rad\].
        beta_rad: f64,
        /// Bank found \[rad\].
        phi_rad: f64,
        /// Largest |sideslip| accepted \[rad\].
        beta_max_rad: f64,
        /// Largest |bank| accepted \[rad\].
        phi_max_rad: f64,
    },
}

impl std::fmt::Display for TrimLimit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrimLimit::TakeOffRating {
                gamma_rad,
                v_mps,
                h_m,
                rpm,
                needed_inhg,
                limit_inhg,
            } => write!(
                f,
                "flight-path angle {gamma_rad} rad at V = {v_mps} m/s, H = {h_m} m needs manifold pressure {needed_inhg:.2} inHg, above the engine's take-off rating {limit_inhg} inHg at {rpm} RPM (a climb the engine cannot give)"
            ),
            TrimLimit::ClosedThrottle {
                gamma_rad,
                v_mps,
                needed_inhg,
                limit_inhg,
            } => write!(
                f,
                "flight-path angle {gamma_rad} rad at V = {v_mps} m/s needs manifold pressure {needed_inhg:.2} inHg, below closed throttle ({limit_inhg} inHg): descent too steep"
            ),
            TrimLimit::AttachedFlow { alpha_rad, .. } => write!(
                f,
                "the only equilibrium found has alpha = {alpha_rad:.4} rad, outside the attached-flow range of the aerodynamic model (stall)"
            ),
            TrimLimit::Attitude {
                beta_rad, phi_rad, ..
            } => write!(
                f,
                "equilibrium found at beta = {beta_rad:.4} rad, phi = {phi_rad:.4} rad is not a physical steady flight"
            ),
        }
    }
}

fn key_prefix(key: &Option<String>) -> String {
    key.as_ref().map_or(String::new(), |k| format!("{k}: "))
}

fn path_prefix(path: &Option<String>) -> String {
    path.as_ref().map_or(String::new(), |p| format!("{p}: "))
}

fn first(problems: &[Damage]) -> String {
    problems.first().map_or(String::new(), Damage::to_string)
}

fn more_blocks(blocks: usize) -> String {
    if blocks > 1 {
        format!("; {blocks} damaged blocks in all")
    } else {
        String::new()
    }
}

fn numerics_subject(block: Option<u64>) -> String {
    match block {
        Some(b) => format!("block {b} was made by"),
        None => "was started by".to_string(),
    }
}

fn held_text(held: &Option<HeldCampaign>, this_sha256: &str) -> String {
    match held {
        Some(h) => format!(
            "holds campaign '{}' with a different spec (sha256 {}, this one {this_sha256})",
            h.name, h.spec_sha256
        ),
        None => "holds blocks of another campaign".to_string(),
    }
}

impl Error {
    /// Shorthand for [`Error::InvalidInput`].
    pub fn invalid(what: impl Into<String>, why: impl Into<String>) -> Self {
        Error::InvalidInput {
            what: what.into(),
            why: why.into(),
        }
    }

    /// Shorthand for [`Error::Io`]: `source` met at `path`.
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.display().to_string(),
            source: Arc::new(source),
        }
    }

    /// Shorthand for [`Error::Format`]: the codec error `source` of the file at `path`.
    pub(crate) fn format(
        path: Option<&std::path::Path>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        Error::Format {
            path: path.map(|p| p.display().to_string()),
            source: Arc::new(source),
        }
    }

    /// Shorthand for [`Error::Spec`]: `message` about `key` (none: the whole file) of
    /// the campaign file `file`.
    /// A dataset whose file `path` cannot be read as what it must be (a FIFO, not a
    /// marker, malformed JSON): [`Error::Damaged`] with one [`Damage::Unreadable`].
    pub(crate) fn unreadable(path: &std::path::Path, why: impl Into<String>) -> Self {
        Error::Damaged {
            dir: path
                .parent()
                .map(|d| d.display().to_string())
                .unwrap_or_default(),
            problems: vec![Damage::Unreadable {
                path: path.display().to_string(),
                why: why.into(),
            }],
            blocks: 1,
        }
    }

    pub(crate) fn spec(file: &str, key: Option<&str>, message: impl Into<String>) -> Self {
        Error::Spec {
            file: file.to_string(),
            key: key.map(str::to_string),
            message: message.into(),
        }
    }

    /// The kind of this error (of its cause, for [`Error::CellTrim`]).
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::InvalidInput { .. }
            | Error::RecordsTooShort { .. }
            | Error::TheoryTooLong { .. } => ErrorKind::InvalidInput,
            Error::TrimImpossible { .. } => ErrorKind::TrimImpossible,
            Error::TrimNoConvergence { .. } => ErrorKind::TrimNoConvergence,
            Error::CellTrim { source, .. } => source.kind(),
            Error::Spec { .. } => ErrorKind::Spec,
            Error::Format { .. } | Error::Content { .. } => ErrorKind::Format,
            Error::Plot { .. } => ErrorKind::Plot,
            Error::Damaged { .. } => ErrorKind::Damaged,
            Error::DatasetIncomplete { .. } => ErrorKind::DatasetIncomplete,
            Error::NumericsMismatch { .. } => ErrorKind::NumericsMismatch,
            Error::OtherCampaign { .. } => ErrorKind::OtherCampaign,
            Error::DatasetExists { .. } => ErrorKind::DatasetExists,
            Error::WorkerPool { .. } => ErrorKind::WorkerPool,
            Error::Controller { .. } => ErrorKind::Controller,
            Error::Io { .. } => ErrorKind::Io,
        }
    }

    /// For [`Error::Format`], [`Error::Content`] and [`Error::Plot`], the message without
    /// its `output: ` head (what another message quotes).
    pub(crate) fn output_detail(&self) -> Option<String> {
        match self {
            Error::Format { path, source } => Some(format!("{}{source}", path_prefix(path))),
            Error::Content { path, what } => Some(format!("{}{what}", path_prefix(path))),
            Error::Plot { message } => Some(format!("plot: {message}")),
            _ => None,
        }
    }
}

/// Check that `value` is finite, naming it in the error.
pub fn require_finite(what: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::invalid(
            what,
            format!("must be a finite number, got {value}"),
        ))
    }
}

/// Check that `value` is finite and strictly positive.
pub fn require_positive(what: &str, value: f64) -> Result<f64> {
    require_finite(what, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(what, format!("must be > 0, got {value}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One error of every variant, each with the kind it must have.
    fn samples() -> Vec<(Error, ErrorKind)> {
        let io = || std::io::Error::new(std::io::ErrorKind::StorageFull, "disk full");
        let impossible = Error::TrimImpossible {
            limit: TrimLimit::AttachedFlow {
                alpha_rad: 0.5,
                min_rad: -0.2,
                max_rad: 0.35,
            },
        };
        vec![
            (
                Error::invalid("speed", "must be > 0"),
                ErrorKind::InvalidInput,
            ),
            (impossible.clone(), ErrorKind::TrimImpossible),
            (
                Error::TrimNoConvergence {
                    iterations: 50,
                    residual: 1.0,
                    tolerance: 1e-10,
                    why: "stalled".into(),
                },
                ErrorKind::TrimNoConvergence,
            ),
            (
                Error::CellTrim {
                    file: "c.toml".into(),
                    cell: 3,
                    speed_mps: 45.0,
                    altitude_m: 20000.0,
                    flaps_rad: 0.0,
                    rpm: 1800.0,
                    gamma_rad: 0.0,
                    source: Box::new(impossible),
                },
                ErrorKind::TrimImpossible,
            ),
            (
                Error::spec("c.toml", Some("campaign.replicates"), "too many"),
                ErrorKind::Spec,
            ),
            (Error::format(None, std::fmt::Error), ErrorKind::Format),
            (
                Error::Content {
                    path: Some("m.json".into()),
                    what: "no spec_as_given".into(),
                },
                ErrorKind::Format,
            ),
            (
                Error::Plot {
                    message: "backend".into(),
                },
                ErrorKind::Plot,
            ),
            (
                Error::Damaged {
                    dir: "ds".into(),
                    problems: vec![Damage::Missing("runs/part-000001.parquet".into())],
                    blocks: 1,
                },
                ErrorKind::Damaged,
            ),
            (
                Error::DatasetIncomplete {
                    dir: "ds".into(),
                    committed: 3,
                    total: 24,
                },
                ErrorKind::DatasetIncomplete,
            ),
            (
                Error::NumericsMismatch {
                    dir: "ds".into(),
                    block: Some(4),
                    found: 1,
                    this: 5,
                },
                ErrorKind::NumericsMismatch,
            ),
            (
                Error::OtherCampaign {
                    dir: "ds".into(),
                    held: None,
                    this_sha256: "ab".into(),
                },
                ErrorKind::OtherCampaign,
            ),
            (
                Error::WorkerPool {
                    threads: 4,
                    source: Arc::new(
                        rayon::ThreadPoolBuilder::new()
                            .num_threads(1)
                            .spawn_handler(|_| Err(std::io::Error::other("no threads")))
                            .build()
                            .unwrap_err(),
                    ),
                },
                ErrorKind::WorkerPool,
            ),
            (Error::io(std::path::Path::new("/x"), io()), ErrorKind::Io),
            (
                Error::RecordsTooShort {
                    column: "ug".into(),
                    samples: 100,
                    nperseg: 512,
                },
                ErrorKind::InvalidInput,
            ),
            (
                Error::TheoryTooLong {
                    lags: 2048,
                    holds: 200_000,
                    max: 50_000_000,
                },
                ErrorKind::InvalidInput,
            ),
            (
                Error::DatasetExists { dir: "/x".into() },
                ErrorKind::DatasetExists,
            ),
            (
                Error::Controller {
                    loop_name: "yaw-damper".into(),
                    fault: ControllerFault::UnknownInput {
                        name: "de".into(),
                        expected: &["de_rad"],
                    },
                },
                ErrorKind::Controller,
            ),
        ]
    }

    /// The variant's position in the declaration; no wildcard, so that a new variant
    /// does not compile until it has a sample here.
    fn variant(e: &Error) -> usize {
        match e {
            Error::InvalidInput { .. } => 0,
            Error::TrimImpossible { .. } => 1,
            Error::TrimNoConvergence { .. } => 2,
            Error::CellTrim { .. } => 3,
            Error::Spec { .. } => 4,
            Error::Format { .. } => 5,
            Error::Content { .. } => 6,
            Error::Plot { .. } => 7,
            Error::Damaged { .. } => 8,
            Error::DatasetIncomplete { .. } => 9,
            Error::NumericsMismatch { .. } => 10,
            Error::OtherCampaign { .. } => 11,
            Error::WorkerPool { .. } => 12,
            Error::Io { .. } => 13,
            Error::RecordsTooShort { .. } => 14,
            Error::TheoryTooLong { .. } => 15,
            Error::DatasetExists { .. } => 16,
            Error::Controller { .. } => 17,
        }
    }

    /// `kind()` maps every variant to its kind (a wrapped trim failure to the kind of
    /// the trim's failure), and a clone keeps the kind and the message. Fails, e.g.,
    /// when `CellTrim` is given a kind of its own (`Spec`, as "cannot be trimmed" was
    /// reported before), or `Io` is counted among the `Format` errors (the CLI's exit
    /// status 3 would be lost).
    #[test]
    fn kind_maps_every_variant() {
        let samples = samples();
        let seen: std::collections::BTreeSet<usize> =
            samples.iter().map(|(e, _)| variant(e)).collect();
        assert_eq!(seen, (0..18).collect(), "one sample per variant");
        for (e, kind) in &samples {
            assert_eq!(e.kind(), *kind, "{e:?}");
            let c = e.clone();
            assert_eq!((c.kind(), c.to_string()), (*kind, e.to_string()));
            assert!(!e.to_string().contains("--"), "no CLI advice: {e}");
        }
    }

    /// A malformed campaign names its file and the key path as fields, and the message
    /// is made of them. Fails when the key is flattened into the message again
    /// (`spec_err` building `key: None` with "key: why" as the message, which prints
    /// the same line).
    #[test]
    fn spec_error_carries_its_key() {
        let head = "[campaign]\nname = \"t\"\nreplicates = 2\nduration = 20.0\n";
        for (extra, want) in [
            (
                "[integrator]\nmethod = \"rk4\"\nstep = -0.01\n",
                "integrator.step",
            ),
            (
                "[operating_point]\nspeed = [45.0, -1.0]\n",
                "operating_point.speed[1]",
            ),
        ] {
            let e =
                crate::campaign::Campaign::parse(&format!("{head}{extra}"), "t.toml").unwrap_err();
            match &e {
                Error::Spec { file, key, message } => {
                    assert_eq!((file.as_str(), key.as_deref()), ("t.toml", Some(want)));
                    assert!(!message.contains(want), "{message}");
                    assert_eq!(e.to_string(), format!("t.toml: {want}: {message}"));
                }
                other => panic!("{other:?}"),
            }
        }
        // A TOML syntax error is the file's, with no key.
        let e = crate::campaign::Campaign::parse("[campaign", "t.toml").unwrap_err();
        assert!(matches!(&e, Error::Spec { key: None, .. }), "{e:?}");
    }
}
