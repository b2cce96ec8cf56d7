//! # beaver-mc
//!
//! Monte-Carlo turbulence batch and statistics engine around the nonlinear DHC-2
//! "Beaver" model of Rauw's FDC toolbox (aerodynamic data of Tjee & Mulder): the
//! aircraft flown open-loop through Dryden turbulence thousands of times, in parallel,
//! with seeded noise, into a Parquet dataset, judged against theory.
//!
//! # The pipeline
//!
//! | stage | module | what it does |
//! |---|---|---|
//! | numerics | [`numerics`] | the `Real` trait, SIMD lanes and the AVX dispatch, fdlibm ports |
//! | model | [`model`] | dx/dt = f(x, u) in FDC order, generic over `f64` and SIMD lanes |
//! | trim, linearise | [`mod@trim`], [`mod@linearize`] | exact equilibria (ACTRIM's job); A, B, C, D and the modes (ACLIN's job) |
//! | Bode plots | [`mod@bode`] | frequency responses of the linear model, their JSON and picture |
//! | fixed states | [`fixed`] | states held at their initial values; the linear model without them |
//! | turbulence | [`turbulence`] | noise streams, Dryden filters, spectra and their sampled forms |
//! | integrate | [`integrate`] | euler, rk4, rk23, rk45, rk45-fehlberg, adams, gear |
//! | one run | [`sim`] | trim → integrate aircraft + filters → recorded channels |
//! | a campaign | [`campaign`] | a TOML grid × replicates, expanded into cells, run in blocks |
//! | the dataset | [`dataset`] | the on-disk format: runs/, psd/, timeseries/, stats/, markers, manifest |
//! | analysis | [`analysis`] | ensemble verdicts against theory, `stats/` tables, the report |
//! | statistics | [`welch`], [`stats`] | Welch PSD; ensemble tests, linear response theory |
//! | pictures | [`plot`] | the pieces every picture shares (font, PNG, PSD panels) |
//! | foreign records | [`mod@check_series`] | records made elsewhere judged by the same statistics |
//!
//! # The front door
//!
//! One function per job, as the CLI and the Python package call them: [`trim()`],
//! [`linearize()`], [`bode()`], [`simulate()`], [`execute()`], [`open()`],
//! [`analyze()`], [`verify()`], [`check_series()`]. Their options are
//! `#[non_exhaustive]` structs with setters ([`analysis::AnalyzeOptions`],
//! [`campaign::ExecOptions`], [`check_series::CheckOptions`], [`bode::BodeRequest`]); a
//! run spec is made by [`sim::RunBuilder`]. Errors are [`Error`] values; nothing prints.
//! The modules below are the layers of `docs/design/architecture.md` (imports run one
//! way, checked by `tests/it/architecture.rs`).
//!
//! Design notes: `docs/design/` (model, turbulence, architecture, style); the dataset
//! contract: `docs/dataset.md`; determinism and numerics: `docs/numerics.md`.
//!
//! # One run
//!
//! OLOOP2 (CR4520, L = 150 m, σ = 1 m/s), here 5 s with rk4 at 0.01 s:
//!
//! ```
//! use beaver_mc::integrate::{Method, Settings};
//! use beaver_mc::sim::{simulate, RunSpec, Status};
//!
//! let spec = RunSpec {
//!     duration_s: 5.0,
//!     integrator: Settings::fixed(Method::Rk4, 0.01),
//!     ..RunSpec::default()
//! };
//! let out = simulate(&spec)?;
//! assert_eq!(out.status, Status::Completed);
//! let wg = out.channel("wg_mps").unwrap(); // vertical gust [m/s], 50 Hz
//! assert_eq!(wg.len(), 251);
//! # Ok::<(), beaver_mc::Error>(())
//! ```
//!
//! # Parse → execute → analyze a small campaign
//!
//! ```
//! use beaver_mc::analysis::{analyze, AnalyzeOptions};
//! use beaver_mc::campaign::{execute, Campaign, ExecOptions};
//!
//! let spec = r#"
//!     [campaign]
//!     name = "doc"
//!     replicates = 8
//!     duration = 20.0
//!     [campaign.psd]
//!     nperseg = 256
//!     channels = ["ug_mps", "vg_mps", "wg_mps"]
//!     [integrator]
//!     method = "rk4"
//!     step = 0.01
//! "#;
//! let campaign = Campaign::parse(spec, "doc.toml")?;
//! let dir = std::env::temp_dir().join(format!("beaver-mc-doc-{}", std::process::id()));
//! # let _ = std::fs::remove_dir_all(&dir);
//! let summary = execute(&campaign, &ExecOptions::new(&dir))?;
//! assert_eq!(summary.failed(), 0);
//! let analysis = analyze(&dir, &AnalyzeOptions::default())?;
//! assert!(analysis.pass); // the gusts agree with Dryden theory
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), beaver_mc::Error>(())
//! ```
//!
//! The library never prints; progress reaches the caller through
//! [`campaign::Observer`].
#![deny(missing_docs)]
// Units in brackets after a quantity are escaped ("Altitude \[m\]"), so every other
// bracket is an intra-doc link that must resolve.
#![deny(rustdoc::broken_intra_doc_links)]
// Numerical kernels index several arrays in lockstep; index loops read as the formulas do.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod bode;
pub mod campaign;
pub mod check_series;
pub mod control;
pub mod dataset;
pub mod error;
mod facade;
pub mod fixed;
pub mod integrate;
pub mod linearize;
pub mod model;
pub mod names;
pub mod numerics;
pub mod plot;
pub mod sim;
pub mod stats;
pub mod trim;
pub mod turbulence;
pub mod welch;

pub use error::{Error, ErrorKind};
pub use facade::{
    analyze, bode, check_series, execute, linearize, open, simulate, trim, verify, Linearization,
    Verification,
};
