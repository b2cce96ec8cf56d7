//! The executor: this shard's uncommitted blocks in parallel (a block's chunks of four
//! runs are rayon tasks of their own), each block written and committed by the worker
//! that ran it, progress to an [`Observer`], a [`Summary`] at the end.

use super::claiming::plan;
use super::rows::summarise;
use super::trims::trims_checked;
use super::{Campaign, Shard};
use crate::dataset::blocks::marker_path;
use crate::dataset::claims::{
    claim_block, refresh_block_claim, release_block, BlockClaim, HEARTBEAT,
};
use crate::dataset::manifest::{prepare, utc_now, write_manifest, CampaignIdentity};
use crate::dataset::schema::{write_block, BlockContext, RunRecord};
use crate::dataset::staging::clean_block;
use crate::dataset::{committed_blocks, BlockMarker};
use crate::error::{Error, Result};
use crate::sim::{simulate_from, RunOutput, RunSpec, Status, CHANNELS};
use crate::trim::TrimPoint;
use crate::welch::{Welch, WelchConfig};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

/// Progress callbacks (the CLI renders them; the library never prints).
pub trait Observer: Sync {
    /// A run finished.
    fn run_done(&self, _status: Status) {}
    /// A block was committed.
    fn block_committed(&self, _block: u64) {}
}

/// How to execute.
#[non_exhaustive]
pub struct ExecOptions<'a> {
    /// Dataset folder.
    pub out: PathBuf,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// Shard of the blocks.
    pub shard: Shard,
    /// Set to stop after the runs in progress (Ctrl-C); committed blocks stay.
    pub stop: Option<&'a AtomicBool>,
    /// Progress.
    pub observer: Option<&'a dyn Observer>,
    /// Resuming (`--resume`): committed blocks are verified and damaged ones redone;
    /// stale claims of dead processes are taken over.
    pub resume: bool,
}

impl<'a> ExecOptions<'a> {
    /// Into `out`, on all cores, every block, no stop flag, no observer.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        ExecOptions {
            out: out.into(),
            threads: None,
            shard: Shard::default(),
            stop: None,
            observer: None,
            resume: false,
        }
    }
}

impl<'a> ExecOptions<'a> {
    /// Worker threads (None: all cores).
    pub fn threads(mut self, n: Option<usize>) -> Self {
        self.threads = n;
        self
    }
    /// This process's shard of the blocks.
    pub fn shard(mut self, shard: Shard) -> Self {
        self.shard = shard;
        self
    }
    /// A flag that stops the campaign after the runs in progress when set.
    pub fn stop(mut self, stop: Option<&'a AtomicBool>) -> Self {
        self.stop = stop;
        self
    }
    /// Progress reports.
    pub fn observer(mut self, o: Option<&'a dyn Observer>) -> Self {
        self.observer = o;
        self
    }
    /// Resume a dataset (committed blocks verified, damaged ones redone).
    pub fn resume(mut self, v: bool) -> Self {
        self.resume = v;
        self
    }
}

/// Crash injection for the resume tests (`BEAVER_MC_TEST_ABORT_AFTER_BLOCKS=N`: abort
/// the process after N blocks committed here); read once.
fn abort_after_blocks() -> Option<u64> {
    static N: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *N.get_or_init(|| {
        std::env::var("BEAVER_MC_TEST_ABORT_AFTER_BLOCKS")
            .ok()
            .and_then(|s| s.parse().ok())
    })
}

/// What an execution did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Summary {
    /// Blocks this process ran and committed.
    pub blocks_run: u64,
    /// Blocks of this shard found committed already.
    pub blocks_skipped: u64,
    /// Runs by status in the blocks run here.
    pub runs_by_status: BTreeMap<Status, u64>,
    /// Runs by status over every committed block of the dataset.
    pub dataset_runs_by_status: BTreeMap<Status, u64>,
    /// Committed blocks of the dataset / all blocks.
    pub dataset_blocks_committed: u64,
    /// All blocks of the campaign.
    pub dataset_blocks_total: u64,
    /// Stopped early (Ctrl-C).
    pub interrupted: bool,
    /// Worker threads used.
    pub threads: usize,
    /// Wall time of the parallel part (runs and block writes) \[s\].
    pub parallel_wall_s: f64,
    /// Time the workers spent running chunks and writing blocks, summed over threads
    /// \[s\]; `busy_s / (threads·parallel_wall_s)` is how busy the cores were (below 1:
    /// idle workers — a tail, or a writer holding them up).
    pub busy_s: f64,
    /// Trims computed: one per distinct operating point of the campaign's cells.
    pub trims_computed: usize,
    /// Blocks of this shard left to another live process that holds their claim.
    pub blocks_held_elsewhere: u64,
    /// Committed blocks found damaged when resuming, redone: (block, what was wrong).
    pub blocks_redone: Vec<(u64, String)>,
}

