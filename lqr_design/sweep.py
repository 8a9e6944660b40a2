"""LQR at every leg length of the sweep: controllability, gains, closed-loop poles."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .errors import DesignError

# PBH rank test threshold: smallest singular value of [A − λI, B] relative to ‖[A B]‖.
_PBH_TOL = 1e-9


def controllability_margin(a: np.ndarray, b: np.ndarray) -> float:
    """min over eigenvalues λ of A of σ_min([A − λI, B]) / ‖[A B]‖ (0 = uncontrollable).

    The PBH test is used rather than rank(ctrb) because the states mix units (rad, m)
    and the controllability matrix's singular values span many decades."""
    n = a.shape[0]
    scale = np.linalg.norm(np.hstack([a, b]), 2)
    worst = np.inf
    for lam in np.linalg.eigvals(a):
        m = np.hstack([a - lam * np.eye(n), b])
        worst = min(worst, np.linalg.svd(m, compute_uv=False)[-1] / scale)
    return float(worst)


def check_controllable(a: np.ndarray, b: np.ndarray, l0_m: float) -> float:
    margin = controllability_margin(a, b)
    if margin < _PBH_TOL:
        raise DesignError(f"(A, B) is not controllable at L0 = {l0_m:.4f} m (PBH margin {margin:.2e})")
    return margin


@dataclass(frozen=True)
class Sweep:
    l0_m: np.ndarray  # (n,)
    a: np.ndarray  # (n, 6, 6)
    b: np.ndarray  # (n, 6, 2)
    k: np.ndarray  # (n, 2, 6) LQR gains, u = −K s
    open_poles: np.ndarray  # (n, 6) eigenvalues of A, rad/s
    closed_poles: np.ndarray  # (n, 6) eigenvalues of A − B K, rad/s
    ctrb_margin: np.ndarray  # (n,) PBH margin


def lqr_sweep(l0_m: np.ndarray, a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> Sweep:
    """Continuous-time LQR (see README: the 1 kHz loop is ~50x faster than the closed loop)."""
    n = len(l0_m)
    k = np.empty((n, 2, 6))
    cl = np.empty((n, 6), dtype=complex)
    margin = np.empty(n)
    for i in range(n):
        margin[i] = check_controllable(a[i], b[i], l0_m[i])
        ki, _, ei = control.lqr(a[i], b[i], q, r)
        k[i] = ki
        cl[i] = np.sort_complex(ei)
        if np.max(cl[i].real) >= 0.0:
            raise DesignError(f"LQR closed loop unstable at L0 = {l0_m[i]:.4f} m: poles {cl[i]}")
    ol = np.array([np.sort_complex(np.linalg.eigvals(ai)) for ai in a])
    return Sweep(l0_m=l0_m, a=a, b=b, k=k, open_poles=ol, closed_poles=cl, ctrb_margin=margin)
