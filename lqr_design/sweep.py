"""LQR at every leg length of the sweep: controllability, gains, closed-loop poles.

The gains are those of the loop as it runs (delay.py): the plant sampled at the control period with
the design latency, its state augmented with the past inputs, `control.dlqr` on that."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .config import DelayConfig
from .delay import augment, discretize
from .errors import DesignError

#: Past inputs (periods) the core's law can hold (rust/core/src/schedule.rs HISTORY).
MAX_HISTORY = 2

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
    a: np.ndarray  # (n, 6, 6) continuous model
    b: np.ndarray  # (n, 6, 2)
    k: np.ndarray  # (n, 2, 6 + 2·history) dlqr gains, u_k = −K [x_k; u_{k−1}; …; u_{k−history}]
    history: int  # past inputs in the law (periods)
    open_poles: np.ndarray  # (n, 6) eigenvalues of A, rad/s
    closed_poles: np.ndarray  # (n, 6 + 2·history) closed-loop eigenvalues as ln(z)/h, rad/s
    closed_radius: np.ndarray  # (n,) spectral radius of the sampled closed loop
    ctrb_margin: np.ndarray  # (n,) PBH margin of the continuous model


def as_rates(z: np.ndarray, period_s: float) -> np.ndarray:
    """Discrete poles as s = ln(z)/h (rad/s); a pole at the origin (a pure delay) as a very fast one."""
    z = np.asarray(z, dtype=complex)
    z = np.where(np.abs(z) < 1e-12, 1e-12, z)
    return np.log(z) / period_s


def delayed_lqr(a, b, q, r, delay: DelayConfig) -> tuple[np.ndarray, int, np.ndarray]:
    """(K, history, closed-loop z) of the sampled, delayed plant: dlqr with the state weight on x only
    (the past inputs are the controller's own memory) and Q, R times the period (the discrete cost
    approximates the continuous integral)."""
    h = delay.control_period_s
    plant = discretize(a, b, h, delay.design_latency_s)
    hist = plant.history
    if hist > MAX_HISTORY:
        raise DesignError(
            f"design latency {delay.design_latency_s.max() * 1e3:.2f} ms needs {hist} past inputs at "
            f"{h * 1e3:g} ms periods; the core holds at most {MAX_HISTORY}"
        )
    aa, ba = augment(plant, hist)
    qa = np.zeros(aa.shape)
    qa[:6, :6] = q * h
    k, _, z = control.dlqr(aa, ba, qa, r * h)
    return np.asarray(k), hist, np.asarray(z)


def lqr_sweep(l0_m: np.ndarray, a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray, delay: DelayConfig) -> Sweep:
    """Delay-aware discrete LQR at every leg length."""
    n = len(l0_m)
    ks, zs = [], []
    margin = np.empty(n)
    hist = 0
    for i in range(n):
        margin[i] = check_controllable(a[i], b[i], l0_m[i])
        ki, hist, zi = delayed_lqr(a[i], b[i], q, r, delay)
        if np.abs(zi).max() >= 1.0:
            raise DesignError(f"LQR closed loop unstable at L0 = {l0_m[i]:.4f} m: |z| {np.abs(zi).max():.4f}")
        ks.append(ki)
        zs.append(np.sort_complex(as_rates(zi, delay.control_period_s)))
    ol = np.array([np.sort_complex(np.linalg.eigvals(ai)) for ai in a])
    cl = np.array(zs)
    radius = np.exp(cl.real.max(axis=1) * delay.control_period_s)
    return Sweep(l0_m=l0_m, a=a, b=b, k=np.array(ks), history=hist, open_poles=ol, closed_poles=cl,
                 closed_radius=radius, ctrb_margin=margin)  # fmt: skip


def continuous_gains(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(n, 2, 6): the design of before — continuous `control.lqr`, no sampling, no delay — for
    comparison (report, tests): it goes unstable with a few periods of latency."""
    return np.array([control.lqr(ai, bi, q, r)[0] for ai, bi in zip(a, b)])
