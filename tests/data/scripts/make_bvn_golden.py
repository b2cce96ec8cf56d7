#!/usr/bin/env python3
"""Golden values of the standard bivariate normal CDF for tests/data/bvn_golden.json.

Oracle: Owen's formula (D.B. Owen, Ann. Math. Statist. 27 (1956) 1075-1090; Owen 1980,
eq. 10,010.1) with scipy.special.owens_t (Patefield & Tandy 2000, double precision):
    Phi2(h, k; rho) = Phi(h)/2 + Phi(k)/2 - T(h, a_h) - T(k, a_k) - beta,
    a_h = (k - rho h)/(h sqrt(1 - rho^2)), a_k = (h - rho k)/(k sqrt(1 - rho^2)),
    beta = 0 when hk > 0 or (hk = 0 and h + k >= 0), else 1/2;
for h = 0 (k != 0) the term T(0, +-inf) = +-1/4 is used, and h = k = 0 is Sheppard's
Phi2(0, 0; rho) = 1/4 + asin(rho)/(2 pi). An independent algorithm
(Owen's T), not Genz's. Also the up-crossing probability per sample of the sampled
process at level a, Phi(a) - Phi2(a, a; rho) = 2 T(a, sqrt((1 - rho)/(1 + rho))).
Also records scipy.stats.multivariate_normal.cdf's largest difference from Owen's form.

Usage: python3 tests/data/scripts/make_bvn_golden.py > tests/data/bvn_golden.json
"""
import json
import math

import numpy as np
import scipy
from scipy.special import ndtr, owens_t
from scipy.stats import multivariate_normal


def phi2(h, k, rho):
    if h == 0.0 and k == 0.0:
        return 0.25 + math.asin(rho) / (2.0 * math.pi)
    s = math.sqrt(1.0 - rho * rho)
    def term(x, y):
        # T(x, (y - rho x)/(x s)); for x = 0: T(0, sign(y - rho x)*inf) = sign/4.
        if x == 0.0:
            num = y - rho * x
            if num == 0.0:
                return 0.0
            return 0.25 if num > 0 else -0.25
        return owens_t(x, (y - rho * x) / (x * s))
    hk = h * k
    beta = 0.0 if (hk > 0 or (hk == 0 and h + k >= 0)) else 0.5
    return 0.5 * ndtr(h) + 0.5 * ndtr(k) - term(h, k) - term(k, h) - beta


def main():
    hs = [-3.0, -1.5, -0.5, 0.0, 0.7, 2.0, 3.5]
    rhos = [-0.99, -0.9, -0.5, 0.0, 0.3, 0.8, 0.925, 0.95, 0.99, 0.999]
    cdf = []
    worst_scipy = 0.0
    for h in hs:
        for k in hs:
            for rho in rhos:
                v = float(phi2(h, k, rho))
                cdf.append([h, k, rho, v])
                m = multivariate_normal(mean=[0, 0], cov=[[1, rho], [rho, 1]])
                worst_scipy = max(worst_scipy, abs(float(m.cdf([h, k])) - v))
    up = []
    for a in [-4.0, -2.5, -1.0, 0.0, 0.5, 1.5, 3.0, 4.0]:
        for rho in [-0.5, 0.0, 0.3, 0.7, 0.9, 0.95, 0.994, 0.9999]:
            up.append([a, rho, float(2.0 * owens_t(a, math.sqrt((1 - rho) / (1 + rho))))])
    print(json.dumps({
        "source": "Owen's formula with scipy.special.owens_t, scipy " + scipy.__version__
                  + ", numpy " + np.__version__,
        "scipy_multivariate_normal_max_abs_difference": worst_scipy,
        "cdf": cdf,
        "up_crossings_per_sample": up,
    }, indent=1))


if __name__ == "__main__":
    main()
