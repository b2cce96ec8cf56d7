"""Write the analysis notebooks (no outputs) from the cell sources below.

Usage: python make_notebooks.py   (from analysis/; needs nbformat)
The notebooks are committed; edit them here and regenerate, or edit them in Jupyter.
"""

import nbformat as nbf

SETUP = """\
import json, os, subprocess, sys
from pathlib import Path
import numpy as np
import polars as pl
import matplotlib.pyplot as plt
import beaver_mc as bm
from beaver_mc import io as bio, theory, plot as bplot
DATA = bio.dataset_dir()  # $BEAVER_MC_DATASET, default ../out/quick
m = bio.manifest(DATA)
runs = bio.runs_pl(DATA)
print(m["spec_resolved"]["campaign"]["name"], "-", runs.height, "runs,",
      runs.filter(pl.col("status") == "completed").height, "completed")"""

NB1 = [
    ("md", """\
# 01 — Gust PSD against Dryden theory

The dataset of `campaigns/quick.toml` (or `$BEAVER_MC_DATASET`), analysed by
`beaver-mc analyze` / `report` (`run ... --report` does both). For each cell with
band-limited noise, `stats/ensemble_psd.parquet` holds the ensemble-mean Welch PSD, the
expected Welch estimate of the sampled Dryden process (window leakage and aliasing
included), its per-bin 99 % χ² band and the continuous spectrum Φ(f).
This notebook checks the continuous theory against an independent formula, shows what
separates the expected estimate from Φ(f), and plots the Monte-Carlo result."""),
    ("code", SETUP),
    ("md", "## Verdicts (docs/design/turbulence.md §3.1): value of each statistic per cell and gust channel"),
    ("code", """\
v = bio.verdicts_pl(DATA)
gust = v.filter(pl.col("kind") == "gust")
table = gust.pivot(on="statistic", index=["cell_index", "channel"], values="value").sort(["cell_index", "channel"])
print(gust.filter(pl.col("statistic") == "overall").group_by("verdict").len())
table"""),
    ("md", """\
## The continuous theory, independently
`psd_continuous` (written by the Rust code) against the closed-form MIL-F-8785C spectra
of `beaver_mc.theory.dryden_psd`, at every bin of every constant-coefficient cell (per-step
cells at a fixed step at their intensity: Φ·h for `per-step`, Φ for `per-step-scaled`)."""),
    ("code", """\
s = bio.stats_psd_pl(DATA)
cellpar = runs.group_by("cell_index").first().sort("cell_index")
worst, n = 0.0, 0
for row in cellpar.filter(pl.col("filter") == "constant").iter_rows(named=True):
    for a in "uvw":
        d = s.filter((pl.col("cell_index") == row["cell_index"]) & (pl.col("channel") == f"{a}g_mps"))
        if d.height == 0:
            continue
        f = d["frequency_hz"].to_numpy()
        k = row["step_s"] if row["noise"] == "per-step" else 1.0
        th = k * theory.dryden_psd(a, f, row[f"sigma_{a}_mps"], row[f"length_{a}_m"], row["speed_mps"])
        worst = max(worst, float(np.max(np.abs(d["psd_continuous"].to_numpy() / th - 1))))
        n += 1
print(f"{n} cell x channel spectra, worst relative difference {worst:.2e}")
assert n > 0 and worst < 1e-10"""),
    ("md", """\
## Expected Welch estimate vs Φ(f)
A Welch average is not Φ(f): at low frequency the Hann window leaks power from the
steep part of the spectrum, near Nyquist aliasing adds power and the zero-order hold
of the noise (sinc²) removes some. The verdicts compare with the expected estimate, so
neither effect is mistaken for an error of the generator."""),
    ("code", """\
fig, ax = plt.subplots(figsize=(7, 3.5))
for a in "uvw":
    d = s.filter((pl.col("cell_index") == 0) & (pl.col("channel") == f"{a}g_mps")).sort("frequency_hz")[1:-1]
    ax.semilogx(d["frequency_hz"], d["psd_expected"] / d["psd_continuous"], label=f"{a}g")
ax.axhline(1, color="k", lw=0.5)
ax.set_xlabel("f [Hz]"); ax.set_ylabel("expected Welch / Φ(f)"); ax.legend(); ax.set_title("cell 0")
mid = d.filter((pl.col("frequency_hz") > 1) & (pl.col("frequency_hz") < 5))
r = (mid["psd_expected"] / mid["psd_continuous"]).to_numpy()
print(f"1-5 Hz: expected/continuous between {r.min():.4f} and {r.max():.4f}")
assert np.all(np.abs(r - 1) < 0.05)"""),
    ("md", "## Monte-Carlo PSD with its band, cell 0"),
    ("code", """\
fig, axs = plt.subplots(1, 3, figsize=(14, 3.8))
for ax, a in zip(axs, "uvw"):
    d = s.filter((pl.col("cell_index") == 0) & (pl.col("channel") == f"{a}g_mps"))
    bplot.plot_psd_vs_theory(ax, d, f"{a}g_mps, cell 0")
axs[0].legend(fontsize=8)
fig.tight_layout()"""),
    ("md", """\
## The loaders agree
The ensemble mean from the per-run PSDs in `psd/` (pyarrow loader) equals the
`psd_mean` written by `analyze`."""),
    ("code", """\
f, mean, n_runs = bio.ensemble_psd(DATA, "ug_mps", 0)
d = s.filter((pl.col("cell_index") == 0) & (pl.col("channel") == "ug_mps")).sort("frequency_hz")
rel = np.max(np.abs(d["psd_mean"].to_numpy() / mean - 1))
print(n_runs, "runs; max relative difference", rel)
assert rel < 1e-12"""),
    ("md", """\
## Variance ratio per cell (mean square / σ², ± SE between runs)
Held noise gives σ²; per-step noise does not (see notebook 02)."""),
    ("code", """\
done = runs.filter(pl.col("status") == "completed")
ms = done.with_columns([((pl.col(f"{a}g_mps_var") + pl.col(f"{a}g_mps_mean") ** 2) / pl.col(f"sigma_{a}_mps") ** 2).alias(f"ms_{a}") for a in "uvw"])
summary = ms.group_by(["cell_index", "integrator", "noise", "step_s"]).agg(
    [pl.len().alias("n")] + [pl.col(f"ms_{a}").mean().alias(f"{a}") for a in "uvw"]
    + [(pl.col(f"ms_{a}").std() / pl.len().sqrt()).alias(f"{a}_se") for a in "uvw"]).sort("cell_index")
summary"""),
]

