"""Loaders, theory and plotting helpers for beaver-mc campaign datasets.

A dataset folder (written by ``beaver-mc run``) holds ``runs/``, ``psd/`` and optionally
``timeseries/`` (each a set of ``part-*.parquet`` files), ``manifest.json``, ``_blocks/``
(commit markers) and, after ``beaver-mc analyze`` or ``report``, ``stats/``
(``verdicts.parquet``, ``ensemble_psd.parquet``). Files starting with ``.`` or ``_`` are
never data, so pyarrow, polars and DuckDB read each sub-folder as it stands::

    pyarrow.dataset.dataset("out/quick/runs")
    polars.scan_parquet("out/quick/runs/*.parquet")
    duckdb.sql("select * from 'out/quick/runs/*.parquet'")

Units are SI and radians, named in the column names (``V_mps``, ``alpha_rad``).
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
    "dryden_psd",
    "dryden_filter",
    "plot_psd_vs_theory",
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


# --- theory (independent of the Rust code) -------------------------------------------

def dryden_psd(axis: str, f_hz, sigma: float, length_m: float, v_mps: float):
    """One-sided Dryden PSD per Hz (MIL-F-8785C form, 8785C lengths).

    u: 4σ²τ / (1 + (2πfτ)²);  v, w: 2σ²τ (1 + 3(2πfτ)²) / (1 + (2πfτ)²)²,  τ = L/V.
    Each integrates to σ² over 0 … ∞.
    """
    f = np.asarray(f_hz, dtype=float)
    tau = length_m / v_mps
    x2 = (2 * np.pi * f * tau) ** 2
    if axis == "u":
        return 4 * sigma**2 * tau / (1 + x2)
    return 2 * sigma**2 * tau * (1 + 3 * x2) / (1 + x2) ** 2


def dryden_filter(axis: str, sigma: float, length_m: float, v_mps: float):
    """State-space (A, B, C, D) of the forming filter driven by unit white noise
    (R(τ) = δ(τ)); output the gust velocity. u: first order; v, w: second order."""
    a = v_mps / length_m
    if axis == "u":
        return (np.array([[-a]]), np.array([[1.0]]), np.array([[sigma * np.sqrt(2 * a)]]),
                np.zeros((1, 1)))
    s = np.sqrt(length_m / v_mps)
    b0 = sigma * s * a * a
    b1 = sigma * np.sqrt(3) * s * a
    return (np.array([[0.0, 1.0], [-a * a, -2 * a]]), np.array([[0.0], [1.0]]),
            np.array([[b0, b1]]), np.zeros((1, 1)))


# --- plotting ------------------------------------------------------------------------

def plot_psd_vs_theory(ax, df: pl.DataFrame, title: str | None = None):
    """Plot one cell × channel of stats/ensemble_psd.parquet on `ax` (log–log): the
    Monte-Carlo mean, the expected Welch estimate with its 99 % band, the continuous
    theory. Bins 0, 1 (DC leakage of the undetrended mean) and Nyquist are left out."""
    d = df.sort("frequency_hz")[2:-1]
    f = d["frequency_hz"].to_numpy()
    ax.fill_between(f, d["band99_lo"].to_numpy(), d["band99_hi"].to_numpy(),
                    color="tab:blue", alpha=0.2, lw=0, label="99 % band")
    ax.loglog(f, d["psd_mean"].to_numpy(), color="tab:blue", lw=2, label="Monte-Carlo mean")
    ax.loglog(f, d["psd_expected"].to_numpy(), color="k", lw=1, label="expected Welch")
    ax.loglog(f, d["psd_continuous"].to_numpy(), "--", color="0.5", lw=1, label="continuous")
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("PSD [unit²/Hz]")
    if title:
        ax.set_title(title)
    return ax
