"""Golden values of the von Karman autocovariances from scipy (scipy.special.kv), for
tests/it/turbulence.rs::scipy_val_von_karman_autocovariance_matches_scipy.

R_u = sigma^2 c zeta^(1/3) K_{1/3}(zeta); R_v,w = sigma^2 c zeta^(1/3) [K_{1/3} - (zeta/2) K_{2/3}],
zeta = V|tau|/(1.339 L), c = 2^(2/3)/Gamma(1/3) (MIL-HDBK-1797 App. A).
Run with the project's pinned Python:  python tests/data/scripts/make_von_karman_golden.py > tests/data/von_karman_golden.json
"""
import json

import numpy as np
import scipy
from scipy.special import gamma, kv

SIGMA, L, V = 1.3, 150.0, 45.0
taus = [1e-4, 1e-3, 0.01, 0.05, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0]
c = 2 ** (2 / 3) / gamma(1 / 3)
out = {"scipy": scipy.__version__, "sigma": SIGMA, "length_m": L, "v_mps": V, "tau_s": taus,
       "u": [], "w": []}
for t in taus:
    z = V * t / (1.339 * L)
    out["u"].append(SIGMA**2 * c * z ** (1 / 3) * kv(1 / 3, z))
    out["w"].append(SIGMA**2 * c * z ** (1 / 3) * (kv(1 / 3, z) - 0.5 * z * kv(2 / 3, z)))
print(json.dumps(out, indent=1))
