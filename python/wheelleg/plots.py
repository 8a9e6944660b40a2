"""A multi-panel figure of one run, from its `wheelleg.sim.Log` (matplotlib, Agg, no pyplot state).

Panels (PANELS, in order): pitch, roll, yaw rate, leg lengths, wheel speed,
torques against the motor limits, support force estimate against truth, and
the mode timeline. Angles are drawn in degrees, everything else in SI units.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from wheelleg.motors import CYBERGEAR, M3508
from wheelleg.sim.log import Log
from wheelleg.sim.metrics import MODE_CODES

#: Panel titles, in drawing order (tests look them up by these names).
PANELS = (
    "pitch φ (deg)",
    "roll (deg)",
    "yaw rate (rad/s)",
    "leg length L0 (m)",
    "wheel speed (m/s)",
    "motor torque (N·m)",
    "support force F_N (N)",
    "mode",
)
#: Jump phase codes in telemetry "jump_state" (rust/core/src/controller/jump.rs, JumpState::code).
JUMP_CODES = {"Idle": 0, "Crouch": 1, "Thrust": 2, "Retract": 3, "Land": 4, "Recover": 5, "Cooldown": 6}
_DEG = 180.0 / math.pi


def _tel(log: Log, name: str) -> np.ndarray | None:
    return log.telemetry(name).astype(float) if name in log.telemetry_names else None


def plot_log(log: Log, title: str = "") -> Figure:
    """The figure of `log`: a 4 × 2 grid of the PANELS, sharing the time axis (s)."""
    fig = Figure(figsize=(12, 11), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(4, 2, sharex=True).ravel()
    t = log.time_s
    for ax, name in zip(axes, PANELS):
        ax.set_title(name, fontsize=10, loc="left")
        ax.grid(True, alpha=0.3)

    ax = axes[0]
    ax.plot(t, log["truth_phi_rad"] * _DEG, label="truth")
    if (p := _tel(log, "pitch_rad")) is not None:
        ax.plot(t, p * _DEG, lw=0.8, label="controller (IMU)")
    ax.plot(t, log.command("pitch_rad") * _DEG, "k--", lw=0.8, label="command")

    ax = axes[1]
    ax.plot(t, log["truth_roll_rad"] * _DEG, label="truth")
    ax.plot(t, log.command("roll_rad") * _DEG, "k--", lw=0.8, label="command")

    ax = axes[2]
    # body z rate; the body is nearly level, so this is the yaw rate
    ax.plot(t, log["truth_ang_vel_rad_s"][:, 2], label="truth")
    ax.plot(t, log.command("yaw_rate_rad_s"), "k--", lw=0.8, label="command")

    ax = axes[3]
    for side, suffix in (("left", "_l"), ("right", "_r")):
        if (l0 := _tel(log, "l0_m" + suffix)) is not None:
            ax.plot(t, l0, label=side)
    if (ref := _tel(log, "l0_ref_m_l")) is not None:
        ax.plot(t, ref, "k--", lw=0.8, label="reference (left)")

    ax = axes[4]
    wheel = log["truth_wheel_forward_vel_m_s"]
    ax.plot(t, wheel[:, 0], label="left wheel (truth)")
    ax.plot(t, wheel[:, 1], label="right wheel (truth)")
    if (v := _tel(log, "v_est_m_s")) is not None:
        ax.plot(t, v, lw=0.8, label="body, estimate")
    ax.plot(t, log.command("speed_m_s"), "k--", lw=0.8, label="command")

    ax = axes[5]
    tq = log["torque_applied_nm"]
    for i, name in enumerate(("hip L-A", "hip L-E", "hip R-A", "hip R-E")):
        ax.plot(t, tq[:, i], lw=0.8, label=name)
    ax.plot(t, tq[:, 4], lw=1.2, label="wheel L")
    ax.plot(t, tq[:, 5], lw=1.2, label="wheel R")
    for lim, style, name in ((CYBERGEAR.peak_torque_nm, ":", "hip peak"), (M3508.peak_torque_nm, "-.", "wheel peak")):
        ax.axhline(lim, color="k", ls=style, lw=0.8, label=f"{name} ±{lim:g}")
        ax.axhline(-lim, color="k", ls=style, lw=0.8)

    ax = axes[6]
    fn = log["truth_normal_force_n"]
    for j, (side, suffix) in enumerate((("left", "_l"), ("right", "_r"))):
        (line,) = ax.plot(t, fn[:, j], lw=0.8, label=f"{side} truth")
        if (est := _tel(log, "support_n" + suffix)) is not None:
            ax.plot(t, est, "--", color=line.get_color(), lw=1.0, label=f"{side} estimate")

    ax = axes[7]
    if (mode := _tel(log, "mode")) is not None:
        ax.step(t, mode, where="post", label="mode")
        ax.set_yticks(list(MODE_CODES.values()), list(MODE_CODES))
        ax.set_ylim(-0.5, max(MODE_CODES.values()) + 0.5)
        if (jump := _tel(log, "jump_state")) is not None and np.any(jump > 0):
            twin = ax.twinx()
            twin.step(t, jump, where="post", color="tab:red", lw=0.8, label="jump phase")
            twin.set_yticks(list(JUMP_CODES.values()), list(JUMP_CODES), fontsize=7)
    else:
        ax.text(0.5, 0.5, "no controller telemetry", transform=ax.transAxes, ha="center")

    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    for ax in axes[-2:]:
        ax.set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    return fig


def save_plot(log: Log, path: str | Path, title: str = "", dpi: int = 90) -> Path:
    """Write the figure of `log` as a PNG (or any format matplotlib infers from the suffix); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plot_log(log, title).savefig(path, dpi=dpi)
    return path
