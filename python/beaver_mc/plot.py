"""Figures of beaver-mc results with matplotlib (the axes are the caller's)."""

from __future__ import annotations

from typing import Any

__all__ = ["plot_psd_vs_theory", "plot_verdicts"]


def plot_psd_vs_theory(ax, df: Any, title: str | None = None):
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


def plot_verdicts(ax, verdicts: Any, statistic: str = "log_bias"):
    """One statistic of an analysis' verdict table (``Analysis.verdicts`` or
    stats/verdicts.parquet; Arrow or polars) per cell × channel: its value with ±2 SE,
    the acceptance limit as a band, failures in red."""
    import numpy as np
    import polars as pl

    v = pl.DataFrame(verdicts) if not isinstance(verdicts, pl.DataFrame) else verdicts
    d = v.filter(pl.col("statistic") == statistic).sort(["cell_index", "channel"])
    if d.height == 0:
        raise ValueError(f"no statistic {statistic!r} in the verdicts")
    x = np.arange(d.height)
    value, se, limit = (d[c].to_numpy() for c in ("value", "se", "limit"))
    colors = ["tab:red" if s == "fail" else "tab:blue" for s in d["verdict"].to_list()]
    ax.errorbar(x, value, yerr=2 * np.nan_to_num(se), fmt="none", ecolor="0.6")
    ax.scatter(x, value, c=colors, zorder=3)
    ax.fill_between(x, -limit, limit, step="mid", color="tab:green", alpha=0.15,
                    label="acceptance")
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.set_xticks(x, [f"{c}:{ch}" for c, ch in zip(d["cell_index"], d["channel"])],
                  rotation=60, ha="right", fontsize=7)
    ax.set_ylabel(statistic)
    ax.legend(loc="best")
    return ax
