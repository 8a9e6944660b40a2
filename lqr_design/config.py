"""Design configuration (lqr_design/config.toml): sweep range and LQR weights."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomllib

from .errors import DesignError

STATE_NAMES = ("theta", "theta_dot", "x", "x_dot", "phi", "phi_dot")
INPUT_NAMES = ("t", "tp")


@dataclass(frozen=True)
class DesignConfig:
    l0_min_m: float
    l0_max_m: float
    points: int  # LQR solves over [l0_min_m, l0_max_m]
    check_points: int  # leg lengths at which the fitted closed loop must be stable
    q: np.ndarray  # 6x6 state weight, state order STATE_NAMES
    r: np.ndarray  # 2x2 input weight, input order INPUT_NAMES
    hip_rotor_inertia: bool  # include the hip rotors in the design model
    raw: bytes  # file bytes, hashed into the generated header

    @property
    def l0_grid_m(self) -> np.ndarray:
        return np.linspace(self.l0_min_m, self.l0_max_m, self.points)

    @property
    def l0_check_m(self) -> np.ndarray:
        return np.linspace(self.l0_min_m, self.l0_max_m, self.check_points)


def _weights(table: dict, names: tuple[str, ...], what: str) -> np.ndarray:
    missing = [n for n in names if n not in table]
    extra = [n for n in table if n not in names]
    if missing or extra:
        raise DesignError(f"config [lqr.{what}]: missing {missing}, unknown {extra}; expected keys {list(names)}")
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
    path = Path(path)
    if not path.is_file():
        raise DesignError(f"config file not found: {path}")
    raw = path.read_bytes()
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
        sweep, lqr = doc["sweep"], doc["lqr"]
        cfg = DesignConfig(
            l0_min_m=float(sweep["l0_min_m"]),
            l0_max_m=float(sweep["l0_max_m"]),
            points=int(sweep["points"]),
            check_points=int(sweep["check_points"]),
            q=_weights(lqr["q"], STATE_NAMES, "q"),
            r=_weights(lqr["r"], INPUT_NAMES, "r"),
            hip_rotor_inertia=bool(doc.get("model", {}).get("hip_rotor_inertia", False)),
            raw=raw,
        )
    except (tomllib.TOMLDecodeError, KeyError, TypeError, UnicodeDecodeError) as e:
        raise DesignError(f"config {path}: {type(e).__name__}: {e}") from e
    if not cfg.l0_min_m < cfg.l0_max_m:
        raise DesignError(f"config: need l0_min_m < l0_max_m, got {cfg.l0_min_m}, {cfg.l0_max_m}")
    if cfg.points < 4 or cfg.check_points < 2:
        raise DesignError("config: a cubic fit needs points >= 4 (and check_points >= 2)")
    check_weights(cfg.q, cfg.r)
    return cfg
