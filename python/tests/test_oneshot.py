"""trim, linearize, bode and simulate against the CLI on the same settings."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import polars as pl
import pytest

import beaver_mc as bm
from conftest import run_cli

SETTINGS = dict(duration=5.0, integrator="rk45", rtol=1.234567891e-7, turbulence="moderate", seed=7,
                replicate=3, inputs=["elevator:block:amplitude=0.01,start=1,duration=1"])
FLAGS = ["--duration", "5", "--integrator", "rk45", "--rtol", "1.234567891e-7", "--turbulence", "moderate",
         "--seed", "7", "--replicate", "3",
         "--input", "elevator:block:amplitude=0.01,start=1,duration=1"]


def test_trim_json_is_the_clis(cli):
    py = bm.trim(speed=50.0, altitude=1000.0, flaps=0.1).to_dict()
    out = run_cli(cli, "trim", "--speed", "50", "--altitude", "1000", "--flaps", "0.1", "--json")
    assert py == json.loads(out.stdout)


def test_linearize_matrices_are_the_clis(cli):
    lin = bm.linearize(altitude=1828.8)
    out = json.loads(run_cli(cli, "linearize", "--altitude", "1828.8", "--json").stdout)
    for name in "ABCD":
        # Bit for bit: JSON carries every f64 exactly (shortest round-trip form).
        assert np.array_equal(getattr(lin, name), np.array(out[name])), name
    assert lin.state_names == out["x_names"]
    assert [m["name"] for m in lin.modes] == [m["name"] for m in out["modes"]]
    assert not lin.A.flags.writeable
    assert pl.DataFrame(lin.modes_table()).height == len(out["modes"])


def test_linearize_with_fixed_states(cli):
    lin = bm.linearize(fix=["beta", "p", "r", "phi", "psi", "ye"])
    out = json.loads(run_cli(cli, "linearize", "--fix", "beta,p,r,phi,psi,ye", "--json").stdout)
    assert lin.A.shape == (6, 6)
    assert np.array_equal(lin.A, np.array(out["A"]))


def test_bode_is_the_clis(cli):
    b = bm.bode("elevator", outputs=["q", "nz"], points=50)
    out = json.loads(run_cli(cli, "bode", "--input", "elevator", "--outputs", "q,nz",
                             "--points", "50", "--json").stdout)
    assert b.to_dict() == out
    assert np.array_equal(b.frequency_radps, np.array(out["frequency_radps"]))
    assert np.array_equal(b.outputs["q"]["magnitude_db"], np.array(out["outputs"]["q"]["magnitude_db"]))


def test_simulate_equals_the_clis_parquet_bit_for_bit(cli, tmp_path):
    run = bm.simulate(**SETTINGS)
    assert run.status == "completed"
    f = tmp_path / "cli.parquet"
    run_cli(cli, "simulate", *FLAGS, "--out", str(f))
    want = pq.read_table(f)
    got = pa.table(run.timeseries)
    assert got.column_names == want.column_names
    for name in want.column_names:
        a = got[name].to_numpy()
        b = want[name].to_numpy()
        # Bit patterns, not values: -0.0 and NaN payloads count too.
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), name
    # The file written from Python is the command's file, byte for byte.
    g = tmp_path / "py.parquet"
    run.write(g)
    assert g.read_bytes() == f.read_bytes()


def test_simulate_settings_as_a_dict_or_keywords_agree():
    a = pa.table(bm.simulate(dict(duration=1.0, seed=2)).timeseries)
    b = pa.table(bm.simulate(duration=1.0, seed=2).timeseries)
    c = pa.table(bm.simulate(duration=1.0, seed=3).timeseries)
    assert a.equals(b)
    assert not a.equals(c)


def test_timeseries_is_zero_copy():
    run = bm.simulate(duration=2.0, integrator="rk4", step=0.01)
    addr = run._native.buffer_address("wg_mps")
    t = pa.table(run.timeseries)
    # pyarrow's buffer is the run's own allocation, not a copy.
    assert t["wg_mps"].chunks[0].buffers()[1].address == addr
    df = pl.DataFrame(run.timeseries)
    assert df["wg_mps"].to_numpy().ctypes.data == addr


def test_summary_has_the_solver_statistics():
    s = bm.simulate(duration=1.0, integrator="rk4", step=0.01).summary
    assert s["status"] == "completed"
    assert s["stats"]["steps"] == 100
    assert s["rows"] == 51


CONTROLLER = """
[controller]
[[controller.loop]]
kind = "altitude-hold"
k_h = 0.004
k_i_h = 0.0002
k_theta = 1.5
k_q = 0.6
k_i_theta = 0.3
[controller.actuator.de_rad]
min = -0.35
max = 0.35
rate = 0.35
lag_s = 0.1
"""


def test_closed_loop_simulate_equals_the_clis_file(cli, tmp_path):
    c = tmp_path / "autopilot.toml"
    c.write_text(CONTROLLER)
    run = bm.simulate(duration=5.0, integrator="rk4", step=0.01, turbulence="moderate",
                      controller=str(c))
    f = tmp_path / "cli.parquet"
    run_cli(cli, "simulate", "--duration", "5", "--integrator", "rk4", "--step", "0.01",
            "--turbulence", "moderate", "--controller", str(c), "--out", str(f))
    got, want = pa.table(run.timeseries), pq.read_table(f)
    assert "de_cmd_rad" in got.column_names
    assert got.column_names == want.column_names
    for name in want.column_names:
        assert np.array_equal(got[name].to_numpy().view(np.uint64),
                              want[name].to_numpy().view(np.uint64)), name
    g = tmp_path / "py.parquet"
    run.write(g)
    assert g.read_bytes() == f.read_bytes()
