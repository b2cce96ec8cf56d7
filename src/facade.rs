//! The library's front door: one function per job, as the CLI and the Python package
//! call them ([`crate`]'s top level re-exports them). Each takes a spec or a path and an
//! options value and returns a typed result or an [`Error`]; nothing prints.
//!
//! | function | what it does |
//! |---|---|
//! | [`trim`] | exact steady-flight trim of the FDC Beaver |
//! | [`linearize`] | trim, then A, B, C, D and the modes (fixed states removed first) |
//! | [`bode`] | frequency responses of the linear model at a trim |
//! | [`simulate`] | one run (trim → aircraft + turbulence filters → channels) |
//! | [`execute`] | a campaign into a dataset folder (blocks in parallel, resume, shards) |
//! | [`open`] | a dataset folder: its manifest and committed blocks |
//! | [`analyze`] | a dataset's verdicts against theory |
//! | [`verify`] | a dataset's integrity against its block markers |
//! | [`check_series`] | records made elsewhere against sampled turbulence theory |

use crate::analysis::{Analysis, AnalyzeOptions};
use crate::bode::{Bode, BodeRequest};
use crate::campaign::{Campaign, ExecOptions, Summary};
use crate::check_series::{CheckOptions, SeriesCheck, SeriesSpec};
use crate::dataset::integrity::{check_dataset, Damage};
use crate::dataset::reader::Dataset;
use crate::error::Result;
use crate::fixed::FixedStates;
use crate::linearize::{LinearModel, Mode};
use crate::model::Beaver;
use crate::sim::{RunOutput, RunSpec};
use crate::trim::{TrimPoint, TrimSpec};
use std::path::Path;

/// Trim the FDC Beaver at `spec` (ACTRIM's job).
///
/// ```
/// let t = beaver_mc::trim(&beaver_mc::trim::TrimSpec::default())?; // CR4520
/// assert!(t.residual < 1e-10);
/// # Ok::<(), beaver_mc::Error>(())
/// ```
pub fn trim(spec: &TrimSpec) -> Result<TrimPoint> {
    crate::trim::trim(&Beaver::fdc(), spec)
}

/// A trim, the linear model at it, and its modes.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Linearization {
    /// The trim the model is taken at.
    pub trim: TrimPoint,
    /// A, B, C, D over all 12 states and 12 inputs (central differences).
    pub model: LinearModel,
    /// States held fixed (removed before the modes).
    pub fixed: FixedStates,
    /// The longitudinal and lateral modes (of the reduced blocks when states are fixed).
    pub modes: Vec<Mode>,
}

/// Trim at `spec`, linearise there (ACLIN's job) and find the modes, with the states
/// of `fixed` removed first.
///
/// ```
/// use beaver_mc::fixed::FixedStates;
/// let lin = beaver_mc::linearize(&Default::default(), FixedStates::NONE)?;
/// assert!(lin.modes.iter().any(|m| m.name.contains("short")));
/// # Ok::<(), beaver_mc::Error>(())
/// ```
pub fn linearize(spec: &TrimSpec, fixed: FixedStates) -> Result<Linearization> {
    let model = Beaver::fdc();
    let t = crate::trim::trim(&model, spec)?;
    let lin = crate::linearize::linearize(&model, &t.x.to_vector(), &t.u.to_vector());
    let modes = if fixed.is_empty() {
        lin.modes()
    } else {
        crate::fixed::modes(&lin, fixed)
    };
    Ok(Linearization {
        trim: t,
        model: lin,
        fixed,
        modes,
    })
}

/// The frequency response of the linear model at the trim `spec` for `request`.
///
/// ```
/// use beaver_mc::bode::BodeRequest;
/// let b = beaver_mc::bode(&Default::default(), &BodeRequest::new("elevator"))?;
/// assert_eq!(b.frequency_radps.len(), 200);
/// # Ok::<(), beaver_mc::Error>(())
/// ```
pub fn bode(spec: &TrimSpec, request: &BodeRequest) -> Result<Bode> {
    let model = Beaver::fdc();
    let t = crate::trim::trim(&model, spec)?;
    let lin = crate::linearize::linearize(&model, &t.x.to_vector(), &t.u.to_vector());
    crate::bode::bode(&lin, request)
}

/// One run: trim (or the saved start), then the aircraft and its turbulence filters
/// integrated, the channels recorded ([`crate::sim::simulate`]).
///
/// ```
/// use beaver_mc::integrate::{Method, Settings};
/// use beaver_mc::sim::{RunBuilder, Status};
/// let spec = RunBuilder::new()
///     .duration_s(2.0)
///     .integrator(Settings::fixed(Method::Rk4, 0.01))
///     .build()?;
/// let out = beaver_mc::simulate(&spec)?;
/// assert_eq!(out.status, Status::Completed);
/// # Ok::<(), beaver_mc::Error>(())
/// ```
pub fn simulate(spec: &RunSpec) -> Result<RunOutput> {
    crate::sim::simulate(spec)
}

/// Run a campaign (this shard's uncommitted blocks) into `opts.out`
/// ([`crate::campaign::execute`]); see the crate's front page for an example.
pub fn execute(campaign: &Campaign, opts: &ExecOptions) -> Result<Summary> {
    crate::campaign::execute(campaign, opts)
}

/// Open the dataset at `dir`: its manifest as written and its committed blocks (the
/// rows are read through [`Dataset::runs`] and [`Dataset::psds`]).
pub fn open(dir: &Path) -> Result<Dataset> {
    Dataset::open(dir)
}

/// Analyse the dataset at `dir` against theory ([`crate::analysis::analyze`]).
pub fn analyze(dir: &Path, opts: &AnalyzeOptions) -> Result<Analysis> {
    crate::analysis::analyze(dir, opts)
}

/// What [`verify`] found.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Verification {
    /// Committed blocks.
    pub blocks_committed: u64,
    /// Blocks of the campaign.
    pub blocks_total: u64,
    /// Problems by block (`u64::MAX`: not of one block, e.g. a stray file).
    pub problems: Vec<(u64, Vec<Damage>)>,
}

impl Verification {
    /// Is every committed part as its marker records it (warnings aside)?
    pub fn intact(&self) -> bool {
        !self
            .problems
            .iter()
            .flat_map(|(_, d)| d)
            .any(Damage::is_fatal)
    }
}

/// Check every committed part of the dataset at `dir` against its block's marker: size,
/// rows, SHA-256, numerics version ([`crate::dataset::integrity`]).
pub fn verify(dir: &Path) -> Result<Verification> {
    let ds = Dataset::open(dir)?;
    Ok(Verification {
        blocks_committed: ds.markers.len() as u64,
        blocks_total: ds.n_blocks,
        problems: check_dataset(dir)?,
    })
}

/// Judge the records in the Parquet or CSV file at `path` against sampled turbulence
/// theory with `analyze`'s statistics ([`crate::check_series::check_series`]; records
/// in memory: [`crate::check_series::check_records`]).
pub fn check_series(path: &Path, specs: &[SeriesSpec], opts: &CheckOptions) -> Result<SeriesCheck> {
    crate::check_series::check_series(path, specs, opts)
}
