"""Loaders of beaver-mc dataset folders as plain Parquet (pyarrow and polars), for
notebooks that read a folder as it stands; ``beaver_mc.open(dir)`` reads the same
tables through the engine, each part checked against its marker.

A dataset folder (written by ``beaver-mc run`` or ``beaver_mc.run``) holds ``runs/``,
``psd/`` and optionally ``timeseries/`` (each a set of ``part-*.parquet`` files),
``manifest.json``, ``_blocks/`` (commit markers) and, after ``analyze`` or ``report``,
``stats/``. Files starting with ``.`` or ``_`` are never data, so pyarrow, polars and
DuckDB read each sub-folder as it stands::

    pyarrow.dataset.dataset("out/quick/runs")
    polars.scan_parquet("out/quick/runs/*.parquet")

Units are SI and radians, named in the column names (``V_mps``, ``alpha_rad``).
Needs pyarrow and polars (``pip install "./python[analysis]"``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import polars as pl
import pyarrow.compute as pc
import pyarrow.dataset as ds

__all__ = [
    "dataset_dir",
    "manifest",
    "runs",
    "psd",
    "timeseries",
    "ensemble_psd",
    "scan",
    "runs_pl",
    "psd_pl",
    "timeseries_pl",
    "verdicts_pl",
    "stats_psd_pl",
    "departures_pl",
]


def dataset_dir(default: str = "../out/quick") -> Path:
    """The dataset a notebook works on: ``$BEAVER_MC_DATASET`` or `default`.

    Raises FileNotFoundError with the command that makes it when it is missing.
    """
    d = Path(os.environ.get("BEAVER_MC_DATASET", default))
    if not (d / "manifest.json").exists():
        raise FileNotFoundError(
            f"{d}: no beaver-mc dataset; make it with "
            "`cargo run --release -- run campaigns/quick.toml --out out/quick --resume --report`"
        )
    return d


def manifest(folder: str | Path) -> dict:
    """The campaign manifest (spec as given and resolved, hash, provenance, counts)."""
    return json.loads((Path(folder) / "manifest.json").read_text())


# --- pyarrow -------------------------------------------------------------------------

def _table(folder: str | Path, sub: str):
    return ds.dataset(str(Path(folder) / sub), format="parquet").to_table()


def runs(folder: str | Path):
    """One row per run: settings, status, solver work, per-channel statistics (pyarrow)."""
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


# --- polars --------------------------------------------------------------------------

def scan(folder: str | Path, sub: str) -> pl.LazyFrame:
    """Lazy polars scan of one sub-folder (``runs``, ``psd``, ``timeseries``) or a
    ``stats/*.parquet`` file."""
    p = Path(folder) / sub
    pattern = str(p) if p.suffix == ".parquet" else str(p / "*.parquet")
    return pl.scan_parquet(pattern)


def runs_pl(folder: str | Path) -> pl.DataFrame:
    """runs/ as a polars DataFrame, in run order."""
    return scan(folder, "runs").sort("run_index").collect()


def psd_pl(folder: str | Path) -> pl.DataFrame:
    """psd/ as a polars DataFrame (long format)."""
    return scan(folder, "psd").collect()


def timeseries_pl(folder: str | Path) -> pl.DataFrame:
    """timeseries/ as a polars DataFrame (long format), sorted by run and time."""
    return scan(folder, "timeseries").sort(["run_index", "time_s"]).collect()


def verdicts_pl(folder: str | Path) -> pl.DataFrame:
    """stats/verdicts.parquet: one row per cell × channel × statistic."""
    return scan(folder, "stats/verdicts.parquet").collect()


def stats_psd_pl(folder: str | Path) -> pl.DataFrame:
    """stats/ensemble_psd.parquet: ensemble-mean PSD, 99 % band, expected Welch
    estimate and continuous theory per cell × channel × bin."""
    return scan(folder, "stats/ensemble_psd.parquet").collect()


def departures_pl(folder: str | Path) -> pl.DataFrame:
    """stats/departures.parquet: each nonlinear cell's departure from its linear twin
    per response channel (paired ln-variance ratio, mean difference, PSD ln ratio;
    docs/linear.md). No rows when the campaign has no linear twins."""
    return scan(folder, "stats/departures.parquet").collect()
