"""The tasks: which campaign an episode is drawn from, and the reward.

Rewards are computed from the ground truth of each period run (the policy never sees
it: it is in ``info``), vectorised over a batch of robots; a step of ``frame_skip`` periods
returns the sum of its periods' rewards up to and including a fall's. Per control period:

- **Balance** (``wheelleg/Balance-v0``): stand still under random pushes.
  ``r = 1 − (φ / 0.3 rad)² − 0.25·(v / 1 m/s)² − 0.1·(ω_z / 1 rad/s)² − 0.05·mean((τ / τ_peak)²)``
  with φ the body pitch, v the forward speed, ω_z the yaw rate (world z), τ the torques the
  motors applied and τ_peak each motor's peak torque.
- **VelocityTracking** (``wheelleg/VelocityTracking-v0``): follow random speed and yaw-rate
  commands (within the remote's ranges, ``wheelleg.campaign.spec.remote_ranges``).
  ``r = exp(−((v − v_cmd) / 0.25 m/s)²) + 0.5·exp(−((ω_z − ω_cmd) / 0.5 rad/s)²) − (φ / 0.3 rad)² − 0.05·mean((τ / τ_peak)²)``
  with v_cmd, ω_cmd the command in force (ramped as the campaign's set points ramp).

Both terminate on the scenarios' fall (``wheelleg.sim.metrics.fallen``) and truncate at the
episode's end (the scenario's duration, or ``episode_s``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wheelleg import _native

CAMPAIGN_DIR = Path(__file__).resolve().parent / "campaigns"


def _column_slices(layout: tuple[tuple[str, int], ...]) -> dict[str, slice]:
    out, i = {}, 0
    for name, width in layout:
        out[name] = slice(i, i + width)
        i += width
    return out


#: truth column name → its columns in a (N, TRUTH_COLS) truth block
TRUTH_SLICES = _column_slices(tuple(_native.TRUTH_COLUMNS))
#: command field → its column in a (N, 8) command block
COMMAND_INDEX = {name: i for i, name in enumerate(_native.COMMAND_FIELDS)}


def truth_column(truth: np.ndarray, name: str) -> np.ndarray:
    """(N,) for a width-1 truth column, (N, width) otherwise."""
    s = TRUTH_SLICES[name]
    block = truth[:, s]
    return block[:, 0] if s.stop - s.start == 1 else block


Reward = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def _effort(torque_nm: np.ndarray, peak_nm: np.ndarray) -> np.ndarray:
    return np.mean((torque_nm / peak_nm) ** 2, axis=1)


def balance_reward(truth: np.ndarray, command: np.ndarray, effort: np.ndarray) -> np.ndarray:
    phi = truth_column(truth, "truth_phi_rad")
    v = truth_column(truth, "truth_forward_vel_m_s")
    wz = truth_column(truth, "truth_ang_vel_rad_s")[:, 2]
    return 1.0 - (phi / 0.3) ** 2 - 0.25 * v**2 - 0.1 * wz**2 - 0.05 * effort


def velocity_reward(truth: np.ndarray, command: np.ndarray, effort: np.ndarray) -> np.ndarray:
    phi = truth_column(truth, "truth_phi_rad")
    v = truth_column(truth, "truth_forward_vel_m_s")
    wz = truth_column(truth, "truth_ang_vel_rad_s")[:, 2]
    v_cmd = command[:, COMMAND_INDEX["speed_m_s"]]
    w_cmd = command[:, COMMAND_INDEX["yaw_rate_rad_s"]]
    track = np.exp(-(((v - v_cmd) / 0.25) ** 2)) + 0.5 * np.exp(-(((wz - w_cmd) / 0.5) ** 2))
    return track - (phi / 0.3) ** 2 - 0.05 * effort


@dataclass(frozen=True)
class Task:
    name: str
    #: the campaign file episodes are drawn from by default (python/wheelleg/gym/campaigns/)
    campaign: Path
    reward: Reward

    def rewards(self, truth: np.ndarray, command: np.ndarray, torque_applied_nm: np.ndarray, peak_nm: np.ndarray) -> np.ndarray:
        return self.reward(truth, command, _effort(torque_applied_nm, peak_nm))


TASKS = {
    "Balance": Task("Balance", CAMPAIGN_DIR / "balance.toml", balance_reward),
    "VelocityTracking": Task("VelocityTracking", CAMPAIGN_DIR / "velocity.toml", velocity_reward),
}
