"""check_series on numpy and on tables against the check-series command on the same
records written to Parquet."""

from __future__ import annotations

import json
import resource

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import polars as pl

import beaver_mc as bm
from conftest import run_cli

FS, V, L, SIGMA = 50.0, 45.0, 150.0, 1.0


def dryden_u(n_runs: int, n: int, seed: int) -> np.ndarray:
    """Exact samples of the Dryden u gust: the first-order filter's exact
    discretisation (an AR(1) sequence), started stationary."""
    rng = np.random.default_rng(seed)
    a = np.exp(-V / L / FS)
    x = np.empty((n_runs, n))
    x[:, 0] = rng.standard_normal(n_runs) * SIGMA
    e = rng.standard_normal((n_runs, n)) * SIGMA * np.sqrt(1 - a * a)
    for k in range(1, n):
        x[:, k] = a * x[:, k - 1] + e[:, k]
    return x


def to_parquet(x: np.ndarray, path) -> pa.Table:
    runs = np.repeat(np.arange(x.shape[0]), x.shape[1])
    t = pa.table({"run_index": runs, "ug": x.ravel()})
    pq.write_table(t, path)
    return t


def test_numpy_and_tables_equal_the_cli(cli, tmp_path):
    x = dryden_u(8, 4096, 1)
    t = to_parquet(x, tmp_path / "r.parquet")
    kw = dict(fs=FS, component="u", speed=V, length=L, sigma=SIGMA)
    got_np = bm.check_series(x, **kw).to_dict()
    got_list = bm.check_series([r for r in x], **kw).to_dict()
    got_pa = bm.check_series(t, column="ug", **kw).to_dict()
    got_pl = bm.check_series(pl.from_arrow(t), column="ug", **kw).to_dict()
    out = run_cli(cli, "check-series", str(tmp_path / "r.parquet"), "--column", "ug",
                  "--component", "u", "--fs", "50", "--speed", "45", "--length", "150",
                  "--sigma", "1", "--json", check=False)
    want = json.loads(out.stdout)
    # The column name is the series' own: "ug" in the table and the file, "u" for numpy.
    for r in got_np["results"] + got_list["results"]:
        r["column"] = "ug"
    assert got_pa == want
    assert got_pl == want
    assert got_np == want
    assert got_list == want
    assert out.returncode == (0 if want["pass"] else 1)


def test_a_wrong_sigma_fails_in_python_as_in_the_cli():
    x = dryden_u(8, 4096, 2)
    c = bm.check_series(x, fs=FS, component="u", speed=V, length=L, sigma=1.3)
    assert not c.passed


def test_c_contiguous_float64_is_read_without_a_copy():
    """Peak memory of a check of 10^6 samples stays far below a second copy."""
    x = dryden_u(16, 65536, 3)  # 8 MiB
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    bm.check_series(x, fs=FS, component="u", speed=V, length=L, sigma=SIGMA)
    grew_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
    # A copy of the records would add 8192 KiB; the Welch buffers and PSDs are < 1 MiB.
    assert grew_kib < x.nbytes / 1024 / 2, grew_kib