NB2 = [
    ("md", """\
# 02 — Per-step noise against held noise: what sets the gust intensity

The historical OLOOP2 set-up drew a new N(0, 1) noise sample at every integration step
(Simulink's random-number block under a variable-step solver), with a minimum step
size, and Simulink's transfer-function blocks started the filters at zero. Continuous white noise has no variance to draw from; a sample held for h has the
intensity of white noise of spectral density 1·h. The gust variance therefore follows
the step — fixed (rk4), or whatever caps the adaptive step (min_step, the output grid,
the tolerance). Held noise (a sample every noise_dt of variance 1/noise_dt, every hold
boundary a solver stop) gives σ² whatever the integrator.

`campaigns/quick.toml` has rk4 per-step cells at h = 0.005, 0.01, 0.02 s and an rk45
per-step cell, next to held-noise cells. Below, the measured mean square is compared
with the exact prediction for a zero-order-held input, computed here independently
(scipy's matrix exponential), including the start-up transient of each cell's filter
start (zero for the per-step cells, stationary for the held ones)."""),
    ("code", SETUP),
    ("code", """\
from scipy.linalg import expm
done = runs.filter(pl.col("status") == "completed")
ms = done.with_columns([((pl.col(f"{a}g_mps_var") + pl.col(f"{a}g_mps_mean") ** 2) / pl.col(f"sigma_{a}_mps") ** 2).alias(f"ms_{a}") for a in "uvw"])
# The step each run actually took (fixed step, or the adaptive step's range).
summary = ms.group_by(["cell_index", "integrator", "noise", "step_s", "min_step_s"]).agg(
    [pl.len().alias("n"), pl.col("h_min_s").min().alias("h_min"), pl.col("h_max_s").max().alias("h_max")]
    + [pl.col(f"ms_{a}").mean().alias(a) for a in "uvw"]
    + [(pl.col(f"ms_{a}").std() / pl.len().sqrt()).alias(f"{a}_se") for a in "uvw"]).sort("cell_index")
summary"""),
    ("code", """\
camp = m["spec_resolved"]["campaign"]
T, fs = camp["duration"], camp["output_rate"]

def predicted_mean_square(axis, h, var_n, sigma, L, V, T, fs, stationary_start=True):
    \"\"\"E[mean of g² over the output samples] / σ² for the forming filter driven by noise
    held over h with variance var_n, started from the continuous stationary state (or
    from zero).\"\"\"
    A, B, C, _ = theory.dryden_filter(axis, sigma, L, V)
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1)); M[:n, :n] = A * h; M[:n, n:] = B * h
    E = expm(M); Phi, Gam = E[:n, :n], E[:n, n:]
    # Continuous stationary covariance: A P + P Aᵀ + B Bᵀ = 0.
    from scipy.linalg import solve_continuous_lyapunov
    P = solve_continuous_lyapunov(A, -B @ B.T) if stationary_start else np.zeros((n, n))
    per_out = int(round(1 / (fs * h)))
    acc, k = 0.0, 0
    for i in range(int(round(T * fs)) + 1):
        acc += (C @ P @ C.T).item(); k += 1
        for _ in range(per_out):
            P = Phi @ P @ Phi.T + var_n * (Gam @ Gam.T)
    return acc / k / sigma**2

row0 = runs.row(0, named=True)
V = row0["speed_mps"]
rows = []
for r in summary.iter_rows(named=True):
    if r["integrator"] == "rk4" or (r["h_min"] is not None and abs(r["h_max"] - r["h_min"]) < 1e-9):
        h = r["h_min"]  # the step actually taken (fixed)
    else:
        continue
    cell = runs.filter(pl.col("cell_index") == r["cell_index"]).row(0, named=True)
    stationary = cell["start"] == "stationary"
    for a in "uvw":
        L = row0[f"length_{a}_m"]; sig = row0[f"sigma_{a}_mps"]
        if r["noise"] == "held":
            dt = cell["noise_dt_s"]
            pred = predicted_mean_square(a, dt, 1 / dt, sig, L, V, T, fs, stationary)
        else:
            pred = predicted_mean_square(a, h, 1.0, sig, L, V, T, fs, stationary)
        z = (r[a] - pred) / r[f"{a}_se"]
        rows.append(dict(cell=r["cell_index"], noise=r["noise"], start=cell["start"], integrator=r["integrator"], h_s=h, axis=a,
                         measured=r[a], se=r[f"{a}_se"], predicted=pred, z=z))
cmp = pl.DataFrame(rows)
print(cmp)
# Family of comparisons: Bonferroni z for α = 1 % over all of them.
from scipy.stats import norm
zlim = norm.ppf(1 - 0.005 / cmp.height)
print(f"|z| limit {zlim:.2f}; worst |z| {cmp['z'].abs().max():.2f}")
assert cmp.height > 0 and cmp["z"].abs().max() < zlim"""),
    ("md", """\
## The law
For per-step noise the stationary variance is ≈ σ²·h/(1 s) for h ≪ L/V (exactly the
ZOH result above); over a run of T seconds started at zero the mean square is lower by
≈ τ/(2T) of that (u, τ = L/V), the build-up of the filter. In adaptive runs the time-weighted
step Σh²/Σh replaces h (docs/results.md, `campaigns/min-step.toml`)."""),
    ("code", """\
hs = 1 / fs / np.arange(20, 0, -1)  # steps that divide the output interval
fig, axs = plt.subplots(1, 3, figsize=(14, 3.8), sharey=True)
for ax, a in zip(axs, "uvw"):
    L = row0[f"length_{a}_m"]; sig = row0[f"sigma_{a}_mps"]
    ax.loglog(hs, [predicted_mean_square(a, h, 1.0, sig, L, V, T, fs, False) for h in hs], "k-", lw=1,
              label=f"per-step from zero, predicted ({T:g} s runs)")
    ax.loglog(hs, hs, "k:", lw=1, label="per-step, stationary (= h / 1 s)")
    ax.axhline(1, color="tab:green", label="held noise: σ²")
    d = cmp.filter(pl.col("axis") == a)
    for noise, mk in [("per-step", "o"), ("held", "s")]:
        e = d.filter(pl.col("noise") == noise)
        ax.errorbar(e["h_s"], e["measured"], yerr=3.26 * e["se"], fmt=mk, label=f"{noise}, measured ± 3.26 SE")
    ax.set_xlabel("step h [s]"); ax.set_title(f"{a}g: mean square / σ²")
axs[0].legend(fontsize=7)
fig.tight_layout()"""),
]

