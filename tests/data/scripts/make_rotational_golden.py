"""Golden values of the rotational gust spectra of MIL-F-8785C §3.7.3 (Table IV and
3.7.3.3), for tests/it/rotational.rs::scipy_val_rotational_spectra_match_mil_f_8785c.

Written from the standard's spatial forms (Omega in rad/m, one-sided over 0..inf),
independently of the Rust code:

  Phi_p(Om) = sigma_w^2 / L_w * 0.8 (pi L_w / (4 b))^(1/3) / (1 + (4 b Om / pi)^2)
  Phi_q(Om) = Om^2 / (1 + (4 b Om / pi)^2) * Phi_w(Om)
  Phi_r(Om) = Om^2 / (1 + (3 b Om / pi)^2) * Phi_v(Om)

with the Dryden Phi_w = Phi_v = sigma^2 L/pi (1 + 3 L^2 Om^2)/(1 + L^2 Om^2)^2 and the von
Karman Phi = sigma^2 L/pi (1 + 8/3 (1.339 L Om)^2)/(1 + (1.339 L Om)^2)^(11/6). The
temporal one-sided PSD per rad/s is Phi(omega/V)/V. The variances are the integrals over
0..inf by scipy.integrate.quad (split at the break frequencies, epsrel 1e-12).

Run with the project's pinned Python:
  python tests/data/scripts/make_rotational_golden.py > tests/data/rotational_golden.json
"""
import json
import math

import scipy
from scipy.integrate import quad

SIGMA_V, SIGMA_W, L_V, L_W, V, B = 1.1, 1.3, 200.0, 150.0, 45.0, 14.63
OMEGAS = [1e-3, 0.01, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0]


def dryden(sigma, L, om):
    return sigma**2 * L / math.pi * (1 + 3 * (L * om) ** 2) / (1 + (L * om) ** 2) ** 2


def von_karman(sigma, L, om):
    x = (1.339 * L * om) ** 2
    return sigma**2 * L / math.pi * (1 + 8.0 / 3.0 * x) / (1 + x) ** (11.0 / 6.0)


def spatial(rot, form, om):
    if rot == "p":
        return SIGMA_W**2 / L_W * 0.8 * (math.pi * L_W / (4 * B)) ** (1 / 3) / (1 + (4 * B * om / math.pi) ** 2)
    if rot == "q":
        return om**2 / (1 + (4 * B * om / math.pi) ** 2) * form(SIGMA_W, L_W, om)
    return om**2 / (1 + (3 * B * om / math.pi) ** 2) * form(SIGMA_V, L_V, om)


def temporal(rot, form, w):
    return spatial(rot, form, w / V) / V


def variance(rot, form):
    # In t = ln(omega), a decade at a time from 1e-9 to 1e12 rad/s (every corner
    # inside), f(e^t) e^t being smooth there; the head below 1e-9 is f(0)-flat, the
    # tail above 1e12 falls as omega^-2 (its integral f(W) W).
    f = lambda t: temporal(rot, form, math.exp(t)) * math.exp(t)
    lo, hi = 1e-9, 1e12
    edges = [math.log(lo) + k * math.log(10) for k in range(22)]
    total = sum(quad(f, a, b, epsrel=1e-13, epsabs=0, limit=200)[0] for a, b in zip(edges, edges[1:]))
    head = temporal(rot, form, lo) * lo
    tail = temporal(rot, form, hi) * hi
    return head + total + tail


out = {"scipy": scipy.__version__, "sigma_v": SIGMA_V, "sigma_w": SIGMA_W, "length_v_m": L_V,
       "length_w_m": L_W, "v_mps": V, "b_m": B, "omega_radps": OMEGAS}
for name, form in (("dryden", dryden), ("von_karman", von_karman)):
    out[name] = {rot: [temporal(rot, form, w) for w in OMEGAS] for rot in "pqr"}
    out[name]["variance"] = {rot: variance(rot, form) for rot in "pqr"}
# The closed form of sigma_p^2 (the integral of a Lorentzian): the quadrature's check.
closed_p = 0.1 * math.pi**2 * SIGMA_W**2 * (math.pi * L_W / (4 * B)) ** (1 / 3) / (B * L_W)
assert abs(out["dryden"]["variance"]["p"] / closed_p - 1) < 1e-10, out["dryden"]["variance"]["p"]
print(json.dumps(out, indent=1))
