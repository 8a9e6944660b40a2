"""The loop as it runs: the linearized plant sampled at the control period with the command latency.

A command computed at tick k (from the sensors read at t_k = k·h) acts from t_k + τ on, held until the
next one acts (zero-order hold). With τ = d·h + f (d whole periods, 0 ≤ f < h) the input over the period
[t_k, t_k + h) is u_{k−d−1} for the first f seconds and u_{k−d} after (Åström & Wittenmark, Computer-
Controlled Systems, §2.3):

    x_{k+1} = Φ x_k + Γ0 u_{k−d} + Γ1 u_{k−d−1},   Φ = e^{Ah},  Γ0 = ∫_0^{h−f} e^{As} ds B,
                                                     Γ1 = e^{A(h−f)} ∫_0^f e^{As} ds B.

Each input has its own τ (the wheel's and the hips' CAN frames end at different times). The state is
augmented with the past inputs u_{k−1} … u_{k−H} (H = d + 1 when f > 0, else d, for the slowest input),
shifted each period: the controller knows them (it sent them), so the law u_k = −K [x_k; u_{k−1}; …]
is a state feedback of the augmented plant, and `control.dlqr` designs it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

# A fractional part below this (s) is a whole number of periods (float noise in τ/h).
_WHOLE_TOL_S = 1e-9


@dataclass(frozen=True)
class DelayedPlant:
    """x_{k+1} = Φ x_k + Σ_age Γ[age] u_{k−age}: `gamma[age]` is (n, m), age 0 the input decided now."""

    phi: np.ndarray
    gamma: dict[int, np.ndarray]

    @property
    def history(self) -> int:
        """Past inputs the plant still feels (the oldest age with a nonzero Γ)."""
        return max((age for age, g in self.gamma.items() if np.any(g)), default=0)


def _hold(a: np.ndarray, b: np.ndarray, t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{At}, ∫_0^t e^{As} ds B) from one matrix exponential."""
    n, m = b.shape
    e = expm(np.block([[a, b], [np.zeros((m, n + m))]]) * t_s)
    return e[:n, :n], e[:n, n:]


def discretize(a: np.ndarray, b: np.ndarray, period_s: float, latency_s) -> DelayedPlant:
    """The plant (A, B) sampled at `period_s` with input j delayed by `latency_s[j]` (s)."""
    n, m = b.shape
    lat = np.broadcast_to(np.asarray(latency_s, dtype=float), (m,))
    phi, _ = _hold(a, b, period_s)
    gamma: dict[int, np.ndarray] = {}
    for j, tau in enumerate(lat):
        if not (np.isfinite(tau) and tau >= 0.0):
            raise ValueError(f"latency of input {j} must be finite and >= 0 s, got {tau}")
        d = int(np.floor(tau / period_s + _WHOLE_TOL_S))
        f = max(tau - d * period_s, 0.0)
        if f <= _WHOLE_TOL_S:
            f = 0.0
        e_rest, g_new = _hold(a, b[:, j : j + 1], period_s - f)
        _, g_frac = _hold(a, b[:, j : j + 1], f)
        gamma.setdefault(d, np.zeros((n, m)))[:, j : j + 1] += g_new
        if f > 0.0:
            gamma.setdefault(d + 1, np.zeros((n, m)))[:, j : j + 1] += e_rest @ g_frac
    return DelayedPlant(phi, gamma)


def augment(plant: DelayedPlant, history: int) -> tuple[np.ndarray, np.ndarray]:
    """(A_aug, B_aug) on z = [x; u_{k−1}; …; u_{k−history}] with input u_k; history ≥ plant.history."""
    if history < plant.history:
        raise ValueError(f"a history of {history} periods cannot hold the plant's {plant.history}")
    n = plant.phi.shape[0]
    m = next(iter(plant.gamma.values())).shape[1]
    size = n + history * m
    aa = np.zeros((size, size))
    ba = np.zeros((size, m))
    aa[:n, :n] = plant.phi
    for age, g in plant.gamma.items():
        if age == 0:
            ba[:n] += g
        elif age <= history:
            aa[:n, n + (age - 1) * m : n + age * m] += g
    if history:
        ba[n : n + m] = np.eye(m)  # u_{k−1} of the next period is u_k
        for i in range(1, history):
            aa[n + i * m : n + (i + 1) * m, n + (i - 1) * m : n + i * m] = np.eye(m)
    return aa, ba


def closed_loop_radius(a: np.ndarray, b: np.ndarray, k: np.ndarray, period_s: float, latency_s) -> float:
    """Spectral radius of the sampled loop: plant (A, B) with `latency_s` per input, the law
    u_k = −k [x_k; u_{k−1}; …] (k of width n + H·m for the H past inputs it uses; H = 0: state only)."""
    n, m = b.shape
    h_k = (k.shape[1] - n) // m
    plant = discretize(a, b, period_s, latency_s)
    hist = max(h_k, plant.history)
    aa, ba = augment(plant, hist)
    kp = np.zeros((m, aa.shape[0]))
    kp[:, : k.shape[1]] = k
    return float(np.abs(np.linalg.eigvals(aa - ba @ kp)).max())


@dataclass(frozen=True)
class LatencyCheck:
    """The designed gains against the latency the robot may really have."""

    latency_s: np.ndarray  # (k, 2) per-input latencies tried (T, Tp)
    worst_radius: np.ndarray  # (k,) largest spectral radius over the leg lengths at each
    worst_l0_m: np.ndarray  # (k,) where it is

    @property
    def unstable_s(self) -> np.ndarray:
        """(k, 2) the latencies tried at which some leg length is unstable (none: empty)."""
        return self.latency_s[self.worst_radius >= 1.0]

    @property
    def worst(self) -> tuple[float, float, np.ndarray]:
        """(radius, L0 m, latencies s) of the worst case over everything tried."""
        i = int(np.argmax(self.worst_radius))
        return float(self.worst_radius[i]), float(self.worst_l0_m[i]), self.latency_s[i]


def latency_check(l0_m, a, b, k, period_s: float, latencies_s) -> LatencyCheck:
    """Spectral radius of the loop with gains `k` (n, m, ·) at each leg length and each latency."""
    lat = np.asarray(latencies_s, dtype=float)
    worst = np.empty(len(lat))
    where = np.empty(len(lat))
    for i, tau in enumerate(lat):
        r = np.array([closed_loop_radius(ai, bi, ki, period_s, tau) for ai, bi, ki in zip(a, b, k)])
        worst[i], where[i] = r.max(), l0_m[int(np.argmax(r))]
    return LatencyCheck(lat, worst, where)