NB3 = [
    ("md", """\
# 03 — Aircraft response against the linear model

`beaver-mc analyze` predicts the response PSD of V, α, β, p, q, r, θ, φ and nz from the
linearised Beaver (ACLIN's job) reduced to the 8 states [V α β p q r θ φ] (the +2.4e-4
1/s density mode of the full model is dropped with H), driven through the model's wind
input columns by the Dryden filters: |G(jω)|²·Φ for the stationary response, and the
expected Welch estimate of the actual runs (held noise, the aircraft starting at trim,
the same segments). Here the continuous prediction is recomputed independently from
`beaver-mc linearize --json`, and the Monte-Carlo PSD is plotted against both."""),
    ("code", SETUP),
    ("code", """\
BIN = os.environ.get("BEAVER_MC_BIN", str(Path("..") / "target" / "release" / "beaver-mc"))
row0 = runs.row(0, named=True)
out = subprocess.run([BIN, "linearize", "--speed", str(row0["speed_mps"]), "--altitude", str(row0["altitude_m"]),
                      "--json"], capture_output=True, text=True, check=True).stdout
lin = json.loads(out)
A, B, C = np.array(lin["A"]), np.array(lin["B"]), np.array(lin["C"])
xn, un, yn = lin["x_names"], lin["u_names"], lin["y_names"]
RESP = ["V_mps", "alpha_rad", "beta_rad", "p_radps", "q_radps", "r_radps", "theta_rad", "phi_rad"]
keep = [xn.index(k) for k in RESP]
print("states kept:", [xn[i] for i in keep]); print("inputs:", un)
A8 = A[np.ix_(keep, keep)]
print("8-state eigenvalues:", np.round(np.linalg.eigvals(A8), 4))
assert np.all(np.linalg.eigvals(A8).real < 0)"""),
    ("code", """\
iw = [un.index(n) for n in ["uw_mps", "vw_mps", "ww_mps"]]
iwd = [un.index(n) for n in ["uwdot_mps2", "vwdot_mps2", "wwdot_mps2"]]
V = row0["speed_mps"]
# Filters: u first order, v and w second order (beaver_mc.theory.dryden_filter).
blocks = [theory.dryden_filter(a, row0[f"sigma_{a}_mps"], row0[f"length_{a}_m"], V) for a in "uvw"]
nf = sum(b[0].shape[0] for b in blocks)
F = np.zeros((8 + nf, 8 + nf)); G = np.zeros((8 + nf, 3))
F[:8, :8] = A8
k = 8
for ax, (Af, Bf, Cf, _) in enumerate(blocks):
    n = Af.shape[0]
    F[k:k + n, k:k + n] = Af; G[k:k + n, ax:ax + 1] = Bf
    g_row = np.zeros(8 + nf); g_row[k:k + n] = Cf[0]                 # gust   g = Cf x
    gd_row = np.zeros(8 + nf); gd_row[k:k + n] = (Cf @ Af)[0]        # rate   ġ = Cf Af x + Cf Bf n
    bw = B[np.ix_(keep, [iw[ax]])][:, 0]; bwd = B[np.ix_(keep, [iwd[ax]])][:, 0]
    F[:8, :] += np.outer(bw, g_row) + np.outer(bwd, gd_row)
    G[:8, ax] += bwd * (Cf @ Bf).item()
    k += n
H = {ch: np.eye(8 + nf)[i] for i, ch in enumerate(RESP)}
H["nz_g"] = np.concatenate([C[yn.index("nz_g"), keep], np.zeros(nf)])

def response_psd(ch, f):
    out = []
    for fi in f:
        X = np.linalg.solve(2j * np.pi * fi * np.eye(8 + nf) - F, G)
        out.append(2 * np.sum(np.abs(H[ch] @ X) ** 2))
    return np.array(out)

s = bio.stats_psd_pl(DATA).filter(pl.col("kind") == "response")
worst = 0.0
for ch in H:
    d = s.filter((pl.col("cell_index") == 0) & (pl.col("channel") == ch)).sort("frequency_hz")
    f = d["frequency_hz"].to_numpy()[1:]
    ours = response_psd(ch, f)
    worst = max(worst, float(np.max(np.abs(d["psd_continuous"].to_numpy()[1:] / ours - 1))))
print(f"|G|²Φ: Rust vs numpy, worst relative difference {worst:.2e}")
assert worst < 1e-6"""),
    ("md", "## Monte-Carlo response PSD against the linear prediction, cell 0"),
    ("code", """\
chs = list(H)
fig, axs = plt.subplots(3, 3, figsize=(14, 10))
for ax, ch in zip(axs.flat, chs):
    d = s.filter((pl.col("cell_index") == 0) & (pl.col("channel") == ch))
    bplot.plot_psd_vs_theory(ax, d, ch)
axs[0, 0].legend(fontsize=7)
fig.tight_layout()
v = bio.verdicts_pl(DATA).filter(pl.col("kind") == "response")
v.pivot(on="statistic", index=["cell_index", "channel"], values="value").sort(["cell_index", "channel"])"""),
    ("md", """\
## Time histories
The decimated time series of the first run of the two held-noise cells (rk4 and
rk45 on common random numbers): the same turbulence, the same response."""),
    ("code", """\
ts = bio.timeseries_pl(DATA)
first = runs.filter(pl.col("replicate") == 0).select(["run_index", "cell_index", "integrator", "noise"])
held = first.filter(pl.col("noise") == "held")
chans = [c for c in ["V_mps", "alpha_rad", "theta_rad", "nz_g", "wg_mps"] if c in ts.columns]
fig, axs = plt.subplots(len(chans), 1, figsize=(10, 2 * len(chans)), sharex=True)
for r in held.iter_rows(named=True):
    d = ts.filter(pl.col("run_index") == r["run_index"])
    for ax, ch in zip(axs, chans):
        ax.plot(d["time_s"], d[ch], lw=1, label=f"cell {r['cell_index']} {r['integrator']}")
        ax.set_ylabel(ch)
axs[-1].set_xlabel("t [s]"); axs[0].legend(fontsize=8)
fig.tight_layout()"""),
]

