"""Smoke test: read a beaver-mc dataset folder as it stands and cross-check it.

Usage: python smoke_read_dataset.py DATASET_DIR   (prints one JSON object)
"""

import json
import sys
from pathlib import Path

from beaver_mc import io as ba  # noqa: E402

folder = sys.argv[1]
m = ba.manifest(folder)
r = ba.runs(folder)
p = ba.psd(folder)
status = r["status"].to_pylist()
completed = sum(1 for s in status if s == "completed")
n_channels = len(m["spec_resolved"]["campaign"]["psd"]["channels"])
n_bins = m["spec_resolved"]["campaign"]["psd"]["nperseg"] // 2 + 1
f, mean, n = ba.ensemble_psd(folder, "wg_mps", 0)
print(json.dumps({
    "runs": r.num_rows,
    "n_runs_manifest": m["spec_resolved"]["n_runs"],
    "completed": completed,
    "psd_rows": p.num_rows,
    "psd_rows_expected": completed * n_channels * n_bins,
    "run_index_unique": len(set(r["run_index"].to_pylist())) == r.num_rows,
    "ensemble_runs": n,
    "df_hz": float(f[1] - f[0]),
    "f_max_hz": float(f[-1]),
    "n_bins": int(len(f)),
    "psd_finite_nonnegative": bool(((mean >= 0) & (mean < float("inf"))).all()),
}))
