//! The tables of a block — `runs/`, `psd/`, `timeseries/`, `crossings/` — declared once: the column
//! names (also those the reader looks up: [`stat_column`], [`startup_column`]), types
//! and nullability, and the writer that makes a block's parts and commits it.

use super::blocks::{marker_path, part_name, BlockMarker, NUMERICS_VERSION};
use super::digest::PartRecord;
use super::parquet::{write_atomic, write_batches};
use super::staging::{roll_forward, staged_path};
use super::table::{Col, Table};
use crate::error::Result;
use crate::sim::{Status, GUST_CHANNELS, STARTUP_CHANNELS};
use crate::welch::WelchConfig;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;

/// What the block writer needs to know of a campaign, as plain values: the format sits
/// below the runner (`campaign` makes this once per campaign, `Campaign::block_context`).
#[derive(Debug, Clone)]
pub struct BlockContext {
    /// SHA-256 of the spec as given (hex), written into every part and marker.
    pub spec_sha256: String,
    /// The campaign seed.
    pub seed: u64,
    /// Runs per block.
    pub block_size: u64,
    /// Runs of the campaign.
    pub n_runs: u64,
    /// The output rate of the recorded channels \[Hz\].
    pub output_rate_hz: f64,
    /// The Welch set-up of the PSDs.
    pub welch: WelchConfig,
    /// The channels of `psd/`, in the order of [`RunRecord::psd`].
    pub psd_channels: Vec<String>,
    /// The recorded channels, `time_s` first ([`RunRecord::ch_stats`] without it).
    pub written_channels: &'static [&'static str],
    /// The channels of `timeseries/` (none: no time series).
    pub timeseries_channels: Option<Vec<String>>,
    /// The rotational gusts' start-up columns are written.
    pub rotational: bool,
    /// A closed-loop campaign: the `saturated_fraction` column is written.
    pub controller: bool,
    /// The settings columns of `runs/`, one value per cell, in column order.
    pub cell_columns: Vec<CellColumn>,
}

impl BlockContext {
    /// Run indices of block `b`.
    pub fn block_runs(&self, b: u64) -> Range<u64> {
        let lo = b * self.block_size;
        lo..(lo + self.block_size).min(self.n_runs)
    }
}

/// A settings column of `runs/`: its name and one value per cell (every run of a cell
/// has its cell's value).
#[derive(Debug, Clone, PartialEq)]
pub struct CellColumn {
    /// Column name.
    pub name: &'static str,
    /// Values by cell index.
    pub values: CellValues,
}

/// The values of a [`CellColumn`] by cell index.
#[derive(Debug, Clone, PartialEq)]
pub enum CellValues {
    /// Numbers; NaN ("does not apply") written as null.
    Numbers(Vec<f64>),
    /// Names (strings).
    Names(Vec<String>),
}

/// A per-run statistic of a recorded channel after the warm-up (`runs/` columns
/// `<channel>_<stat>`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stat {
    /// Mean.
    Mean,
    /// Variance about the mean (1/n).
    Var,
    /// Smallest value.
    Min,
    /// Largest value.
    Max,
}

impl Stat {
    /// In the order of [`RunRecord::ch_stats`].
    pub const ALL: [Stat; 4] = [Stat::Mean, Stat::Var, Stat::Min, Stat::Max];
    /// Column suffix.
    pub fn suffix(self) -> &'static str {
        match self {
            Stat::Mean => "mean",
            Stat::Var => "var",
            Stat::Min => "min",
            Stat::Max => "max",
        }
    }
}

/// The `runs/` column of statistic `s` of `channel`.
pub fn stat_column(channel: &str, s: Stat) -> String {
    format!("{channel}_{}", s.suffix())
}

/// The `runs/` column of a gust channel's predicted mean square (per-step noise).
pub fn predicted_column(gust: &str) -> String {
    format!("{gust}_ms_predicted")
}

/// The `runs/` column of a gust channel's start-up mean square.
pub fn startup_column(gust: &str) -> String {
    format!("{gust}_ms_startup")
}

