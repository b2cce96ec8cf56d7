"""Fit of the rational shaping filter of the von Karman spectrum (docs/turbulence-von-karman.md).

Both MIL-F-8785C von Karman spectra need one irrational factor, (1 + tau)^(-5/6) with
tau = 1.339 L s / V (tau = j 1.339 Omega L on the imaginary axis):
  u:    H_u = sigma sqrt(2 L / V) G(tau),
  v, w: H_v = sigma sqrt(L / V) (1 + sqrt(8/3) tau) / (1 + tau) G(tau)
(unit white noise, R(t) = delta(t); |H(j omega)|^2 = pi Phi(omega), Phi one-sided).
G is fitted as prod(1 + tau/z_j) / prod(1 + tau/p_i), N real poles and N - 1 real zeros
(unit gain at tau = 0, the exact spectrum's), by weighted least squares on
ln|G(j tau)|^2 + (5/6) ln(1 + tau^2) over a log grid, the weights raised where the
error is largest (iteratively reweighted: an approximation of the minimax fit).
Initial guess: poles and zeros interlaced on a geometric staircase, the
recursive-distribution idea of Oustaloup et al. (IEEE Trans. Circuits Syst. I 47(1),
2000) for fractional-order operators.

Run with the project's pinned Python (numpy, scipy):  python scripts/fit_von_karman.py
It prints the constants of src/turbulence/von_karman.rs and the error in the band
Omega L = 0.01 ... 1000.
"""
import numpy as np
from scipy.optimize import least_squares

A = 1.339
ALPHA = 5.0 / 6.0
N = 5
TAU_LO, TAU_HI = 1e-3, 3 * A * 1000.0  # fit range, beyond the band on both sides
BAND = (A * 0.01, A * 1000.0)


def ln_g2(q, tau):
    p, z = np.exp(q[:N]), np.exp(q[N:])
    s = 1j * tau[:, None]
    g = np.prod(1 + s / z[None, :], axis=1) / np.prod(1 + s / p[None, :], axis=1)
    return np.log(np.abs(g) ** 2)


def main():
    tau = np.logspace(np.log10(TAU_LO), np.log10(TAU_HI), 3000)
    target = -ALPHA * np.log1p(tau**2)
    stair = np.logspace(0, np.log10(TAU_HI), 2 * N)
    q = np.concatenate([np.log(stair[0::2]), np.log(stair[1::2][: N - 1])])
    q = least_squares(lambda x: ln_g2(x, tau) - target, q).x
    for _ in range(40):
        e = ln_g2(q, tau) - target
        w = np.sqrt((np.abs(e) / np.abs(e).max()) ** 2 + 1e-3)
        q = least_squares(lambda x: w * (ln_g2(x, tau) - target), q, xtol=1e-15, ftol=1e-15).x
    band = (tau >= BAND[0]) & (tau <= BAND[1])
    e = ln_g2(q, tau) - target
    print("pub const FIT_POLES: [f64; %d] = [%s];" % (N, ", ".join(repr(float(v)) for v in np.sort(np.exp(q[:N])))))
    print("pub const FIT_ZEROS: [f64; %d] = [%s];" % (N - 1, ", ".join(repr(float(v)) for v in np.sort(np.exp(q[N:])))))
    print("max |ln ratio| of |G|^2 in Omega L 0.01..1000: %.5f" % np.abs(e[band]).max())


if __name__ == "__main__":
    main()
