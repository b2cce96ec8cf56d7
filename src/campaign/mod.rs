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

pub mod analyze;
pub mod expand;
pub mod slurm;
pub mod spec;
pub mod table;

use crate::error::{Error, Result};
use crate::sim::{simulate_from, RunOutput, RunSpec, Status, CHANNELS};
use crate::stats::{Welch, WelchConfig};
use crate::trim::{trim, TrimPoint};
use expand::Cell;
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use spec::{CampaignSpec, TimeseriesSetting};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use table::{Col, Table};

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
        let raw = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        Self::parse(&raw, &path.display().to_string())
    }

    /// Parse and expand campaign text; `file` names it in messages.
    pub fn parse(raw: &str, file: &str) -> Result<Self> {
        let spec: CampaignSpec = toml::from_str(raw)
            .map_err(|e| Error::Spec(format!("{file}: {}", e.to_string().trim_end())))?;
        let cells = expand::expand(&spec, file)?;
        let c = &spec.campaign;
        let n_rec = ((c.duration - c.warmup) * c.output_rate).floor() as usize + 1;
        if n_rec < c.psd.nperseg {
            return Err(Error::Spec(format!(
                "{file}: campaign.psd.nperseg: {} samples exceed the {n_rec} recorded after the warm-up (duration {} s, warmup {} s at {} Hz)",
                c.psd.nperseg, c.duration, c.warmup, c.output_rate
            )));
        }
        let sha256 = hex(&Sha256::digest(raw.as_bytes()));
        Ok(Campaign {
            file: file.to_string(),
            raw: raw.to_string(),
            sha256,
            spec,
            cells,
        })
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

/// Progress callbacks (the CLI renders them; the library never prints).
pub trait Observer: Sync {
    /// A run finished.
    fn run_done(&self, _status: Status) {}
    /// A block was committed.
    fn block_committed(&self, _block: u64) {}
}

/// How to execute.
pub struct ExecOptions<'a> {
    /// Dataset folder.
    pub out: PathBuf,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// Shard of the blocks.
    pub shard: Shard,
    /// Set to stop after the runs in progress (Ctrl-C); committed blocks stay.
    pub stop: Option<&'a AtomicBool>,
    /// Test hook: abort the process after this many blocks committed here.
    pub abort_after_blocks: Option<u64>,
    /// Progress.
    pub observer: Option<&'a dyn Observer>,
}

/// What an execution did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Summary {
    /// Blocks this process ran and committed.
    pub blocks_run: u64,
    /// Blocks of this shard found committed already.
    pub blocks_skipped: u64,
    /// Runs by status in the blocks run here.
    pub runs_by_status: BTreeMap<String, u64>,
    /// Runs by status over every committed block of the dataset.
    pub dataset_runs_by_status: BTreeMap<String, u64>,
    /// Committed blocks of the dataset / all blocks.
    pub dataset_blocks_committed: u64,
    /// All blocks of the campaign.
    pub dataset_blocks_total: u64,
    /// Stopped early (Ctrl-C).
    pub interrupted: bool,
    /// Worker threads used.
    pub threads: usize,
    /// Wall time of the parallel part (runs and block writes) [s].
    pub parallel_wall_s: f64,
    /// Time the workers spent running chunks and writing blocks, summed over threads
    /// [s]; `busy_s / (threads·parallel_wall_s)` is how busy the cores were (below 1:
    /// idle workers — a tail, or a writer holding them up).
    pub busy_s: f64,
    /// Trims computed: one per distinct operating point of the campaign's cells.
    pub trims_computed: usize,
}

impl Summary {
    /// Runs that did not complete, in the blocks run here.
    pub fn failed(&self) -> u64 {
        self.runs_by_status
            .iter()
            .filter(|(k, _)| k.as_str() != "completed")
            .map(|(_, v)| v)
            .sum()
    }
}

/// Block marker (`_blocks/block-NNNNNN.json`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct BlockMarker {
    /// Block number.
    pub block: u64,
    /// First run index.
    pub first_run: u64,
    /// One past the last run index.
    pub end_run: u64,
    /// Runs by status.
    pub runs_by_status: BTreeMap<String, u64>,
    /// Files of the block, relative to the dataset folder.
    pub parts: Vec<String>,
    /// SHA-256 of the campaign spec.
    pub spec_sha256: String,
    /// [`NUMERICS_VERSION`] of the build that made the block (1 when absent: markers
    /// written before the field existed).
    #[serde(default = "numerics_v1")]
    pub numerics: u32,
}

