"""The 28 pinned densities of `density_table_against_forty_digits` (src/model/atmosphere.rs).

FDC's ISA troposphere with the local gravity in the pressure exponent
(docs/design/model.md §3), in 40 significant digits with mpmath, from the decimal
constants of src/model/atmosphere.rs:

    t = T0 − λ H,  g = g0 (R_E / (R_E + H))²,  ρ = P0 / (R T0) · (t / T0)^(g / (λR) − 1)

with λR written as FDC writes it, 1.86584. Each value is rounded to the nearest double
and printed as Rust's shortest round-trip form (Python's repr is the same).

    python3 -m venv /tmp/mp && /tmp/mp/bin/pip install mpmath==1.3.0
    /tmp/mp/bin/python tests/data/scripts/make_density_forty_digits.py

The altitudes are given as the doubles the test uses (decimal literals), converted to
mpf exactly.
"""

import mpmath

mpmath.mp.dps = 40

R_AIR = mpmath.mpf("287.053")
G0 = mpmath.mpf("9.80665")
R_EARTH = mpmath.mpf("6371020")
LAPSE = mpmath.mpf("0.0065")
T0 = mpmath.mpf("288.15")
P0 = mpmath.mpf("101325")
LAMBDA_R = mpmath.mpf("1.86584")

ALTITUDES = [
    -2000.0, -1111.25, -64.0, 0.0, 0.5, 37.0, 127.999, 300.0, 609.6, 640.0, 704.0,
    1000.0, 1828.8, 2000.0, 2432.75, 3000.0, 3333.3, 4000.0, 4500.0, 5003.0, 6400.0,
    7777.7, 8000.0, 9100.5, 10000.0, 11000.0, 12000.0, 12200.0,
]


def density(h_double):
    h = mpmath.mpf(h_double)  # the double's exact value
    t = T0 - h * LAPSE
    k = R_EARTH / (R_EARTH + h)
    g = G0 * k * k
    return P0 / (R_AIR * T0) * (t / T0) ** (g / LAMBDA_R - 1)


if __name__ == "__main__":
    print(f"// mpmath {mpmath.__version__}, {mpmath.mp.dps} digits")
    for h in ALTITUDES:
        print(f"({h!r}, {float(density(h))!r}),")
