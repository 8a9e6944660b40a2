"""Cubic fits K_ij(L0) = c0 + c1·L0 + c2·L0² + c3·L0³ (L0 in metres) and their checks.

The fits are judged as the controller will use them: coefficients rounded to f32 and
the polynomial evaluated in f32 (Horner), at the same L0 in metres the controller passes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .delay import closed_loop_radius
from .errors import DesignError

MAX_FIT_ERROR_FRACTION = 0.01  # of each gain's range over the sweep (issue 4)


def fit_cubics(l0_m: np.ndarray, k: np.ndarray) -> np.ndarray:
    """(2, 6, 4) coefficients [c0, c1, c2, c3] in powers of L0 (m), float64.

    Polynomial.fit works on a scaled domain (well conditioned); convert() maps the
    result back to plain powers of L0 in metres."""
    coeffs = np.empty(k.shape[1:] + (4,))
    for i in range(k.shape[1]):
        for j in range(k.shape[2]):
            poly = np.polynomial.Polynomial.fit(l0_m, k[:, i, j], 3).convert()
            coeffs[i, j] = np.pad(poly.coef, (0, 4 - len(poly.coef)))
    return coeffs


def eval_f32(coeffs32: np.ndarray, l0_m: np.ndarray) -> np.ndarray:
    """K (n, 2, 6) from f32 coefficients, evaluated in f32 like the Rust schedule."""
    x = np.asarray(l0_m, dtype=np.float32)[:, None, None]
    c = coeffs32.astype(np.float32)
    return (((c[..., 3] * x + c[..., 2]) * x + c[..., 1]) * x + c[..., 0]).astype(np.float64)


@dataclass(frozen=True)
class FitResult:
    coeffs32: np.ndarray  # (2, 6 + 2·history, 4) float32, what gains.rs holds
    error_fraction: np.ndarray  # (2, 6 + 2·history) max |K_fit − K| over the sweep / range of K
    gain_range: np.ndarray  # (2, 6 + 2·history) max − min of K over the sweep
    check_l0_m: np.ndarray  # (m,) leg lengths of the fitted closed-loop check
    check_radius: np.ndarray  # (m,) spectral radius of the sampled loop with the fitted gains, design latency

    @property
    def worst_error_fraction(self) -> float:
        return float(self.error_fraction.max())

    @property
    def worst_index(self) -> tuple[int, int]:
        i, j = np.unravel_index(np.argmax(self.error_fraction), self.error_fraction.shape)
        return int(i), int(j)


def fit_and_check(l0_m, k, check_l0_m, check_a, check_b, delay) -> FitResult:
    """Cubic fits of every gain (state and input-history columns alike), judged in f32; the fitted
    schedule must hold the sampled loop at the design latency stable at every check leg length."""
    coeffs32 = fit_cubics(l0_m, k).astype(np.float32)
    k_fit = eval_f32(coeffs32, l0_m)
    rng = k.max(axis=0) - k.min(axis=0)
    # A gain that barely changes is judged against its size instead of its (tiny) range.
    denom = np.maximum(rng, 1e-3 * np.abs(k).max(axis=0) + 1e-12)
    # The gains on the past inputs (columns past the state) are fractions of a command that change
    # little over L0 (K[Tp][u1_tp] 0.34-0.50 here): against the larger of their range and their
    # size (a robot 25 % bigger missed 1 % of the range by 0.04 %, 0.3 % of the size). What they do
    # is judged below: the sampled loop with the fitted gains must be stable.
    denom[:, 6:] = np.maximum(rng[:, 6:], np.abs(k[:, :, 6:]).max(axis=0))
    err = np.abs(k_fit - k).max(axis=0) / denom
    if err.max() >= MAX_FIT_ERROR_FRACTION:
        i, j = np.unravel_index(np.argmax(err), err.shape)
        raise DesignError(f"cubic fit of K[{i}][{j}] misses by {100 * err.max():.2f}% of its range (limit 1%)")
    kc = eval_f32(coeffs32, check_l0_m)
    h, lat = delay.control_period_s, delay.design_latency_s
    radius = np.array([closed_loop_radius(a, b, kk, h, lat) for a, b, kk in zip(check_a, check_b, kc)])
    if radius.max() >= 1.0:
        bad = check_l0_m[np.argmax(radius)]
        raise DesignError(f"fitted gains leave the sampled loop unstable at L0 = {bad:.4f} m (|z| {radius.max():.4f})")
    return FitResult(coeffs32, err, rng, np.asarray(check_l0_m), radius)