NB4 = [
    ("md", """\
# 04 — A campaign from Python

`beaver_mc.run` runs a campaign given as a dict (or a TOML file or text) into a dataset
folder, with the GIL released and a progress bar; `Dataset.analyze()` judges it against
theory, and its verdict tables are Arrow tables that polars reads without a copy. This
is the same engine, the same dataset and the same verdicts as `beaver-mc run` and
`beaver-mc analyze` (docs/python.md)."""),
    ("code", """\
import tempfile
from pathlib import Path
import polars as pl
import matplotlib.pyplot as plt
import beaver_mc as bm
from beaver_mc import plot as bplot

campaign = {
    "campaign": {"name": "notebook", "replicates": 12, "duration": 30.0, "block_size": 4,
                 "psd": {"nperseg": 256, "channels": ["ug_mps", "vg_mps", "wg_mps", "q_radps"]}},
    "integrator": {"step": 0.01, "rtol": 1e-7, "atol": 1e-7},
    "cells": [{"integrator": {"method": ["rk4", "rk45"]}}],   # a grid of two cells
}
out = Path(tempfile.mkdtemp()) / "notebook"
ds = bm.run(campaign, out)
print(ds, ds.summary["runs_by_status"])"""),
    ("code", """\
an = ds.analyze()
v = pl.DataFrame(an.verdicts)
print("passed:", an.passed)
v.filter(pl.col("kind") == "gust").pivot(on="statistic", index=["cell_index", "channel"], values="value")"""),
    ("code", """\
fig, axs = plt.subplots(1, 2, figsize=(11, 3.5))
bplot.plot_verdicts(axs[0], v.filter(pl.col("kind") == "gust"), "log_bias")
bplot.plot_verdicts(axs[1], v.filter(pl.col("kind") == "gust"), "variance_ratio")
fig.tight_layout()
assert an.passed, "the gust verdicts of a plain Dryden campaign pass"
# The streams read the committed parts: one row per run.
assert pl.DataFrame(ds.runs).height == 24"""),
]


def write(path, cells):
    nb = nbf.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbf.v4.new_markdown_cell(s) if k == "md" else nbf.v4.new_code_cell(s) for k, s in cells]
    nbf.write(nb, path)


if __name__ == "__main__":
    write("01_psd_vs_theory.ipynb", NB1)
    write("02_min_step_study.ipynb", NB2)
    write("03_response_vs_linear.ipynb", NB3)
    write("04_campaign_from_python.ipynb", NB4)