impl Summary {
    /// Runs that did not complete, in the blocks run here.
    pub fn failed(&self) -> u64 {
        self.runs_by_status
            .iter()
            .filter(|(k, _)| **k != Status::Completed)
            .map(|(_, v)| v)
            .sum()
    }
}

fn run_one(
    c: &Campaign,
    trims: &[Result<TrimPoint>],
    welch: &mut Welch,
    run_index: u64,
) -> Result<RunRecord> {
    let (cell, replicate, spec) = c.run(run_index);
    let t0 = std::time::Instant::now();
    let out = match &trims[cell.cell_index as usize] {
        Ok(tp) => simulate_from(&spec, tp)?,
        Err(e) => RunOutput {
            status: Status::TrimFailed,
            message: e.to_string(),
            t_end_s: 0.0,
            stats: Default::default(),
            trim: None,
            channels: vec![Vec::new(); CHANNELS.len()],
            predicted_ms: vec![],
            control: None,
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
    trims: &[Result<TrimPoint>],
    welch: &mut Welch,
    run_indices: &[u64],
) -> Result<Vec<RunRecord>> {
    let runs: Vec<_> = run_indices.iter().map(|&ri| c.run(ri)).collect();
    let cell = runs[0].0.cell_index;
    let lanes = crate::numerics::LANES;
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

/// What the workers of one execution share.
struct Workers<'a> {
    c: &'a Campaign,
    /// What the block writer and the manifest are told of the campaign.
    block: BlockContext,
    identity: CampaignIdentity,
    opts: &'a ExecOptions<'a>,
    trims: Vec<Result<TrimPoint>>,
    cfg: WelchConfig,
    committed_here: AtomicU64,
    busy_ns: AtomicU64,
    failure: Mutex<Option<Error>>,
    markers: Mutex<Vec<BlockMarker>>,
    /// Blocks this process holds the claim of now (refreshed by the heartbeat).
    live: Mutex<BTreeSet<u64>>,
    held_elsewhere: AtomicU64,
    /// Start time of the campaign and when the manifest was last written.
    started: String,
    manifest_written: Mutex<std::time::Instant>,
}

impl Workers<'_> {
    /// Stop taking work: Ctrl-C, or a failure elsewhere.
    fn stopped(&self) -> bool {
        self.opts.stop.is_some_and(|s| s.load(Ordering::SeqCst))
            || self.failure.lock().map(|f| f.is_some()).unwrap_or(true)
    }

    fn busy(&self, since: std::time::Instant) {
        self.busy_ns
            .fetch_add(since.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }

    fn fail(&self, e: Error) {
        *self.failure.lock().expect("lock") = Some(e);
    }

    /// Claim block `b`, run it and commit it, unless stopped (then it stays
    /// uncommitted), committed meanwhile or held by another live process.
    fn run_block(&self, b: u64) {
        if self.stopped() {
            return;
        }
        let out = &self.opts.out;
        match claim_block(out, b, self.opts.resume) {
            Ok(BlockClaim::Claimed) => {}
            Ok(BlockClaim::HeldBy(_)) => {
                self.held_elsewhere.fetch_add(1, Ordering::Relaxed);
                return;
            }
            Err(e) => return self.fail(e),
        }
        if marker_path(out, b).exists() {
            // Committed by another process between our listing and our claim.
            return self.release(b);
        }
        self.live.lock().expect("lock").insert(b);
        let result = clean_block(out, b).and_then(|()| self.make_block(b));
        self.live.lock().expect("lock").remove(&b);
        self.release(b);
        match result {
            Ok(Some(m)) => self.committed(b, m),
            Ok(None) => {}
            Err(e) => self.fail(e),
        }
    }

    fn release(&self, b: u64) {
        if let Err(e) = release_block(&self.opts.out, b) {
            self.fail(e);
        }
    }

    /// The runs of block `b` and its commit; `None` when stopped.
    fn make_block(&self, b: u64) -> Result<Option<BlockMarker>> {
        let c = self.c;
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
            .flat_map(|group| group.chunks(crate::numerics::LANES))
            .collect();
        let done: Vec<Option<Result<Vec<RunRecord>>>> = chunks
            .par_iter()
            .map(|chunk| self.run_chunk(chunk))
            .collect();
        let mut rows = Vec::with_capacity(c.block_runs(b).count());
        for d in done {
            match d {
                None => return Ok(None),
                Some(rs) => rows.extend(rs?),
            }
        }
        rows.sort_by_key(|r| r.run_index);
        let t0 = std::time::Instant::now();
        let written = write_block(&self.block, &self.opts.out, b, &rows);
        self.busy(t0);
        written.map(Some)
    }

    /// Block `b` was committed: record it, tell the observer, keep the manifest current
    /// (at most every 2 s, so that an interrupted campaign's manifest is nearly so).
    fn committed(&self, b: u64, m: BlockMarker) {
        self.markers.lock().expect("lock").push(m);
        if let Some(o) = self.opts.observer {
            o.block_committed(b);
        }
        let n = self.committed_here.fetch_add(1, Ordering::SeqCst) + 1;
        if abort_after_blocks() == Some(n) {
            std::process::abort(); // crash injection for the resume tests
        }
        let mut last = self.manifest_written.lock().expect("lock");
        if last.elapsed() >= std::time::Duration::from_secs(2) {
            if let Err(e) = write_manifest(&self.identity, &self.opts.out, &self.started, None) {
                return self.fail(e);
            }
            *last = std::time::Instant::now();
        }
    }

    /// Refresh the claims of the blocks in progress every [`HEARTBEAT`] until `done`.
    fn heartbeat(&self, done: &AtomicBool) {
        let mut since = std::time::Instant::now();
        while !done.load(Ordering::SeqCst) {
            std::thread::sleep(std::time::Duration::from_millis(200));
            if since.elapsed() >= HEARTBEAT {
                let live: Vec<u64> = self.live.lock().expect("lock").iter().copied().collect();
                for b in live {
                    refresh_block_claim(&self.opts.out, b);
                }
                since = std::time::Instant::now();
            }
        }
    }

    /// The runs of one chunk, or `None` when stopped (the block is abandoned).
    fn run_chunk(&self, chunk: &[u64]) -> Option<Result<Vec<RunRecord>>> {
        if self.stopped() {
            return None;
        }
        let t0 = std::time::Instant::now();
        let rs = with_welch(&self.cfg, |welch| {
            run_chunk(self.c, &self.trims, welch, chunk)
        });
        self.busy(t0);
        if let (Ok(rs), Some(o)) = (&rs, self.opts.observer) {
            for r in rs {
                o.run_done(r.status);
            }
        }
        Some(rs)
    }
}

/// Run `work` on `threads` workers (None: rayon's global pool); the number used.
fn in_pool(threads: Option<usize>, work: impl FnOnce() + Send) -> Result<usize> {
    match threads {
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::WorkerPool {
                    threads: n,
                    source: std::sync::Arc::new(e),
                })?;
            pool.install(work);
            Ok(pool.current_num_threads())
        }
        None => {
            work();
            Ok(rayon::current_num_threads())
        }
    }
}

