//! Campaigns: a TOML grid of settings × replicates, run in parallel in blocks,
//! streamed to a Parquet dataset that notebooks read as it stands.
//!
//! # Numbering and seeding
//! `run_index = replicate × n_cells + cell_index`. With common random numbers (the
//! default) run (cell c, replicate r) draws its noise from replicate-r streams, so every
//! cell's replicate r flies through the same turbulence; with
//! `common_random_numbers = false` the streams are those of `run_index`.
//!
//! # Blocks, resume, shards
//! Runs are grouped in blocks of `block_size` consecutive run indices. A block's parts
//! (`runs/`, `psd/`, `timeseries/part-NNNNNN.parquet`) are each written atomically; then
//! its marker `_blocks/block-NNNNNN.json` is written atomically: a block is committed
//! exactly when its marker exists. Re-running the same campaign into the same folder
//! skips committed blocks (`--resume`), so nothing is duplicated or lost; `--shard I/N`
//! runs the blocks b with b mod N = I. A folder holding a different campaign (other
//! spec hash) is refused.

//!
//! # Files
//! [`spec`] the TOML form; [`expand`] the grid into cells; `rows` a finished run's
//! statistics; `trims` one trim per operating point; [`executor`] blocks in parallel;
//! [`slurm`] job arrays. The dataset's format is [`crate::dataset`]'s.

mod axes;
mod claiming;
mod controller;
pub mod executor;
pub mod expand;
mod initial;
mod rows;
pub mod slurm;
pub mod spec;
mod trims;
mod written;

use crate::error::{Error, Result};
use crate::sim::RunSpec;
use crate::welch::WelchConfig;
use expand::Cell;
use sha2::{Digest, Sha256};
use spec::{CampaignSpec, TimeseriesSetting};
use std::path::Path;

pub use executor::{execute, ExecOptions, Observer, Summary};
pub use rows::startup_samples;
pub(crate) use trims::trims;
pub(crate) use trims::trims_checked;
pub use written::cell_columns;

/// Most cells a campaign may expand into.
pub const MAX_CELLS: usize = 100_000;
/// Most runs a campaign may have (cells × replicates).
pub const MAX_RUNS: u64 = 100_000_000;
/// Most runs a block may hold.
pub const MAX_BLOCK_SIZE: u64 = 100_000;
/// Longest campaign name \[characters\].
pub const MAX_NAME_CHARS: usize = 256;

/// A parsed, validated and expanded campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// Where it was read from (for messages).
    pub file: String,
    /// The file as given.
    pub raw: String,
    /// SHA-256 of `raw`, hex.
    pub sha256: String,
    /// Parsed spec.
    pub spec: CampaignSpec,
    /// Expanded cells.
    pub cells: Vec<Cell>,
}

impl Campaign {
    /// Read and expand a campaign file.
    pub fn load(path: &Path) -> Result<Self> {
        use crate::sim::limits::{read_text_file, ReadRefusal};
        let raw = read_text_file(path).map_err(|e| match e {
            // Bytes that are not text, a FIFO, a device or a huge file are bad input,
            // not an I/O failure.
            ReadRefusal::Refused(why) if why.contains("UTF-8") => Error::spec(
                &path.display().to_string(),
                None,
                "not UTF-8 text (a campaign file is TOML)",
            ),
            ReadRefusal::Refused(why) => Error::spec(&path.display().to_string(), None, why),
            ReadRefusal::Io(e) => Error::io(path, e),
        })?;
        Self::parse(&raw, &path.display().to_string())
    }

    /// Parse and expand campaign text; `file` names it in messages.
    pub fn parse(raw: &str, file: &str) -> Result<Self> {
        let spec: CampaignSpec =
            toml::from_str(raw).map_err(|e| Error::spec(file, None, e.to_string().trim_end()))?;
        let cells = expand::expand(&spec, file)?;
        if let Ok(written) = toml::from_str::<toml::Table>(raw) {
            expand::refuse_ignored_keys(&written, &cells, file)?;
        }
        let c = &spec.campaign;
        let n_runs = (cells.len() as u64).checked_mul(c.replicates);
        if n_runs.is_none_or(|n| n > MAX_RUNS) {
            return Err(Error::spec(
                file,
                Some("campaign.replicates"),
                format!(
                    "{} cells x {} replicates exceed the limit of {MAX_RUNS} runs",
                    cells.len(),
                    c.replicates
                ),
            ));
        }
        let n_rec = ((c.duration - c.warmup) * c.output_rate).floor() as usize + 1;
        if n_rec < c.psd.nperseg {
            return Err(Error::spec(
                file,
                Some("campaign.psd.nperseg"),
                format!(
                    "{} samples exceed the {n_rec} recorded after the warm-up (duration {} s, warmup {} s at {} Hz)",
                    c.psd.nperseg, c.duration, c.warmup, c.output_rate
                ),
            ));
        }
        if !cells.iter().any(|cell| cell.rotational) {
            let ts = match &c.timeseries {
                TimeseriesSetting::Table(t) => t.channels.clone().unwrap_or_default(),
                _ => vec![],
            };
            let named = c.psd.channels.iter().map(|n| ("campaign.psd.channels", n));
            let named = named.chain(ts.iter().map(|n| ("campaign.timeseries.channels", n)));
            for (key, ch) in named {
                if crate::sim::ROT_CHANNELS.contains(&ch.as_str()) {
                    return Err(Error::spec(
                        file,
                        Some(key),
                        format!("channel \"{ch}\" is a rotational gust and no cell has them; set turbulence.rotational = true"),
                    ));
                }
            }
        }
        Ok(Campaign::assemble(file, raw, spec, cells))
    }

