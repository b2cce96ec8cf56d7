"""Generate tests/data/welch_golden.json: scipy.signal.welch on fixed samples.

Run with scipy 1.15.3 / numpy 2.2.6 (the versions recorded in the file):
    python tests/data/scripts/make_welch_golden.py > tests/data/welch_golden.json
"""
import json

import numpy as np
import scipy
from scipy import signal

rng = np.random.default_rng(20261213)
n = 3001
t = np.arange(n) / 50.0
x = np.sin(2 * np.pi * 1.3 * t) + 0.5 * np.cos(2 * np.pi * 7.1 * t + 0.3) + rng.standard_normal(n)
cases = []
for nperseg, noverlap in [(256, 128), (100, 30), (101, 50), (512, 0)]:
    f, p = signal.welch(x, fs=50.0, window="hann", nperseg=nperseg, noverlap=noverlap,
                        detrend=False, scaling="density", return_onesided=True, average="mean")
    cases.append({"nperseg": nperseg, "noverlap": noverlap, "f": f.tolist(), "psd": p.tolist()})
print(json.dumps({"scipy": scipy.__version__, "numpy": np.__version__, "fs": 50.0, "x": x.tolist(), "cases": cases}))
