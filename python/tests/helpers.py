"""Content comparison of datasets: every committed row of runs/ and psd/ (wall time
excluded: it measures the machine), floats compared by their bit patterns."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

import beaver_mc as bm

SKIP = {"wall_time_s"}


def table(stream) -> pa.Table:
    t = pa.table(stream)
    keys = [k for k in ("run_index", "channel", "frequency_hz", "time_s", "level_sigma")
            if k in t.column_names]
    return t.sort_by([(k, "ascending") for k in keys]) if keys else t


def bits(col: pa.ChunkedArray):
    col = col.combine_chunks()
    if pa.types.is_floating(col.type):
        return col.to_numpy(zero_copy_only=False).view(np.uint64)
    return col.to_pylist()


def same_tables(a: pa.Table, b: pa.Table) -> str | None:
    """None when equal, else the first difference."""
    ca = [c for c in a.column_names if c not in SKIP]
    cb = [c for c in b.column_names if c not in SKIP]
    if ca != cb:
        return f"columns {ca} vs {cb}"
    if a.num_rows != b.num_rows:
        return f"{a.num_rows} vs {b.num_rows} rows"
    for c in ca:
        x, y = bits(a[c]), bits(b[c])
        if not (np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y):
            return f"column {c} differs"
    return None


def same_datasets(d1, d2) -> str | None:
    a, b = bm.open(d1), bm.open(d2)
    for name in ("runs", "psd", "timeseries", "crossings"):
        why = same_tables(table(getattr(a, name)), table(getattr(b, name)))
        if why:
            return f"{name}: {why}"
    return None