    /// The campaign of `raw` (its hash computed) with its parsed spec and cells.
    fn assemble(file: &str, raw: &str, spec: CampaignSpec, cells: Vec<Cell>) -> Campaign {
        Campaign {
            file: file.to_string(),
            raw: raw.to_string(),
            sha256: hex(&Sha256::digest(raw.as_bytes())),
            spec,
            cells,
        }
    }

    /// The trim of every cell, or an error naming the first cell that cannot be trimmed
    /// (what `execute` checks before it writes anything), and the number computed (one
    /// per distinct operating point).
    pub fn trims(&self) -> Result<(Vec<crate::trim::TrimPoint>, usize)> {
        trims_checked(self)
    }

    /// Number of cells.
    pub fn n_cells(&self) -> u64 {
        self.cells.len() as u64
    }
    /// Number of runs (cells × replicates).
    pub fn n_runs(&self) -> u64 {
        self.n_cells() * self.spec.campaign.replicates
    }
    /// Runs per block.
    pub fn block_size(&self) -> u64 {
        self.spec.campaign.block_size
    }
    /// Number of blocks.
    pub fn n_blocks(&self) -> u64 {
        self.n_runs().div_ceil(self.block_size())
    }
    /// Run indices of block `b`.
    pub fn block_runs(&self, b: u64) -> std::ops::Range<u64> {
        let lo = b * self.block_size();
        lo..(lo + self.block_size()).min(self.n_runs())
    }
    /// Runs of the blocks of `shard` (what its progress counts to).
    pub fn shard_runs(&self, shard: Shard) -> u64 {
        (0..self.n_blocks())
            .filter(|b| b % shard.count == shard.index)
            .map(|b| self.block_runs(b).count() as u64)
            .sum()
    }
    /// The Welch configuration of the campaign's PSDs.
    pub fn welch_config(&self) -> WelchConfig {
        let p = &self.spec.campaign.psd;
        WelchConfig {
            nperseg: p.nperseg,
            noverlap: (p.overlap * p.nperseg as f64).round() as usize,
        }
    }
    /// Samples skipped as warm-up before statistics and PSDs.
    pub fn warmup_samples(&self) -> usize {
        let c = &self.spec.campaign;
        (c.warmup * c.output_rate).ceil() as usize
    }
    /// Samples a completed run records after the warm-up.
    pub fn samples_after_warmup(&self) -> usize {
        let c = &self.spec.campaign;
        (c.duration * c.output_rate + 1e-9).floor() as usize + 1 - self.warmup_samples()
    }
    /// Has any cell rotational gusts?
    pub fn rotational(&self) -> bool {
        self.cells.iter().any(|c| c.rotational)
    }
    /// The channels the campaign's datasets carry ([`crate::sim::written_channels`]).
    pub fn written_channels(&self) -> &'static [&'static str] {
        crate::sim::written_channels(self.rotational())
    }
    /// Time-series selection of the campaign: (decimation, channel names), none when off.
    pub fn timeseries_selection(&self) -> Option<(u64, Vec<String>)> {
        let all = || {
            self.written_channels()
                .iter()
                .skip(1)
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
        };
        match &self.spec.campaign.timeseries {
            TimeseriesSetting::Off => None,
            TimeseriesSetting::Word(w) if w == "off" => None,
            TimeseriesSetting::Word(_) => Some((1, all())),
            TimeseriesSetting::Table(tt) => Some((
                tt.decimate,
                tt.channels
                    .clone()
                    .unwrap_or_else(all)
                    .into_iter()
                    .filter(|c| c != "time_s")
                    .collect(),
            )),
        }
    }
    /// (cell, replicate, run spec) of run `run_index`.
    pub fn run(&self, run_index: u64) -> (&Cell, u64, RunSpec) {
        let n = self.n_cells();
        let (cell, rep) = ((run_index % n) as usize, run_index / n);
        let c = &self.cells[cell];
        let stream = if self.spec.campaign.common_random_numbers {
            rep
        } else {
            run_index
        };
        (
            c,
            rep,
            RunSpec {
                replicate: stream,
                ..c.run.clone()
            },
        )
    }
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// `I/N`: this process runs the blocks b with b mod N = I.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// I, 0 ≤ I < N.
    pub index: u64,
    /// N ≥ 1.
    pub count: u64,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl std::str::FromStr for Shard {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let bad = || Error::invalid("shard", format!("expected I/N with 0 <= I < N, got '{s}'"));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}
