//! The tables of a block — `runs/`, `psd/`, `timeseries/` — declared once: the column
//! names (also those the reader looks up: [`stat_column`], [`startup_column`]), types
//! and nullability, and the writer that makes a block's parts and commits it.

use super::blocks::{marker_path, part_name, BlockMarker, NUMERICS_VERSION};
use super::integrity::PartRecord;
use super::parquet::{write_atomic, write_batches};
use super::staging::{roll_forward, staged_path};
use super::table::{Col, Table};
use crate::campaign::expand::Cell;
use crate::campaign::Campaign;
use crate::error::Result;
use crate::sim::{Status, GUST_CHANNELS};
use std::collections::BTreeMap;
use std::path::Path;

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
    /// Time reached [s].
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
    /// Welch PSD per PSD channel (completed runs only).
    pub psd: Vec<Vec<f64>>,
    /// Decimated time series: time, then the selected channels.
    pub ts: Option<Vec<Vec<f64>>>,
    /// Wall time of the run [s] (of the batch / lanes when run in lanes).
    pub wall_s: f64,
}

/// Provenance key-values of every part of block `b`.
fn provenance(c: &Campaign, b: u64) -> Vec<(String, String)> {
    let r = c.block_runs(b);
    vec![
        ("beaver_mc.spec_sha256".into(), c.sha256.clone()),
        (
            "beaver_mc.campaign_seed".into(),
            c.spec.campaign.seed.to_string(),
        ),
        ("beaver_mc.block".into(), b.to_string()),
        ("beaver_mc.runs".into(), format!("{}..{}", r.start, r.end)),
    ]
}

/// The `runs/` table of a block: one row per run — indices, the cell's settings (null
/// where a setting does not apply), status, solver work, per-channel statistics.
fn runs_table(c: &Campaign, rows: &[RunRecord]) -> Table {
    let cs = &c.spec.campaign;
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
    t.push("seed", Col::U64(rows.iter().map(|_| cs.seed).collect()));
    settings_columns(&mut t, c, rows);
    status_columns(&mut t, rows);
    statistics_columns(&mut t, c, rows);
    t
}

/// The cell's settings of every run (null where a setting does not apply); the columns
/// of later issues' settings only in campaigns that use them.
fn settings_columns(t: &mut Table, c: &Campaign, rows: &[RunRecord]) {
    let cells: Vec<&Cell> = rows.iter().map(|r| &c.cells[r.cell as usize]).collect();
    macro_rules! fcol {
        ($($name:literal => $f:ident),*) => {$( t.push($name, Col::F64OrNull(cells.iter().map(|c| c.$f).collect())); )*};
    }
    macro_rules! scol {
        ($($name:literal => $f:ident),*) => {$( t.push($name, Col::Str(cells.iter().map(|c| c.$f.name().to_string()).collect())); )*};
    }
    fcol!("speed_mps" => speed_mps, "altitude_m" => altitude_m, "flaps_rad" => flaps_rad, "rpm" => rpm, "gamma_rad" => gamma_rad);
    scol!("turbulence" => turbulence);
    fcol!("sigma_u_mps" => sigma_u_mps, "sigma_v_mps" => sigma_v_mps, "sigma_w_mps" => sigma_w_mps, "length_u_m" => length_u_m, "length_v_m" => length_v_m, "length_w_m" => length_w_m);
    scol!("length_convention" => length_convention, "filter" => filter, "noise" => noise);
    fcol!("noise_dt_s" => noise_dt_s);
    scol!("start" => start, "integrator" => integrator);
    fcol!("rtol" => rtol, "atol" => atol, "min_step_s" => min_step_s, "max_step_s" => max_step_s, "step_s" => step_s);
    scol!("min_step_policy" => min_step_policy);
    // Issue 19's settings: columns only in campaigns that use them (docs/linear.md), so
    // other campaigns' runs/ tables are as before.
    if c.cells.iter().any(|cell| !cell.model.is_nonlinear()) {
        scol!("model" => model);
    }
    // Issue 20's spectrum: likewise only where a cell is not Dryden.
    if c.cells.iter().any(|cell| !cell.spectrum.is_dryden()) {
        scol!("spectrum" => spectrum);
    }
    // Issue 20's rotational gusts: likewise.
    if c.rotational() {
        t.push(
            "rotational",
            Col::Str(cells.iter().map(|c| c.rotational.to_string()).collect()),
        );
    }
    if c.cells.iter().any(|cell| !cell.fix_states.is_empty()) {
        t.push(
            "fix_states",
            Col::Str(cells.iter().map(|c| c.fix_states.to_string()).collect()),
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
fn statistics_columns(t: &mut Table, c: &Campaign, rows: &[RunRecord]) {
    for (k, ch) in c.written_channels().iter().enumerate().skip(1) {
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
    let n_startup = if c.rotational() { 6 } else { 3 };
    for (a, ch) in crate::campaign::STARTUP_CHANNELS
        .iter()
        .enumerate()
        .take(n_startup)
    {
        t.push(
            startup_column(ch),
            Col::F64(rows.iter().map(|r| r.startup_ms[a]).collect()),
        );
    }
}

/// The `psd/` table of a block: long format, completed runs only.
fn psd_table(c: &Campaign, rows: &[RunRecord]) -> Table {
    let cs = &c.spec.campaign;
    let freqs = c.welch_config().frequencies(cs.output_rate);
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
    t
}

/// The `timeseries/` table of a block (long format, decimated), when asked.
fn timeseries_table(c: &Campaign, rows: &[RunRecord]) -> Option<Table> {
    let (_, chans) = c.timeseries_selection()?;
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
/// place ([`super::staging`]).
pub fn write_block(c: &Campaign, out: &Path, b: u64, rows: &[RunRecord]) -> Result<BlockMarker> {
    let cs = &c.spec.campaign;
    let meta = provenance(c, b);
    let cfg = c.welch_config();
    let mut meta_psd = meta.clone();
    meta_psd.push(("beaver_mc.psd".into(), format!("welch hann nperseg={} noverlap={} density one-sided no-detrend fs={} Hz; units (channel unit)^2/Hz", cfg.nperseg, cfg.noverlap, cs.output_rate)));
    let mut tables = vec![
        ("runs", runs_table(c, rows), &meta),
        ("psd", psd_table(c, rows), &meta_psd),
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
        *by.entry(r.status.name().to_string()).or_insert(0) += 1;
    }
    let range = c.block_runs(b);
    let marker = BlockMarker {
        block: b,
        first_run: range.start,
        end_run: range.end,
        runs_by_status: by,
        parts: files.iter().map(|f| f.path.clone()).collect(),
        files,
        spec_sha256: c.sha256.clone(),
        numerics: NUMERICS_VERSION,
    };
    let text = serde_json::to_string_pretty(&marker).expect("serialisable");
    write_atomic(&marker_path(out, b), text.as_bytes())?;
    roll_forward(out, &marker)?;
    Ok(marker)
}
