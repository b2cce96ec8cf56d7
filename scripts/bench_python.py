#!/usr/bin/env python3
"""The Python package's performance figures (issue 31; BENCHMARKS.md "Python package").

    scripts/bench_python.py CLI_BIN SIM_CALL_BIN WORKDIR [--runs 1000] [--rounds 3]

1. `run` of a campaign of N runs from Python against `beaver-mc run` of the same file,
   alternated (CLI, Python, CLI, Python …) in one call: wall times and their ratio.
2. `simulate` from Python against the library call (examples/profiling/sim_call.rs,
   which times SimSettings -> RunSpec -> simulate in Rust): the overhead per call in µs.
3. `check_series` of 10^7 samples: peak RSS of a fresh process against the input size.
Run it with the python of the test venv (target/tmp/pyenv/bin/python) or any venv with
the package installed.
"""

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

CAMPAIGN = """
[campaign]
name = "bench-python"
replicates = {runs}
duration = 60.0
block_size = 50
[campaign.psd]
nperseg = 1024
channels = ["ug_mps", "vg_mps", "wg_mps", "V_mps", "alpha_rad", "q_radps", "theta_rad", "nz_g"]
[integrator]
method = "rk4"
step = 0.01
"""

SIM = {"duration": 0.2, "integrator": "rk4", "step": 0.01, "turbulence": "oloop2"}

MEMORY = """
import resource, sys, numpy as np, beaver_mc as bm
runs, n = 100, 100_000
x = np.random.default_rng(1).standard_normal((runs, n))
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
c = bm.check_series(x, fs=50.0, component="u", speed=45.0, length=150.0, sigma=1.0)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(x.nbytes / 1024, base, peak)
"""


def campaign_ratio(cli: str, work: Path, runs: int, rounds: int) -> dict:
    spec = work / "bench.toml"
    spec.write_text(CAMPAIGN.format(runs=runs))
    code = (
        "import sys, time, beaver_mc as bm\n"
        "t = time.perf_counter()\n"
        "bm.run(sys.argv[1], sys.argv[2], progress=False)\n"
        "print(time.perf_counter() - t)\n"
    )
    cli_t, py_t, call_t = [], [], []
    for _ in range(rounds):
        for which in ("cli", "py"):
            out = work / which
            shutil.rmtree(out, ignore_errors=True)
            t0 = time.perf_counter()
            if which == "cli":
                subprocess.run([cli, "run", str(spec), "--out", str(out), "--quiet"], check=True)
                cli_t.append(time.perf_counter() - t0)
            else:
                p = subprocess.run([sys.executable, "-c", code, str(spec), str(out)], check=True,
                                   capture_output=True, text=True)
                py_t.append(time.perf_counter() - t0)
                call_t.append(float(p.stdout))
    return {"cli_process_s": cli_t, "python_process_s": py_t, "python_run_call_s": call_t,
            "ratio_process": statistics.median(py_t) / statistics.median(cli_t),
            "ratio_call": statistics.median(call_t) / statistics.median(cli_t)}


def simulate_overhead(sim_call: str, n: int = 200) -> dict:
    import beaver_mc as bm

    rust_us = float(subprocess.run([sim_call, json.dumps(SIM), str(n)], check=True,
                                   capture_output=True, text=True).stdout)
    rounds = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            bm.simulate(**SIM)
        rounds.append((time.perf_counter() - t0) / n * 1e6)
    py_us = statistics.median(rounds)
    return {"library_us": rust_us, "python_us": py_us, "overhead_us": py_us - rust_us}


def check_memory() -> dict:
    p = subprocess.run([sys.executable, "-c", MEMORY], check=True, capture_output=True, text=True)
    input_kib, base, peak = (float(v) for v in p.stdout.split())
    return {"input_mib": input_kib / 1024, "rss_before_mib": base / 1024, "peak_mib": peak / 1024,
            "growth_over_input": (peak - base) / input_kib}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("cli")
    ap.add_argument("sim_call")
    ap.add_argument("work", type=Path)
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    print(json.dumps({"simulate": simulate_overhead(a.sim_call),
                      "check_series_memory": check_memory(),
                      "campaign": campaign_ratio(a.cli, a.work, a.runs, a.rounds)}, indent=1))


if __name__ == "__main__":
    main()