/// One row of `runs/` (with its PSDs and decimated time series): what a block keeps
/// of a finished run — its summary, never the full time series
/// (memory per block is independent of the run length unless time series are asked).
pub struct RunRecord {
    /// Run index.
    pub run_index: u64,
    /// Cell index.
    pub cell: u64,
    /// Replicate.
    pub replicate: u64,
    /// How the run ended.
    pub status: Status,
    /// Why, when not completed.
    pub message: String,
    /// Time reached \[s\].
    pub t_end_s: f64,
    /// Solver work.
    pub stats: crate::integrate::Stats,
    /// Residual of the trim it started from (NaN: none).
    pub trim_residual: f64,
    /// Mean, var, min, max per channel (CHANNELS without time_s), after the warm-up.
    pub ch_stats: Vec<[f64; 4]>,
    /// Mean square of ug, vg, wg over the start-up window (docs/design/turbulence.md §3.1 test 7).
    pub startup_ms: [f64; 6],
    /// Per-step noise through constant filters: the run's own predicted mean square of
    /// ug, vg, wg after the warm-up ([`crate::turbulence::per_step::Predictor`]); NaN
    /// otherwise.
    pub predicted_ms: [f64; 3],
    /// A closed-loop run's fraction of output times with an actuator at a position or
    /// rate limit (NaN in open loop).
    pub saturated_fraction: f64,
    /// Welch PSD per PSD channel (completed runs only).
    pub psd: Vec<Vec<f64>>,
    /// Decimated time series: time, then the selected channels.
    pub ts: Option<Vec<Vec<f64>>>,
    /// Crossing statistics per `campaign.crossings` channel (completed turbulent runs).
    pub crossings: Vec<ChannelCrossings>,
    /// Wall time of the run \[s\] (of the batch / lanes when run in lanes).
    pub wall_s: f64,
}

/// One run's crossing statistics of one channel after the warm-up (`crossings/`):
/// up-crossings of and samples below each level, local maxima, the largest value, the
/// third and fourth central moments about the theoretical mean.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelCrossings {
    /// Channel name.
    pub channel: String,
    /// Levels in units of the cell's σ of the channel.
    pub levels_sigma: Vec<f64>,
    /// Levels in the channel's unit (level_sigma × σ + mean).
    pub levels: Vec<f64>,
    /// σ, the unit of the levels and moments (channel unit).
    pub level_unit: f64,
    /// The theoretical mean the moments are taken about (channel unit).
    pub mean: f64,
    /// Samples counted.
    pub samples: u64,
    /// Up-crossings x_k < u ≤ x_{k+1} of each level.
    pub up_crossings: Vec<u64>,
    /// Samples x_k < u of each level.
    pub below: Vec<u64>,
    /// Local maxima x_{k−1} < x_k > x_{k+1}.
    pub maxima: u64,
    /// Largest value.
    pub largest: f64,
    /// Mean of ((x − mean)/σ)³.
    pub central_m3: f64,
    /// Mean of ((x − mean)/σ)⁴.
    pub central_m4: f64,
}

/// The `crossings/` table of a block: one row per run × channel × level, the run's
/// per-channel values repeated on its levels' rows.
fn crossings_table(rows: &[RunRecord]) -> Table {
    let mut ri = vec![];
    let mut chn = vec![];
    let (mut a, mut u, mut up, mut below) = (vec![], vec![], vec![], vec![]);
    let (mut mean, mut unit, mut n, mut maxima) = (vec![], vec![], vec![], vec![]);
    let (mut largest, mut m3, mut m4) = (vec![], vec![], vec![]);
    for r in rows {
        for c in &r.crossings {
            for j in 0..c.levels.len() {
                ri.push(r.run_index);
                chn.push(c.channel.clone());
                a.push(c.levels_sigma[j]);
                u.push(c.levels[j]);
                up.push(c.up_crossings[j]);
                below.push(c.below[j]);
                mean.push(c.mean);
                unit.push(c.level_unit);
                n.push(c.samples);
                maxima.push(c.maxima);
                largest.push(c.largest);
                m3.push(c.central_m3);
                m4.push(c.central_m4);
            }
        }
    }
    let mut t = Table::default();
    t.push("run_index", Col::U64(ri));
    t.push("channel", Col::Str(chn));
    t.push("level_sigma", Col::F64(a));
    t.push("level", Col::F64(u));
    t.push("up_crossings", Col::U64(up));
    t.push("samples_below", Col::U64(below));
    t.push("level_unit", Col::F64(unit));
    t.push("theory_mean", Col::F64(mean));
    t.push("samples", Col::U64(n));
    t.push("maxima", Col::U64(maxima));
    t.push("largest", Col::F64(largest));
    t.push("moment3_sigma", Col::F64(m3));
    t.push("moment4_sigma", Col::F64(m4));
    t
}