/// Version of the numbers a run produces for a given spec. Bumped whenever a change
/// alters any run's results (even in the last bit), so that a resumed or sharded
/// campaign never mixes blocks of two versions: 1 — up to issue 6; 2 — own ln/exp in the
/// density and own ln, sin/cos in the noise transform (issue 7); 3 — fdlibm asin for the
/// recorded γ and own reductions where sin/cos, ln and exp leave their kernels' domains
/// (|angle| > π/4, H > 4.5 km), in place of the C library's (issue 7); 4 — the density
/// from a table of nodes in double-double arithmetic and a polynomial in δH
/// (`model::atmosphere::DensityTable`) in place of exp(·ln ·) (issue 7).
pub const NUMERICS_VERSION: u32 = 4;

fn numerics_v1() -> u32 {
    1
}

fn part_name(b: u64) -> String {
    format!("part-{b:06}.parquet")
}
fn marker_path(out: &Path, b: u64) -> PathBuf {
    out.join("_blocks").join(format!("block-{b:06}.json"))
}

/// Committed block markers of the dataset at `out`.
pub fn committed_blocks(out: &Path) -> Result<BTreeMap<u64, BlockMarker>> {
    let dir = out.join("_blocks");
    let mut m = BTreeMap::new();
    let Ok(rd) = std::fs::read_dir(&dir) else {
        return Ok(m);
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if !(name.starts_with("block-") && name.ends_with(".json")) {
            continue;
        }
        let text = std::fs::read_to_string(e.path()).map_err(|er| Error::Io {
            path: e.path().display().to_string(),
            source: er,
        })?;
        let mk: BlockMarker = serde_json::from_str(&text)
            .map_err(|er| Error::Output(format!("{}: {er}", e.path().display())))?;
        m.insert(mk.block, mk);
    }
    Ok(m)
}

