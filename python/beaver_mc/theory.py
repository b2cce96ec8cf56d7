"""Dryden theory written independently of the Rust engine (numpy only): the
notebooks check the engine's spectra and filters against it."""

from __future__ import annotations

import numpy as np

__all__ = ["dryden_psd", "dryden_filter"]


def dryden_psd(axis: str, f_hz, sigma: float, length_m: float, v_mps: float):
    """One-sided Dryden PSD per Hz (MIL-F-8785C form, 8785C lengths).

    u: 4σ²τ / (1 + (2πfτ)²);  v, w: 2σ²τ (1 + 3(2πfτ)²) / (1 + (2πfτ)²)²,  τ = L/V.
    Each integrates to σ² over 0 … ∞.
    """
    f = np.asarray(f_hz, dtype=float)
    tau = length_m / v_mps
    x2 = (2 * np.pi * f * tau) ** 2
    if axis == "u":
        return 4 * sigma**2 * tau / (1 + x2)
    return 2 * sigma**2 * tau * (1 + 3 * x2) / (1 + x2) ** 2


def dryden_filter(axis: str, sigma: float, length_m: float, v_mps: float):
    """State-space (A, B, C, D) of the forming filter driven by unit white noise
    (R(τ) = δ(τ)); output the gust velocity. u: first order; v, w: second order."""
    a = v_mps / length_m
    if axis == "u":
        return (np.array([[-a]]), np.array([[1.0]]), np.array([[sigma * np.sqrt(2 * a)]]),
                np.zeros((1, 1)))
    s = np.sqrt(length_m / v_mps)
    b0 = sigma * s * a * a
    b1 = sigma * np.sqrt(3) * s * a
    return (np.array([[0.0, 1.0], [-a * a, -2 * a]]), np.array([[0.0], [1.0]]),
            np.array([[b0, b1]]), np.zeros((1, 1)))