/// Provenance key-values of every part of block `b`.
fn provenance(c: &BlockContext, b: u64) -> Vec<(String, String)> {
    let r = c.block_runs(b);
    vec![
        ("beaver_mc.spec_sha256".into(), c.spec_sha256.clone()),
        ("beaver_mc.campaign_seed".into(), c.seed.to_string()),
        ("beaver_mc.block".into(), b.to_string()),
        ("beaver_mc.runs".into(), format!("{}..{}", r.start, r.end)),
    ]
}

/// The `runs/` table of a block: one row per run — indices, the cell's settings (null
/// where a setting does not apply), status, solver work, per-channel statistics.
fn runs_table(c: &BlockContext, rows: &[RunRecord]) -> Table {
    let mut t = Table::default();
    t.push(
        "run_index",
        Col::U64(rows.iter().map(|r| r.run_index).collect()),
    );
    t.push(
        "cell_index",
        Col::U64(rows.iter().map(|r| r.cell).collect()),
    );
    t.push(
        "replicate",
        Col::U64(rows.iter().map(|r| r.replicate).collect()),
    );
    t.push("seed", Col::U64(rows.iter().map(|_| c.seed).collect()));
    settings_columns(&mut t, c, rows);
    status_columns(&mut t, rows);
    statistics_columns(&mut t, c, rows);
    t
}

/// The cell's settings of every run (null where a setting does not apply), as the
/// campaign declared them ([`BlockContext::cell_columns`]).
fn settings_columns(t: &mut Table, c: &BlockContext, rows: &[RunRecord]) {
    for col in &c.cell_columns {
        let cell = |r: &RunRecord| r.cell as usize;
        t.push(
            col.name,
            match &col.values {
                CellValues::Numbers(v) => Col::F64OrNull(rows.iter().map(|r| v[cell(r)]).collect()),
                CellValues::Names(v) => Col::Str(rows.iter().map(|r| v[cell(r)].clone()).collect()),
            },
        );
    }
}

/// How every run ended and the solver's work.
fn status_columns(t: &mut Table, rows: &[RunRecord]) {
    t.push(
        "status",
        Col::Str(rows.iter().map(|r| r.status.name().to_string()).collect()),
    );
    t.push(
        "message",
        Col::Str(rows.iter().map(|r| r.message.clone()).collect()),
    );
    t.push(
        "t_end_s",
        Col::F64(rows.iter().map(|r| r.t_end_s).collect()),
    );
    macro_rules! ucol {
        ($($name:literal => $f:ident),*) => {$( t.push($name, Col::U64(rows.iter().map(|r| r.stats.$f).collect())); )*};
    }
    ucol!("steps" => steps, "rejected_steps" => rejected, "rhs_evals" => rhs_evals, "jac_evals" => jac_evals, "lu_decomps" => lu_decomps, "newton_failures" => newton_failures, "clamped_min_step" => clamped_min_step, "restarts" => restarts);
    // Step extremes are undefined (null) for runs that took no step.
    let step_col = |f: fn(&crate::integrate::Stats) -> f64| {
        Col::F64OrNull(
            rows.iter()
                .map(|r| {
                    if r.stats.steps > 0 {
                        f(&r.stats)
                    } else {
                        f64::NAN
                    }
                })
                .collect(),
        )
    };
    t.push("h_min_s", step_col(|s| s.h_min));
    t.push("h_max_s", step_col(|s| s.h_max));
    t.push(
        "trim_residual",
        Col::F64(rows.iter().map(|r| r.trim_residual).collect()),
    );
    t.push(
        "wall_time_s",
        Col::F64(rows.iter().map(|r| r.wall_s).collect()),
    );
}

/// The per-channel statistics, the predicted and the start-up mean squares.
fn statistics_columns(t: &mut Table, c: &BlockContext, rows: &[RunRecord]) {
    for (k, ch) in c.written_channels.iter().enumerate().skip(1) {
        for (s, stat) in Stat::ALL.iter().enumerate() {
            t.push(
                stat_column(ch, *stat),
                Col::F64(rows.iter().map(|r| r.ch_stats[k - 1][s]).collect()),
            );
        }
    }
    for (a, ch) in GUST_CHANNELS.iter().enumerate() {
        t.push(
            predicted_column(ch),
            Col::F64OrNull(rows.iter().map(|r| r.predicted_ms[a]).collect()),
        );
    }
    // The rotational gusts' start-up mean squares only in campaigns that have them.
    let n_startup = if c.rotational { 6 } else { 3 };
    for (a, ch) in STARTUP_CHANNELS.iter().enumerate().take(n_startup) {
        t.push(
            startup_column(ch),
            Col::F64(rows.iter().map(|r| r.startup_ms[a]).collect()),
        );
    }
    // Issue 34: the actuators' saturated-time fraction, only in closed-loop campaigns.
    if c.controller {
        t.push(
            "saturated_fraction".to_string(),
            Col::F64OrNull(rows.iter().map(|r| r.saturated_fraction).collect()),
        );
    }
}