/// Statistics of a recorded channel after the warm-up: mean, variance (about the
/// mean, 1/n), min, max. NaN when nothing was recorded.
fn channel_stats(x: &[f64]) -> [f64; 4] {
    if x.is_empty() {
        return [f64::NAN; 4];
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in x {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    [mean, var, lo, hi]
}

/// Samples of the start-up window of each gust axis for `cell` (none without turbulence).
pub fn startup_samples(c: &Campaign, cell: u64) -> Option<[usize; 3]> {
    let cl = &c.cells[cell as usize];
    let t = cl.run.turbulence.as_ref()?;
    let fs = c.spec.campaign.output_rate;
    Some(crate::turbulence::Axis::ALL.map(|a| {
        let w = crate::turbulence::spectra::startup_window_s(&t.params, a, cl.speed_mps);
        ((w * fs).round() as usize).max(1)
    }))
}

fn startup_mean_squares(c: &Campaign, cell: u64, out: &RunOutput, skip: usize) -> [f64; 3] {
    let Some(n) = startup_samples(c, cell) else {
        return [f64::NAN; 3];
    };
    let mut ms = [f64::NAN; 3];
    for (a, ch) in ["ug_mps", "vg_mps", "wg_mps"].iter().enumerate() {
        let x = out.channel(ch).unwrap_or(&[]);
        if let Some(w) = x.get(skip..skip + n[a]) {
            ms[a] = w.iter().map(|v| v * v).sum::<f64>() / n[a] as f64;
        }
    }
    ms
}

/// What a block keeps of a finished run: its summary, never the full time series
/// (memory per block is independent of the run length unless time series are asked).
struct RunRow {
    run_index: u64,
    cell: u64,
    replicate: u64,
    status: Status,
    message: String,
    t_end_s: f64,
    stats: crate::integrate::Stats,
    trim_residual: f64,
    /// mean, var, min, max per channel (CHANNELS without time_s), after the warm-up.
    ch_stats: Vec<[f64; 4]>,
    /// Mean square of ug, vg, wg over the start-up window (TURBULENCE.md §3.1 test 7).
    startup_ms: [f64; 3],
    /// Welch PSD per PSD channel (completed runs only).
    psd: Vec<Vec<f64>>,
    /// Decimated time series: time, then the selected channels.
    ts: Option<Vec<Vec<f64>>>,
    wall_s: f64,
}

/// Time-series selection of the campaign: (decimation, channel names).
fn timeseries_selection(c: &Campaign) -> Option<(u64, Vec<String>)> {
    let all = || {
        CHANNELS
            .iter()
            .skip(1)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
    };
    match &c.spec.campaign.timeseries {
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

fn summarise(
    c: &Campaign,
    welch: &mut Welch,
    run_index: u64,
    cell: u64,
    replicate: u64,
    out: RunOutput,
    wall_s: f64,
) -> RunRow {
    let cs = &c.spec.campaign;
    let skip = (cs.warmup * cs.output_rate).ceil() as usize;
    let ch_stats = out
        .channels
        .iter()
        .skip(1)
        .map(|ch| channel_stats(ch.get(skip..).unwrap_or(&[])))
        .collect();
    let startup_ms = startup_mean_squares(c, cell, &out, skip);
    let psd = if out.status == Status::Completed {
        cs.psd
            .channels
            .iter()
            .map(|ch| {
                welch.psd(
                    &out.channel(ch).expect("validated channel")[skip..],
                    cs.output_rate,
                )
            })
            .collect()
    } else {
        vec![]
    };
    let ts = timeseries_selection(c).map(|(dec, chans)| {
        let pick = |x: &[f64]| {
            x.iter()
                .step_by(dec as usize)
                .copied()
                .collect::<Vec<f64>>()
        };
        let mut v = vec![pick(&out.channels[0])];
        v.extend(
            chans
                .iter()
                .map(|ch| pick(out.channel(ch).expect("validated channel"))),
        );
        v
    });
    RunRow {
        run_index,
        cell,
        replicate,
        status: out.status,
        trim_residual: out.trim.as_ref().map_or(f64::NAN, |t| t.residual),
        message: out.message,
        t_end_s: out.t_end_s,
        stats: out.stats,
        ch_stats,
        startup_ms,
        psd,
        ts,
        wall_s,
    }
}

/// Trims, once per distinct operating point (a failed trim is kept as its message).
/// The cache key is the whole trim request and the model's β̇ mode (their `Debug` text,
/// which spells every f64 exactly), not only the fields campaigns vary today.
pub(crate) fn trims(c: &Campaign) -> Vec<std::result::Result<TrimPoint, String>> {
    trims_counted(c).0
}

/// [`trims`] and how many were computed (the distinct operating points).
fn trims_counted(c: &Campaign) -> (Vec<std::result::Result<TrimPoint, String>>, usize) {
    let mut cache: BTreeMap<String, std::result::Result<TrimPoint, String>> = BTreeMap::new();
    let trims = c
        .cells
        .iter()
        .map(|cell| {
            let t = &cell.run.trim;
            let key = format!("{t:?} {:?}", cell.run.betadot_mode);
            debug_assert_eq!(t.vertical, crate::trim::Vertical::Gamma(cell.gamma_rad));
            cache
                .entry(key)
                .or_insert_with(|| {
                    trim(
                        &crate::model::Beaver {
                            betadot_mode: cell.run.betadot_mode,
                        },
                        t,
                    )
                    .map_err(|e| e.to_string())
                })
                .clone()
        })
        .collect();
    (trims, cache.len())
}

fn run_one(
    c: &Campaign,
    trims: &[std::result::Result<TrimPoint, String>],
    welch: &mut Welch,
    run_index: u64,
) -> Result<RunRow> {
    let (cell, replicate, spec) = c.run(run_index);
    let t0 = std::time::Instant::now();
    let out = match &trims[cell.cell_index as usize] {
        Ok(tp) => simulate_from(&spec, tp)?,
        Err(msg) => RunOutput {
            status: Status::TrimFailed,
            message: msg.clone(),
            t_end_s: 0.0,
            stats: Default::default(),
            trim: None,
            channels: vec![Vec::new(); CHANNELS.len()],
        },
    };
    let wall = t0.elapsed().as_secs_f64();
    Ok(summarise(
        c,
        welch,
        run_index,
        cell.cell_index,
        replicate,
        out,
        wall,
    ))
}

thread_local! {
    /// The worker thread's Welch estimator (FFT plans made once per thread).
    static WELCH: std::cell::RefCell<Option<Welch>> = const { std::cell::RefCell::new(None) };
}

/// `f` with this thread's [`Welch`] for `cfg` (made on first use, or when another
/// campaign's configuration comes along).
fn with_welch<R>(cfg: &WelchConfig, f: impl FnOnce(&mut Welch) -> Result<R>) -> Result<R> {
    WELCH.with(|cell| {
        let mut slot = cell.borrow_mut();
        let welch = match slot.as_mut() {
            Some(w) if w.config() == cfg => w,
            _ => slot.insert(Welch::new(*cfg)?),
        };
        f(welch)
    })
}

/// Runs `run_indices` (one cell): in SIMD lanes when there are four and the cell is
/// [`crate::sim::batch::batchable`], else one by one.
fn run_chunk(
    c: &Campaign,
    trims: &[std::result::Result<TrimPoint, String>],
    welch: &mut Welch,
    run_indices: &[u64],
) -> Result<Vec<RunRow>> {
    let runs: Vec<_> = run_indices.iter().map(|&ri| c.run(ri)).collect();
    let cell = runs[0].0.cell_index;
    let lanes = crate::model::real::LANES;
    let tp = match &trims[cell as usize] {
        Ok(tp)
            if run_indices.len() == lanes
                && runs.iter().all(|r| r.0.cell_index == cell)
                && crate::sim::batch::batchable(&runs[0].2) =>
        {
            tp
        }
        _ => {
            return run_indices
                .iter()
                .map(|&ri| run_one(c, trims, welch, ri))
                .collect()
        }
    };
    let specs: Vec<RunSpec> = runs.iter().map(|r| r.2.clone()).collect();
    let t0 = std::time::Instant::now();
    let outs = crate::sim::batch::simulate_many(&specs, tp)?;
    let wall = t0.elapsed().as_secs_f64() / lanes as f64;
    Ok(outs
        .into_iter()
        .zip(runs.iter().zip(run_indices))
        .map(|(out, ((cl, rep, _), &ri))| summarise(c, welch, ri, cl.cell_index, *rep, out, wall))
        .collect())
}

fn provenance(c: &Campaign, b: u64) -> Vec<(String, String)> {
    let r = c.block_runs(b);
    vec![
        ("beaver_mc.campaign".into(), c.spec.campaign.name.clone()),
        ("beaver_mc.spec_sha256".into(), c.sha256.clone()),
        (
            "beaver_mc.campaign_seed".into(),
            c.spec.campaign.seed.to_string(),
        ),
        ("beaver_mc.block".into(), b.to_string()),
        ("beaver_mc.runs".into(), format!("{}..{}", r.start, r.end)),
    ]
}

fn write_block(c: &Campaign, out: &Path, b: u64, rows: &[RunRow]) -> Result<BlockMarker> {
    let cs = &c.spec.campaign;
    let meta = provenance(c, b);
    // runs/
    let mut t = Table::default();
    let cells: Vec<&Cell> = rows.iter().map(|r| &c.cells[r.cell as usize]).collect();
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
    t.push("seed", Col::U64(rows.iter().map(|_| cs.seed).collect()));
    macro_rules! fcol {
        ($($name:literal => $f:ident),*) => {$( t.push($name, Col::F64(cells.iter().map(|c| c.$f).collect())); )*};
    }
    macro_rules! scol {
        ($($name:literal => $f:ident),*) => {$( t.push($name, Col::Str(cells.iter().map(|c| c.$f.clone()).collect())); )*};
    }
    fcol!("speed_mps" => speed_mps, "altitude_m" => altitude_m, "flaps_rad" => flaps_rad, "rpm" => rpm, "gamma_rad" => gamma_rad);
    scol!("turbulence" => turbulence);
    fcol!("sigma_u_mps" => sigma_u_mps, "sigma_v_mps" => sigma_v_mps, "sigma_w_mps" => sigma_w_mps, "length_u_m" => length_u_m, "length_v_m" => length_v_m, "length_w_m" => length_w_m);
    scol!("length_convention" => length_convention, "filter" => filter, "noise" => noise);
    fcol!("noise_dt_s" => noise_dt_s);
    scol!("start" => start, "integrator" => integrator);
    fcol!("rtol" => rtol, "atol" => atol, "min_step_s" => min_step_s, "max_step_s" => max_step_s, "step_s" => step_s);
    scol!("min_step_policy" => min_step_policy);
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
    // Step extremes are undefined (NaN) for runs that took no step.
    let step_col = |f: fn(&crate::integrate::Stats) -> f64| {
        Col::F64(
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
    for (k, ch) in CHANNELS.iter().enumerate().skip(1) {
        for (s, suffix) in ["mean", "var", "min", "max"].iter().enumerate() {
            t.push(
                format!("{ch}_{suffix}"),
                Col::F64(rows.iter().map(|r| r.ch_stats[k - 1][s]).collect()),
            );
        }
    }
    for (a, ch) in ["ug_mps", "vg_mps", "wg_mps"].iter().enumerate() {
        t.push(
            format!("{ch}_ms_startup"),
            Col::F64(rows.iter().map(|r| r.startup_ms[a]).collect()),
        );
    }
    let (schema, batch) = t.batch()?;
    let runs_part = format!("runs/{}", part_name(b));
    crate::output::write_batches(&out.join(&runs_part), schema, &[batch], &meta)?;
    let mut parts = vec![runs_part];

    // psd/: long format, completed runs only, computed from the full-rate signal.
    let cfg = WelchConfig {
        nperseg: cs.psd.nperseg,
        noverlap: (cs.psd.overlap * cs.psd.nperseg as f64).round() as usize,
    };
    let freqs = cfg.frequencies(cs.output_rate);
    let (mut ri, mut chn, mut fr, mut ps) = (vec![], vec![], vec![], vec![]);
    for r in rows.iter().filter(|r| r.status == Status::Completed) {
        for (ch, spec) in cs.psd.channels.iter().zip(&r.psd) {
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
    let (schema, batch) = t.batch()?;
    let psd_part = format!("psd/{}", part_name(b));
    let mut meta_psd = meta.clone();
    meta_psd.push(("beaver_mc.psd".into(), format!("welch hann nperseg={} noverlap={} density one-sided no-detrend fs={} Hz; units (channel unit)^2/Hz", cfg.nperseg, cfg.noverlap, cs.output_rate)));
    crate::output::write_batches(&out.join(&psd_part), schema, &[batch], &meta_psd)?;
    parts.push(psd_part);

    // timeseries/ (when asked): long format, decimated.
    if let Some((_, chans)) = timeseries_selection(c) {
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
        let (schema, batch) = t.batch()?;
        let ts_part = format!("timeseries/{}", part_name(b));
        crate::output::write_batches(&out.join(&ts_part), schema, &[batch], &meta)?;
        parts.push(ts_part);
    }

    let mut by = BTreeMap::new();
    for r in rows {
        *by.entry(r.status.name().to_string()).or_insert(0) += 1;
    }
    let range = c.block_runs(b);
    let marker = BlockMarker {
        block: b,
        first_run: range.start,
        end_run: range.end,
        runs_by_status: by,
        parts,
        spec_sha256: c.sha256.clone(),
        numerics: NUMERICS_VERSION,
    };
    let text = serde_json::to_string_pretty(&marker).expect("serialisable");
    crate::output::write_atomic(&marker_path(out, b), text.as_bytes())?;
    Ok(marker)
}

/// UTC now as RFC 3339 (civil-from-days, H. Hinnant's algorithm).
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, sod) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        sod / 3600,
        sod % 3600 / 60,
        sod % 60
    )
}

/// Write `manifest.json` from the spec and the committed markers.
pub fn write_manifest(
    c: &Campaign,
    out: &Path,
    started_at: &str,
    finished_at: Option<&str>,
) -> Result<serde_json::Value> {
    let markers = committed_blocks(out)?;
    let mut by: BTreeMap<String, u64> = BTreeMap::new();
    for m in markers.values() {
        for (k, v) in &m.runs_by_status {
            *by.entry(k.clone()).or_insert(0) += v;
        }
    }
    let parts: Vec<&String> = markers.values().flat_map(|m| m.parts.iter()).collect();
    let manifest = serde_json::json!({
        "name": c.spec.campaign.name,
        "spec_file": c.file,
        "spec_as_given": c.raw,
        "spec_sha256": c.sha256,
        "spec_resolved": { "campaign": c.spec.campaign, "cells": c.cells, "n_cells": c.n_cells(), "replicates": c.spec.campaign.replicates,
                           "n_runs": c.n_runs(), "block_size": c.block_size(), "n_blocks": c.n_blocks(), "channels": CHANNELS.to_vec() },
        "crate_version": env!("CARGO_PKG_VERSION"),
        "git_commit": env!("BEAVER_MC_GIT_COMMIT"),
        "schema_version": crate::output::SCHEMA_VERSION,
        "numerics_version": NUMERICS_VERSION,
        "started_at": started_at,
        "finished_at": finished_at,
        "runs_by_status": by,
        "committed_blocks": markers.keys().collect::<Vec<_>>(),
        "n_blocks_committed": markers.len(),
        "complete": markers.len() as u64 == c.n_blocks(),
        "parts": parts,
    });
    let text = serde_json::to_string_pretty(&manifest).expect("serialisable");
    crate::output::write_atomic(&out.join("manifest.json"), text.as_bytes())?;
    Ok(manifest)
}

/// Check that `out` is absent, empty or holds this very campaign (its manifest and every
/// block marker carry this spec's hash), as [`execute`] does before it writes.
pub fn check_out(c: &Campaign, out: &Path) -> Result<()> {
    prepare(c, out).map(|_| ())
}

/// Check that `out` is empty or holds this very campaign; returns the start time to keep.
fn prepare(c: &Campaign, out: &Path) -> Result<String> {
    let mpath = out.join("manifest.json");
    let markers = committed_blocks(out)?;
    for m in markers.values() {
        if m.spec_sha256 == c.sha256 && m.numerics != NUMERICS_VERSION {
            return Err(Error::Spec(format!(
                "{}: block {} was made by a build of numerics version {} and this build makes \
                 version {NUMERICS_VERSION} (its runs' numbers differ); finish the campaign \
                 with the build that started it, or choose another --out",
                out.display(),
                m.block,
                m.numerics
            )));
        }
    }
    if let Ok(text) = std::fs::read_to_string(&mpath) {
        let m: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| Error::Output(format!("{}: {e}", mpath.display())))?;
        let hash = m["spec_sha256"].as_str().unwrap_or_default();
        if hash != c.sha256 {
            return Err(Error::Spec(format!(
                "{}: holds campaign '{}' with a different spec (sha256 {hash}, this one {}); choose another --out",
                out.display(),
                m["name"].as_str().unwrap_or("?"),
                c.sha256
            )));
        }
        return Ok(m["started_at"]
            .as_str()
            .map(str::to_string)
            .unwrap_or_else(utc_now));
    }
    for m in markers.values() {
        if m.spec_sha256 != c.sha256 {
            return Err(Error::Spec(format!(
                "{}: holds blocks of another campaign; choose another --out",
                out.display()
            )));
        }
    }
    Ok(utc_now())
}

/// Run the campaign (this shard's uncommitted blocks) into `opts.out`.
pub fn execute(c: &Campaign, opts: &ExecOptions) -> Result<Summary> {
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| Error::Io {
        path: out.display().to_string(),
        source: e,
    })?;
    let started = prepare(c, out)?;
    write_manifest(c, out, &started, None)?;
    let done = committed_blocks(out)?;
    let mine: Vec<u64> = (0..c.n_blocks())
        .filter(|b| b % opts.shard.count == opts.shard.index)
        .collect();
    let todo: Vec<u64> = mine
        .iter()
        .copied()
        .filter(|b| !done.contains_key(b))
        .collect();
    let (trims, trims_computed) = trims_counted(c);
    let committed_here = AtomicU64::new(0);
    let busy_ns = AtomicU64::new(0);
    let busy = |since: std::time::Instant| {
        busy_ns.fetch_add(since.elapsed().as_nanos() as u64, Ordering::Relaxed);
    };
    let failure: Mutex<Option<Error>> = Mutex::new(None);
    let results: Mutex<Vec<BlockMarker>> = Mutex::new(Vec::new());
    let stopped = || {
        opts.stop.is_some_and(|s| s.load(Ordering::SeqCst))
            || failure.lock().map(|f| f.is_some()).unwrap_or(true)
    };
    let cs = &c.spec.campaign;
    let cfg = WelchConfig {
        nperseg: cs.psd.nperseg,
        noverlap: (cs.psd.overlap * cs.psd.nperseg as f64).round() as usize,
    };
    // A bad PSD configuration fails the campaign before any run.
    Welch::new(cfg)?;
    let work = || {
        todo.par_iter().for_each(|&b| {
            if stopped() {
                return;
            }
            // Runs of one cell go four at a time through SIMD lanes where the cell allows
            // (each equal to its single run bit for bit). The block's chunks are tasks of
            // their own, so that a thread with no block left takes chunks of another's
            // block (the campaign's tail is one chunk, not one block); rows are put back
            // in run order.
            let mut by_cell: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
            for ri in c.block_runs(b) {
                by_cell.entry(c.run(ri).0.cell_index).or_default().push(ri);
            }
            let chunks: Vec<&[u64]> = by_cell
                .values()
                .flat_map(|group| group.chunks(crate::model::real::LANES))
                .collect();
            let done: Vec<Option<Result<Vec<RunRow>>>> = chunks
                .par_iter()
                .map(|chunk| {
                    if stopped() {
                        return None; // abandon the block: it stays uncommitted
                    }
                    let t0 = std::time::Instant::now();
                    let rs = with_welch(&cfg, |welch| run_chunk(c, &trims, welch, chunk));
                    busy(t0);
                    if let (Ok(rs), Some(o)) = (&rs, opts.observer) {
                        for r in rs {
                            o.run_done(r.status);
                        }
                    }
                    Some(rs)
                })
                .collect();
            let mut rows = Vec::with_capacity(c.block_size() as usize);
            for d in done {
                match d {
                    None => return,
                    Some(Ok(rs)) => rows.extend(rs),
                    Some(Err(e)) => {
                        *failure.lock().expect("lock") = Some(e);
                        return;
                    }
                }
            }
            rows.sort_by_key(|r| r.run_index);
            let t0 = std::time::Instant::now();
            let written = write_block(c, out, b, &rows);
            busy(t0);
            match written {
                Ok(m) => {
                    results.lock().expect("lock").push(m);
                    if let Some(o) = opts.observer {
                        o.block_committed(b);
                    }
                    let n = committed_here.fetch_add(1, Ordering::SeqCst) + 1;
                    if opts.abort_after_blocks == Some(n) {
                        std::process::abort(); // test hook: a crash between blocks
                    }
                }
                Err(e) => *failure.lock().expect("lock") = Some(e),
            }
        })
    };
    let parallel_start = std::time::Instant::now();
    let threads = match opts.threads {
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::Numerical(e.to_string()))?;
            pool.install(work);
            pool.current_num_threads()
        }
        None => {
            work();
            rayon::current_num_threads()
        }
    };
    let parallel_wall_s = parallel_start.elapsed().as_secs_f64();
    if let Some(e) = failure.into_inner().expect("lock") {
        return Err(e);
    }
    let markers = results.into_inner().expect("lock");
    let interrupted = opts.stop.is_some_and(|s| s.load(Ordering::SeqCst));
    // Other processes (shards) may commit blocks while this one writes the manifest:
    // write until the markers seen before and after the write agree, so the last writer
    // never leaves a stale manifest behind.
    let mut all = committed_blocks(out)?;
    let mut manifest;
    loop {
        let complete = all.len() as u64 == c.n_blocks();
        manifest = write_manifest(c, out, &started, complete.then(utc_now).as_deref())?;
        let again = committed_blocks(out)?;
        if again.len() == all.len() {
            break;
        }
        all = again;
    }
    let mut s = Summary {
        blocks_run: markers.len() as u64,
        blocks_skipped: (mine.len() - todo.len()) as u64,
        interrupted,
        dataset_blocks_committed: all.len() as u64,
        dataset_blocks_total: c.n_blocks(),
        threads,
        parallel_wall_s,
        busy_s: busy_ns.load(Ordering::Relaxed) as f64 * 1e-9,
        trims_computed,
        ..Summary::default()
    };
    for m in &markers {
        for (k, v) in &m.runs_by_status {
            *s.runs_by_status.entry(k.clone()).or_insert(0) += v;
        }
    }
    if let Some(by) = manifest["runs_by_status"].as_object() {
        for (k, v) in by {
            s.dataset_runs_by_status
                .insert(k.clone(), v.as_u64().unwrap_or(0));
        }
    }
    Ok(s)
}
