//! `run(campaign, ...)`: a campaign executed by the library's executor in a worker
//! thread, with the GIL released. The calling thread wakes every 100 ms to report
//! progress to a Python callback and to let Python see signals: a KeyboardInterrupt sets
//! the executor's stop flag (the runs in progress finish, their blocks commit), then is
//! raised once the executor has returned, with every committed block kept.

use crate::errors::OrPy;
use crate::json_text;
use beaver_mc::campaign::{Campaign, ExecOptions, Observer, Shard};
use beaver_mc::sim::Status;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;

/// How a campaign is given: a TOML file, TOML text, or a table as JSON text (a dict).
fn campaign_of(kind: &str, value: &str) -> PyResult<Campaign> {
    match kind {
        "path" => Campaign::load(Path::new(value)).or_py(),
        "toml" => Campaign::parse(value, "<campaign string>").or_py(),
        "json" => {
            let v: serde_json::Value = crate::settings_value(value)?;
            // The dict as TOML text, parsed by the one campaign parser (its checks and
            // its messages); a value TOML cannot hold (None) is refused here.
            let t = toml::Value::try_from(v).map_err(|e| {
                crate::errors::spec_error(
                    "<campaign dict>",
                    None,
                    &format!("not a TOML table: {e}"),
                )
            })?;
            let text = toml::to_string(&t).map_err(|e| {
                crate::errors::spec_error(
                    "<campaign dict>",
                    None,
                    &format!("not a TOML table: {e}"),
                )
            })?;
            Campaign::parse(&text, "<campaign dict>").or_py()
        }
        other => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "campaign kind {other}"
        ))),
    }
}

/// Counts runs as the executor reports them.
#[derive(Default)]
struct Counter {
    done: AtomicU64,
    failed: AtomicU64,
}

impl Observer for Counter {
    fn run_done(&self, status: Status) {
        self.done.fetch_add(1, Ordering::Relaxed);
        if status != Status::Completed {
            self.failed.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// `campaign_info(kind, value)`: name, cells, runs, blocks and spec hash of a campaign
/// (`run --dry-run --json` without the trims), as JSON.
#[pyfunction]
pub fn campaign_info(kind: &str, value: &str) -> PyResult<String> {
    let c = campaign_of(kind, value)?;
    json_text(&serde_json::json!({
        "name": c.spec.campaign.name, "cells": c.cells, "n_cells": c.n_cells(),
        "replicates": c.spec.campaign.replicates, "n_runs": c.n_runs(),
        "n_blocks": c.n_blocks(), "block_size": c.block_size(), "spec_sha256": c.sha256,
    }))
}

/// `run_campaign(kind, value, out, ...)`: the summary's JSON.
#[pyfunction]
#[pyo3(signature = (kind, value, out, threads=None, shard=None, resume=false, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn run_campaign(
    py: Python<'_>,
    kind: &str,
    value: &str,
    out: PathBuf,
    threads: Option<usize>,
    shard: Option<(u64, u64)>,
    resume: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let c = campaign_of(kind, value)?;
    let shard = match shard {
        Some((i, n)) => format!("{i}/{n}").parse::<Shard>().or_py()?,
        None => Shard::default(),
    };
    if let Some(n) = threads {
        if !(1..=1024).contains(&n) {
            return Err(crate::errors::spec_error(
                "run()",
                Some("threads"),
                &format!("must be in 1..=1024, got {n}"),
            ));
        }
    }
    let total = c.shard_runs(shard);
    let stop = AtomicBool::new(false);
    let counter = Counter::default();
    let mut raised: Option<PyErr> = None;
    let result = std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel();
        // Sync for the detached wait (only this thread receives).
        let rx = std::sync::Mutex::new(rx);
        let (c, stop, counter, out) = (&c, &stop, &counter, &out);
        s.spawn(move || {
            let opts = ExecOptions::new(out.clone())
                .threads(threads)
                .shard(shard)
                .resume(resume)
                .stop(Some(stop))
                .observer(Some(counter as &dyn Observer));
            let _ = tx.send(beaver_mc::execute(c, &opts));
        });
        loop {
            let got = py.detach(|| match rx.lock() {
                Ok(r) => r.recv_timeout(Duration::from_millis(100)),
                Err(_) => Err(mpsc::RecvTimeoutError::Disconnected),
            });
            let done = counter.done.load(Ordering::Relaxed);
            if raised.is_none() {
                if let Some(cb) = &progress {
                    if let Err(e) =
                        cb.call1(py, (done, total, counter.failed.load(Ordering::Relaxed)))
                    {
                        stop.store(true, Ordering::SeqCst);
                        raised = Some(e);
                    }
                }
            }
            match got {
                Ok(r) => break Some(r),
                Err(mpsc::RecvTimeoutError::Disconnected) => break None,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
            }
            if raised.is_none() {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::SeqCst);
                    raised = Some(e);
                }
            }
        }
    });
    if let Some(e) = raised {
        // The committed blocks are on disk; the executor's own error (if any) is
        // secondary to the interrupt.
        return Err(e);
    }
    let summary = result
        .ok_or_else(|| {
            pyo3::exceptions::PyRuntimeError::new_err(
                "the campaign's worker thread ended without a result",
            )
        })?
        .or_py()?;
    json_text(&serde_json::json!({
        "blocks_run": summary.blocks_run,
        "blocks_skipped": summary.blocks_skipped,
        "runs_by_status": summary.runs_by_status,
        "dataset_runs_by_status": summary.dataset_runs_by_status,
        "dataset_blocks_committed": summary.dataset_blocks_committed,
        "dataset_blocks_total": summary.dataset_blocks_total,
        "interrupted": summary.interrupted,
        "threads": summary.threads,
        "parallel_wall_s": summary.parallel_wall_s,
        "busy_s": summary.busy_s,
        "trims_computed": summary.trims_computed,
        "blocks_held_elsewhere": summary.blocks_held_elsewhere,
        "blocks_redone": summary.blocks_redone,
    }))
}
