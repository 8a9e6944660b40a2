"""Design configuration (lqr_design/config.toml): sweep range, LQR weights, the loop's period and latency."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wheelleg.robot_params import load_design_config

from .errors import DesignError

STATE_NAMES = ("theta", "theta_dot", "x", "x_dot", "phi", "phi_dot")
INPUT_NAMES = ("t", "tp")


@dataclass(frozen=True)
class DelayConfig:
    """The sampled loop (config.toml [delay]): period, design latency per input, checked range (s)."""

    control_period_s: float
    latency_s: float  # the typical plant's command latency
    wheel_frame_s: float  # end of the wheel command's CAN frame after the tick
    hip_frame_s: float  # mean end of the hip commands' CAN frames after the tick
    check_latency_max_s: float
    check_latency_step_s: float

    @property
    def frames_s(self) -> np.ndarray:
        """Per input (T, Tp): the CAN frame's end after the tick (s)."""
        return np.array([self.wheel_frame_s, self.hip_frame_s])

    @property
    def design_latency_s(self) -> np.ndarray:
        """Per input (T, Tp): the latency the gains are designed for (s)."""
        return self.latency_s + self.frames_s

    @property
    def check_latencies_s(self) -> np.ndarray:
        """(k, 2) per-input latencies the loop must be stable at: none at all, then every
        latency_s step 0 … check_latency_max_s with the frames on top."""
        steps = np.arange(0.0, self.check_latency_max_s + 0.5 * self.check_latency_step_s, self.check_latency_step_s)
        return np.vstack([np.zeros(2), steps[:, None] + self.frames_s])


@dataclass(frozen=True)
class TunedFor:
    """The robot the weights were tuned on ([lqr.tuned_for])."""

    total_mass_kg: float
    standing_l0_m: float


#: Per state (STATE_NAMES) the power of the length scale k its weight goes with: a weight is
#: 1 / (acceptable error)^2, and for a robot k times the size an acceptable angle is the same and
#: a time sqrt(k) times (sqrt(L/g)), so an angular rate 1/sqrt(k) times: weight x k. Position and
#: speed stay: the operator commands them, and the scenarios judge them, in m and m/s whatever the
#: robot (scaled as lengths, 1/k^2 and 1/k, the 1.25x robot's speed error at 1.5 m/s was 0.36 %
#: against s19c's 0.3 %; as written, 0.15 %).
Q_LENGTH_POWER = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
#: Torques (both inputs): an acceptable torque is m·k times (weight m^-2 k^-2), and one more 1/k
#: for the latency, which does not scale: the smaller robot's loop, sqrt(1/k) faster, would
#: otherwise lose the end of the checked latency range (the 25 % smaller variant: |z| 1.0005 at
#: 6.1 ms with the torque weights m^-2 k^-2 alone; with the extra 1/k it holds them all; with the
#: reference robot's weights as written it is unstable at 0 ms and from 3.4 ms on).
R_LENGTH_POWER = -3.0
R_MASS_POWER = -2.0


@dataclass(frozen=True)
class DesignConfig:
    l0_min_m: float
    l0_max_m: float
    points: int  # LQR solves over [l0_min_m, l0_max_m]
    check_points: int  # leg lengths at which the fitted closed loop must be stable
    q: np.ndarray  # 6x6 state weight, state order STATE_NAMES
    r: np.ndarray  # 2x2 input weight, input order INPUT_NAMES
    hip_rotor_inertia: bool  # include the hip rotors in the design model
    delay: DelayConfig  # the sampled loop the gains are designed for
    raw: bytes  # file bytes, hashed into the generated header
    path: Path  # where it was read, for error messages
    tuned_for: TunedFor | None = None  # q, r as written are this robot's; None: any robot's
    scale: tuple[float, float] = (1.0, 1.0)  # (k, m) q and r were scaled by (scaled_to)

    @property
    def l0_grid_m(self) -> np.ndarray:
        return np.linspace(self.l0_min_m, self.l0_max_m, self.points)

    @property
    def l0_check_m(self) -> np.ndarray:
        return np.linspace(self.l0_min_m, self.l0_max_m, self.check_points)

    def scaled_to(self, total_mass_kg: float, standing_l0_m: float) -> DesignConfig:
        """The weights for a robot of this mass and standing leg (the same design intent as on
        the robot they were tuned on, see Q_LENGTH_POWER); unchanged without [lqr.tuned_for] or
        on that robot itself."""
        t = self.tuned_for
        if t is None or (total_mass_kg == t.total_mass_kg and standing_l0_m == t.standing_l0_m):
            return self
        k, m = standing_l0_m / t.standing_l0_m, total_mass_kg / t.total_mass_kg
        q = self.q * np.diag(k**Q_LENGTH_POWER)
        r = self.r * (k**R_LENGTH_POWER * m**R_MASS_POWER)
        return dataclasses.replace(self, q=q, r=r, scale=(k, m))


def _weights(table: dict, names: tuple[str, ...]) -> np.ndarray:
    return np.diag([float(table[n]) for n in names])


def check_weights(q: np.ndarray, r: np.ndarray) -> None:
    """LQR needs Q symmetric positive semi-definite and R symmetric positive definite."""
    for name, m in (("Q", q), ("R", r)):
        if not np.all(np.isfinite(m)) or not np.allclose(m, m.T):
            raise DesignError(f"{name} must be finite and symmetric, got {m.tolist()}")
    eq = np.linalg.eigvalsh(q)
    if eq.min() < -1e-12 * max(1.0, abs(eq).max()):
        raise DesignError(f"Q is not positive semi-definite: eigenvalues {eq.tolist()}")
    er = np.linalg.eigvalsh(r)
    if er.min() <= 0.0:
        raise DesignError(f"R is not positive definite: eigenvalues {er.tolist()}")


def load_config(path: Path) -> DesignConfig:
    """The design config, every key checked by wheelleg.robot_params (raises its ParamError:
    one line naming the file, the key, the value and the valid range)."""
    path = Path(path)
    doc = load_design_config(path)
    sweep, lqr = doc["sweep"], doc["lqr"]
    cfg = DesignConfig(
        l0_min_m=float(sweep["l0_min_m"]),
        l0_max_m=float(sweep["l0_max_m"]),
        points=int(sweep["points"]),
        check_points=int(sweep["check_points"]),
        q=_weights(lqr["q"], STATE_NAMES),
        r=_weights(lqr["r"], INPUT_NAMES),
        hip_rotor_inertia=bool(doc.get("model", {}).get("hip_rotor_inertia", False)),
        tuned_for=TunedFor(**{k: float(v) for k, v in lqr["tuned_for"].items()}) if "tuned_for" in lqr else None,
        delay=DelayConfig(**{k: float(v) for k, v in doc["delay"].items()}),
        raw=path.read_bytes(),
        path=path,
    )
    check_weights(cfg.q, cfg.r)
    return cfg