/// The `psd/` table of a block: long format, completed runs only.
fn psd_table(c: &BlockContext, rows: &[RunRecord]) -> Table {
    let freqs = c.welch.frequencies(c.output_rate_hz);
    let (mut ri, mut chn, mut fr, mut ps) = (vec![], vec![], vec![], vec![]);
    for r in rows.iter().filter(|r| r.status == Status::Completed) {
        for (ch, spec) in c.psd_channels.iter().zip(&r.psd) {
            for (f, p) in freqs.iter().zip(spec) {
                ri.push(r.run_index);
                chn.push(ch.clone());
                fr.push(*f);
                ps.push(*p);
            }
        }
    }
    let mut t = Table::default();
    t.push("run_index", Col::U64(ri));
    t.push("channel", Col::Str(chn));
    t.push("frequency_hz", Col::F64(fr));
    t.push("psd", Col::F64(ps));
    t
}

/// The `timeseries/` table of a block (long format, decimated), when asked.
fn timeseries_table(c: &BlockContext, rows: &[RunRecord]) -> Option<Table> {
    let chans = c.timeseries_channels.as_ref()?;
    let mut t = Table::default();
    let mut run_col = vec![];
    let mut time_col = vec![];
    let mut data: Vec<Vec<f64>> = vec![vec![]; chans.len()];
    for r in rows {
        let Some(ts) = &r.ts else { continue };
        for i in 0..ts[0].len() {
            run_col.push(r.run_index);
            time_col.push(ts[0][i]);
            for k in 0..chans.len() {
                data[k].push(ts[k + 1][i]);
            }
        }
    }
    t.push("run_index", Col::U64(run_col));
    t.push("time_s", Col::F64(time_col));
    for (k, ch) in chans.iter().enumerate() {
        t.push(ch.clone(), Col::F64(std::mem::take(&mut data[k])));
    }
    Some(t)
}

/// Write block `b` of `rows` (in run order) and commit it: its parts under `_staging/`
/// (each hashed as written), then its marker with every part's size, rows and SHA-256 —
/// the block is committed exactly when the marker exists — then the parts moved into
/// place (`staging.rs`).
pub fn write_block(
    c: &BlockContext,
    out: &Path,
    b: u64,
    rows: &[RunRecord],
) -> Result<BlockMarker> {
    let meta = provenance(c, b);
    let cfg = c.welch;
    let mut meta_psd = meta.clone();
    meta_psd.push(("beaver_mc.psd".into(), format!("welch hann nperseg={} noverlap={} density one-sided no-detrend fs={} Hz; units (channel unit)^2/Hz", cfg.nperseg, cfg.noverlap, c.output_rate_hz)));
    let mut tables = vec![
        ("runs", runs_table(c, rows), &meta),
        ("psd", psd_table(c, rows), &meta_psd),
        ("crossings", crossings_table(rows), &meta),
    ];
    if let Some(t) = timeseries_table(c, rows) {
        tables.push(("timeseries", t, &meta));
    }
    let mut files = vec![];
    for (table, t, meta) in tables {
        let (schema, batch) = t.batch()?;
        let rel = format!("{table}/{}", part_name(b));
        let rows = batch.num_rows() as u64;
        let (bytes, sha256) = write_batches(&staged_path(out, &rel), schema, &[batch], meta)?;
        files.push(PartRecord {
            path: rel,
            bytes,
            rows,
            sha256,
        });
    }
    let mut by = BTreeMap::new();
    for r in rows {
        *by.entry(r.status).or_insert(0) += 1;
    }
    let range = c.block_runs(b);
    let marker = BlockMarker {
        block: b,
        first_run: range.start,
        end_run: range.end,
        runs_by_status: by,
        parts: files.iter().map(|f| f.path.clone()).collect(),
        files,
        spec_sha256: c.spec_sha256.clone(),
        numerics: NUMERICS_VERSION,
    };
    let text = serde_json::to_string_pretty(&marker).expect("serialisable");
    write_atomic(&marker_path(out, b), text.as_bytes())?;
    roll_forward(out, &marker)?;
    Ok(marker)
}
