"""Loaders for beaver-mc campaign datasets (Parquet folders written by `beaver-mc run`).

A dataset folder holds ``runs/``, ``psd/`` and optionally ``timeseries/`` (each a set of
``part-*.parquet`` files), ``manifest.json`` and ``_blocks/`` (commit markers). Files
starting with ``.`` or ``_`` are never data, so pyarrow, polars and DuckDB read each
sub-folder as it stands, e.g. ``pyarrow.dataset.dataset("out/runs")`` or
``polars.scan_parquet("out/runs/*.parquet")``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.dataset as ds

__all__ = ["manifest", "runs", "psd", "timeseries", "ensemble_psd"]


def manifest(folder: str | Path) -> dict:
    """The campaign manifest (spec as given and resolved, hash, provenance, counts)."""
    return json.loads((Path(folder) / "manifest.json").read_text())


def _table(folder: str | Path, sub: str):
    return ds.dataset(str(Path(folder) / sub), format="parquet").to_table()


def runs(folder: str | Path):
    """One row per run: settings, status, solver work, per-channel statistics."""
    return _table(folder, "runs")


def psd(folder: str | Path):
    """Per-run one-sided Welch PSD, long format (run_index, channel, frequency_hz, psd)."""
    return _table(folder, "psd")


def timeseries(folder: str | Path):
    """Decimated time series, long format (run_index, time_s, channels ...), if written."""
    return _table(folder, "timeseries")


def ensemble_psd(folder: str | Path, channel: str, cell_index: int = 0):
    """Ensemble-mean PSD of `channel` over the completed runs of one cell.

    Returns (frequency_hz, mean_psd, n_runs) as numpy arrays / int.
    """
    r = runs(folder)
    sel = pc.and_(pc.equal(r["cell_index"], cell_index), pc.equal(r["status"], "completed"))
    ids = r.filter(sel)["run_index"]
    p = psd(folder)
    p = p.filter(pc.and_(pc.equal(p["channel"], channel), pc.is_in(p["run_index"], value_set=ids)))
    f = p["frequency_hz"].to_numpy()
    v = p["psd"].to_numpy()
    freqs = np.unique(f)
    mean = np.array([v[f == x].mean() for x in freqs])
    return freqs, mean, len(ids)
