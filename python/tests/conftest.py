"""Shared set-up of the package's tests: the CLI binary (``BEAVER_MC_BIN``, set by the
Rust test that runs this suite) and small campaigns.

Every test fails on a ``PanicException`` reaching Python (a Rust panic in the bindings):
pytest reports it as an error, and ``no_panic`` below makes the hostile-input tests
say so explicitly.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

SMALL = """
[campaign]
name = "py-small"
replicates = 8
duration = 20.0
block_size = 2
[campaign.psd]
nperseg = 256
channels = ["ug_mps", "vg_mps", "wg_mps", "q_radps"]
[integrator]
method = "rk4"
step = 0.01
"""


@pytest.fixture(scope="session")
def cli() -> str:
    b = os.environ.get("BEAVER_MC_BIN")
    if not b:
        pytest.fail("BEAVER_MC_BIN is not set (the Rust test python_package_tests sets it)")
    return b


def run_cli(cli: str, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    p = subprocess.run([cli, *args], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"{args}: exit {p.returncode}\n{p.stderr}")
    return p


@pytest.fixture()
def small_toml(tmp_path: Path) -> Path:
    p = tmp_path / "small.toml"
    p.write_text(SMALL)
    return p