/// Write the manifest until the markers seen before and after the write agree: other
/// processes (shards) may commit blocks meanwhile, and the last writer must never leave
/// a stale manifest behind. The committed markers and the manifest written.
fn final_manifest(
    c: &CampaignIdentity,
    out: &std::path::Path,
    started: &str,
) -> Result<(BTreeMap<u64, BlockMarker>, serde_json::Value)> {
    let mut all = committed_blocks(out)?;
    loop {
        let complete = all.len() as u64 == c.n_blocks;
        let manifest = write_manifest(c, out, started, complete.then(utc_now).as_deref())?;
        let again = committed_blocks(out)?;
        if again.len() == all.len() {
            return Ok((all, manifest));
        }
        all = again;
    }
}

/// Run the campaign (this shard's uncommitted blocks) into `opts.out`.
pub fn execute(c: &Campaign, opts: &ExecOptions) -> Result<Summary> {
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    // A folder holding a dataset is only continued when asked to (`resume`), or by a shard
    // of it (shards of one campaign start into one folder at once).
    if out.join("manifest.json").exists() && !opts.resume && opts.shard.count == 1 {
        return Err(Error::DatasetExists {
            dir: out.display().to_string(),
        });
    }
    // Every operating point trims, or the campaign is refused before anything is written.
    let (trim_points, trims_computed) = trims_checked(c)?;
    let identity = c.identity();
    let started = prepare(&identity, out)?;
    if opts.resume {
        // Half-written files of processes killed mid-write (SIGKILL) go first.
        crate::dataset::claims::remove_dead_temporaries(out);
    }
    write_manifest(&identity, out, &started, None)?;
    let plan = plan(c, out, opts.shard, opts.resume)?;
    let (mine, todo) = (&plan.mine, &plan.todo);
    let trims = trim_points.into_iter().map(Ok).collect();
    let cfg = c.welch_config();
    // A bad PSD configuration fails the campaign before any run.
    Welch::new(cfg)?;
    let workers = Workers {
        c,
        block: c.block_context(),
        identity,
        opts,
        trims,
        cfg,
        committed_here: AtomicU64::new(0),
        busy_ns: AtomicU64::new(0),
        failure: Mutex::new(None),
        markers: Mutex::new(Vec::new()),
        live: Mutex::new(BTreeSet::new()),
        held_elsewhere: AtomicU64::new(0),
        started: started.clone(),
        manifest_written: Mutex::new(std::time::Instant::now()),
    };
    let parallel_start = std::time::Instant::now();
    let finished = AtomicBool::new(false);
    let threads = std::thread::scope(|s| {
        s.spawn(|| workers.heartbeat(&finished));
        // No more threads than runs to make (a pool of 10 000 threads for 4 runs only
        // costs its start-up).
        let runs_todo: usize = todo.iter().map(|&b| c.block_runs(b).count()).sum();
        let threads = in_pool(opts.threads.map(|n| n.min(runs_todo.max(1))), || {
            todo.par_iter().for_each(|&b| workers.run_block(b))
        });
        finished.store(true, Ordering::SeqCst);
        threads
    })?;
    let parallel_wall_s = parallel_start.elapsed().as_secs_f64();
    if let Some(e) = workers.failure.into_inner().expect("lock") {
        return Err(e);
    }
    let markers = workers.markers.into_inner().expect("lock");
    let (all, manifest) = final_manifest(&workers.identity, out, &started)?;
    let mut s = Summary {
        blocks_run: markers.len() as u64,
        blocks_skipped: (mine.len() - todo.len()) as u64,
        blocks_held_elsewhere: workers.held_elsewhere.load(Ordering::Relaxed),
        blocks_redone: plan.redone.clone(),
        interrupted: opts.stop.is_some_and(|s| s.load(Ordering::SeqCst)),
        dataset_blocks_committed: all.len() as u64,
        dataset_blocks_total: c.n_blocks(),
        threads,
        parallel_wall_s,
        busy_s: workers.busy_ns.load(Ordering::Relaxed) as f64 * 1e-9,
        trims_computed,
        ..Summary::default()
    };
    for m in &markers {
        for (k, v) in &m.runs_by_status {
            *s.runs_by_status.entry(*k).or_insert(0) += v;
        }
    }
    if let Some(by) = manifest["runs_by_status"].as_object() {
        for (k, v) in by {
            // The manifest was written from this dataset's markers, whose statuses parse.
            if let Ok(status) = k.parse::<Status>() {
                s.dataset_runs_by_status
                    .insert(status, v.as_u64().unwrap_or(0));
            }
        }
    }
    Ok(s)
}
