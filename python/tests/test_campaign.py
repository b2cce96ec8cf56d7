"""run + open + analyze from Python against the CLI; Ctrl-C and resume; shards through
a process pool."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pyarrow as pa
import polars as pl
import pytest

import beaver_mc as bm
from conftest import SMALL, run_cli
from helpers import same_datasets, table


def test_run_and_analyze_equal_the_clis(cli, small_toml, tmp_path):
    ds = bm.run(small_toml, tmp_path / "py", threads=2, progress=False)
    run_cli(cli, "run", str(small_toml), "--out", str(tmp_path / "cli"), "--quiet")
    assert ds.complete and ds.summary["blocks_run"] == 4
    assert same_datasets(tmp_path / "py", tmp_path / "cli") is None
    an = ds.analyze()
    out = run_cli(cli, "analyze", str(tmp_path / "cli"), "--json", "--no-stats", check=False)
    assert out.returncode == (0 if an.passed else 1)
    assert an.to_dict() == json.loads(out.stdout)
    v = pa.table(an.verdicts)
    assert v.num_rows > 0 and "pass" in set(v["verdict"].to_pylist()) <= {"pass", "fail", "info"}
    files = an.report(tmp_path / "report")
    assert any(f.name == "index.html" for f in files)


def test_a_dict_and_toml_text_make_the_files_dataset(cli, small_toml, tmp_path):
    import tomllib

    bm.run(SMALL, tmp_path / "text", progress=False)
    bm.run(tomllib.loads(SMALL), tmp_path / "dict", progress=False)
    bm.run(small_toml, tmp_path / "file", progress=False)
    assert same_datasets(tmp_path / "text", tmp_path / "file") is None
    assert same_datasets(tmp_path / "dict", tmp_path / "file") is None


def test_streams_read_committed_parts_only(small_toml, tmp_path):
    ds = bm.run(small_toml, tmp_path / "d", progress=False)
    # A stray part (an interrupted write) is not read.
    stray = tmp_path / "d" / "runs" / "part-000099.parquet"
    stray.write_bytes((tmp_path / "d" / "runs" / "part-000000.parquet").read_bytes())
    assert pa.table(bm.open(tmp_path / "d").runs).num_rows == 8
    assert pl.DataFrame(ds.psd).height == pa.table(ds.psd).num_rows
    stray.unlink()


def test_a_damaged_part_is_refused(small_toml, tmp_path):
    bm.run(small_toml, tmp_path / "d", progress=False)
    part = tmp_path / "d" / "psd" / "part-000001.parquet"
    data = bytearray(part.read_bytes())
    data[len(data) // 2] ^= 0xFF
    part.write_bytes(bytes(data))
    ds = bm.open(tmp_path / "d")
    assert not ds.verify().intact
    with pytest.raises(bm.DatasetDamaged) as e:
        ds.analyze()
    assert "psd/part-000001.parquet" in str(e.value)
    # The stream refuses the part too, rather than hand over its rows.
    with pytest.raises(Exception, match="psd/part-000001.parquet"):
        pa.table(ds.psd)


INTERRUPT = textwrap.dedent(
    """
    import os, signal, sys, json, threading, time
    from pathlib import Path
    import beaver_mc as bm
    spec, out = sys.argv[1], sys.argv[2]
    def ctrl_c():
        # As a terminal's Ctrl-C: once a block is committed, a SIGINT arrives while the
        # main thread waits in the engine (no progress callback runs Python code in
        # which it could be raised first).
        while not list(Path(out, "_blocks").glob("block-*.json")):
            time.sleep(0.005)
        os.kill(os.getpid(), signal.SIGINT)
    threading.Thread(target=ctrl_c, daemon=True).start()
    try:
        bm.run(spec, out, threads=1, progress=False)
        print(json.dumps({"interrupted": False}))
    except KeyboardInterrupt:
        ds = bm.open(out)
        first = ds.blocks_committed
        ds = bm.run(spec, out, resume=True, progress=False)
        print(json.dumps({"interrupted": True, "first": first, "n": ds.n_blocks,
                          "after": ds.blocks_committed}))
    """
)


def test_ctrl_c_then_resume_gives_the_uninterrupted_dataset(cli, tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text(SMALL.replace("replicates = 8", "replicates = 40").replace(
        "duration = 20.0", "duration = 60.0"))
    p = subprocess.run([sys.executable, "-c", INTERRUPT, str(spec), str(tmp_path / "int")],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["interrupted"], "the interrupt came too late to test anything"
    assert 1 <= r["first"] < r["n"] and r["after"] == r["n"]
    run_cli(cli, "run", str(spec), "--out", str(tmp_path / "whole"), "--quiet")
    assert same_datasets(tmp_path / "int", tmp_path / "whole") is None


def _shard(args):
    spec, out, i, n = args
    ds = bm.run(spec, out, shard=(i, n), threads=1, progress=False)
    return ds.summary["blocks_run"]


def test_shards_through_a_process_pool_equal_one_process(small_toml, tmp_path):
    out = tmp_path / "sharded"
    with ProcessPoolExecutor(max_workers=2) as pool:
        ran = list(pool.map(_shard, [(str(small_toml), str(out), i, 3) for i in range(3)]))
    assert sum(ran) == 4
    bm.run(small_toml, tmp_path / "one", progress=False)
    assert bm.open(out).complete
    assert same_datasets(out, tmp_path / "one") is None


def test_progress_callback_counts_every_run(small_toml, tmp_path):
    seen = []
    bm.run(small_toml, tmp_path / "d", progress=lambda d, t, f: seen.append((d, t, f)))
    assert seen and seen[-1] == (8, 8, 0)


def test_partial_analysis_and_its_refusal(small_toml, tmp_path):
    bm.run(small_toml, tmp_path / "d", shard=(0, 2), progress=False)
    ds = bm.open(tmp_path / "d")
    with pytest.raises(bm.DatasetIncomplete) as e:
        ds.analyze()
    assert (e.value.committed, e.value.total) == (2, 4)
    assert ds.analyze(allow_partial=True).to_dict()["blocks"] == [2, 4]


def test_a_progress_callback_that_raises_stops_the_run_with_its_error(small_toml, tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text(SMALL.replace("replicates = 8", "replicates = 40").replace(
        "duration = 20.0", "duration = 60.0"))

    def progress(done, total, failed):
        if done >= 1:
            raise ValueError("stop here")

    with pytest.raises(ValueError, match="stop here"):
        bm.run(spec, tmp_path / "d", threads=1, progress=progress)
    ds = bm.open(tmp_path / "d")
    assert ds.blocks_committed < ds.n_blocks
    assert bm.run(spec, tmp_path / "d", resume=True, progress=False).complete
    bm.run(spec, tmp_path / "whole", progress=False)
    assert same_datasets(tmp_path / "d", tmp_path / "whole") is None
