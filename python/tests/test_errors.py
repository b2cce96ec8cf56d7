"""Every exception class raised by a real bad input, with the CLI's message (without
its command-line advice) and its fields; no Rust panic reaches Python."""

from __future__ import annotations

import errno

import numpy as np
import pytest

import beaver_mc as bm
from conftest import SMALL, run_cli


def cli_message(cli, *args) -> str:
    p = run_cli(cli, *args, check=False)
    assert p.returncode == 2, p.stderr
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("error: ")
    return line[len("error: "):]


def test_spec_error_carries_the_key(cli):
    with pytest.raises(bm.SpecError) as e:
        bm.simulate(integrator="rk99")
    assert isinstance(e.value, ValueError)
    assert e.value.key == "integrator"
    assert str(e.value) == cli_message(cli, "simulate", "--integrator", "rk99", "--out", "/dev/null")


def test_a_campaign_key_path(tmp_path):
    with pytest.raises(bm.SpecError) as e:
        bm.run(SMALL.replace("step = 0.01", "step = -0.01"), tmp_path / "d", progress=False)
    assert e.value.key == "integrator.step"


def test_unknown_setting_and_bad_value():
    with pytest.raises(bm.SpecError) as e:
        bm.simulate(spede=40.0)
    assert e.value.key == "spede" and "speed" in str(e.value)
    with pytest.raises(bm.SpecError) as e:
        bm.trim(speed=float("nan"))
    assert e.value.key == "speed"
    with pytest.raises(bm.SpecError):
        bm.trim(gamma=0.01, pz=20.0)


def test_trim_error(cli):
    with pytest.raises(bm.TrimError) as e:
        bm.trim(speed=5.0)
    assert str(e.value) == cli_message(cli, "trim", "--speed", "5")


def test_dataset_exists_is_a_file_exists_error(tmp_path, small_toml):
    bm.run(small_toml, tmp_path / "d", progress=False)
    with pytest.raises(FileExistsError) as e:
        bm.run(small_toml, tmp_path / "d", progress=False)
    assert isinstance(e.value, bm.DatasetExists)
    assert str(e.value).endswith("already holds a dataset") or "dataset" in str(e.value)


def test_io_error_is_an_os_error(tmp_path):
    with pytest.raises(OSError) as e:
        bm.open(tmp_path / "nowhere")
    assert isinstance(e.value, bm.BeaverOSError)
    assert e.value.errno == errno.ENOENT


def test_conflict_and_damage(tmp_path, small_toml):
    bm.run(small_toml, tmp_path / "d", progress=False)
    with pytest.raises(bm.DatasetConflict):
        bm.run(SMALL.replace("py-small", "other"), tmp_path / "d", resume=True, progress=False)
    (tmp_path / "d" / "runs" / "part-000000.parquet").write_bytes(b"PAR1 broken")
    with pytest.raises(bm.DatasetDamaged) as e:
        bm.open(tmp_path / "d").analyze()
    assert e.value.problems


def test_format_error(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "manifest.json").write_text("{not json")
    with pytest.raises(bm.FormatError):
        bm.open(tmp_path / "d")


def test_check_series_bad_records():
    with pytest.raises(bm.SpecError) as e:
        bm.check_series(np.zeros((1, 4096)), fs=50, component="u", speed=45, length=150, sigma=1)
    assert e.value.key == "records"
    x = np.zeros((4, 4096))
    x[2, 7] = np.nan
    with pytest.raises(bm.SpecError, match="not finite"):
        bm.check_series(x, fs=50, component="u", speed=45, length=150, sigma=1)
    with pytest.raises(bm.SpecError) as e:
        bm.check_series(np.zeros((4, 10)), fs=50, component="u", speed=45, length=150, sigma=1)
    assert "shorter than one Welch segment" in str(e.value)
    with pytest.raises(bm.SpecError):
        bm.check_series(np.zeros((4, 4096)), fs=50, component="x", speed=45, length=150, sigma=1)


HOSTILE = [
    lambda: bm.simulate(duration=-1.0),
    lambda: bm.simulate(duration=1e300),
    lambda: bm.simulate(step=0.0, integrator="rk4"),
    lambda: bm.simulate(output_rate=0.0),
    lambda: bm.simulate(seed=-5),
    lambda: bm.simulate(inputs=["elevator:block:amplitude=nan"]),
    lambda: bm.simulate(inputs=[3]),
    lambda: bm.simulate(initial="/dev/zero"),
    lambda: bm.simulate(fix="V,V,nonsense"),
    lambda: bm.linearize(fix=["nope"]),
    lambda: bm.bode("nothing"),
    lambda: bm.bode("elevator", points=0),
    lambda: bm.bode("elevator", from_radps=-1.0),
    lambda: bm.run({"campaign": {"name": None}}, "/tmp/never", progress=False),
    lambda: bm.run("[campaign\n", "/tmp/never", progress=False),
    lambda: bm.run(SMALL, "/tmp/never-x", shard=(3, 2), progress=False),
    lambda: bm.run(SMALL, "/tmp/never-y", threads=0, progress=False),
    lambda: bm.open("/dev/null"),
    lambda: bm.check_series(np.zeros((3, 4096)), fs=-1, component="u", speed=45, length=150, sigma=1),
    lambda: bm.check_series(np.zeros((3, 4096)), fs=50, component="u", speed=45, length=150, sigma=1,
                            sampling="zoh"),
    lambda: bm.check_series(np.zeros((3, 4096)), fs=50, component="u", speed=45, length=150, sigma=1,
                            nperseg=10**12),
]


@pytest.mark.parametrize("call", HOSTILE)
def test_hostile_input_raises_a_beaver_error_never_a_panic(call):
    with pytest.raises(Exception) as e:
        call()
    # PanicException derives from BaseException, not Exception: reaching here proves
    # it was none; and it is one of the package's classes (or TypeError for a Python
    # value of the wrong type).
    assert isinstance(e.value, (bm.BeaverError, TypeError)), repr(e.value)
