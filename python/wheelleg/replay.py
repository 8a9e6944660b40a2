"""A recorded run back into MuJoCo poses: the qpos of every Log row, for video and 3-D recordings.

The Log keeps the base pose (truth) and what the motors reported, not the
passive knees. The base comes from ``truth_pos_m``/``truth_quat_wxyz``; the
hips and wheels from the motor readings taken back through the motor frames
(docs/conventions.md: reading = sign · q + zero); the knees from the five-bar
forward kinematics of the hip angles, which the loop constraint enforces in
the simulation (to ~0.05 mm, DESIGN §5).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from wheelleg import model as wm
from wheelleg import robot_dir
from wheelleg._native import FiveBar
from wheelleg.sim.log import Log
from wheelleg.sim.plant import MOTOR_JOINTS, MOTOR_SIGN, MOTOR_ZERO_RAD


class Replayer:
    """Poses of Log rows for one compiled wheelleg model (joint addresses and knee offsets resolved once)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.robot = wm.Robot(model)
        # the robot that ran: a robot folder's (--robot DIR) or the reference one
        active = robot_dir.active()
        g = (wm.params() if active is None else active.params)["geometry"]
        self.leg = FiveBar(*(g[f"l{i}_m"] for i in range(1, 6)))
        self.hip_stop_rad = float(g["thigh_stop_rad"])
        # knee q = (shank angle − thigh angle) − its value in the pose where every joint is 0
        self._knee0_b, self._knee0_d = self._relative_angles(0.0, 0.0)

    def _relative_angles(self, q_a: np.ndarray | float, q_e: np.ndarray | float):
        """(φ2 − φ1, φ3 − φ4) in rad for hip joint coordinates q_a, q_e (rad, arrays or scalars)."""
        phi1 = math.pi - (self.hip_stop_rad + np.asarray(q_a, dtype=float))
        phi4 = self.hip_stop_rad + np.asarray(q_e, dtype=float)
        fk = self.leg.forward_many(np.atleast_1d(phi1), np.atleast_1d(phi4), strict=False)
        rel_b = np.unwrap(fk["phi2"] - np.atleast_1d(phi1))
        rel_d = np.unwrap(fk["phi3"] - np.atleast_1d(phi4))
        if np.ndim(q_a) == 0:
            return float(rel_b[0]), float(rel_d[0])
        return rel_b, rel_d

    def qpos(self, log: Log) -> np.ndarray:
        """(n, nq) joint positions of every row of `log`."""
        n = len(log)
        q = np.tile(self.model.qpos0, (n, 1))
        r = self.robot
        root = r.qpos_adr("root")
        q[:, root : root + 3] = log["truth_pos_m"]
        q[:, root + 3 : root + 7] = log["truth_quat_wxyz"]
        joint_q = (log["sensor_motor_angle_rad"] - MOTOR_ZERO_RAD) / MOTOR_SIGN
        for j, name in enumerate(MOTOR_JOINTS):
            q[:, r.qpos_adr(name)] = joint_q[:, j]
        for side in wm.SIDES:
            qa = joint_q[:, MOTOR_JOINTS.index(f"{side}_hip_a")]
            qe = joint_q[:, MOTOR_JOINTS.index(f"{side}_hip_e")]
            rel_b, rel_d = self._relative_angles(qa, qe)
            # unreachable rows (NaN) keep the knee where the row before had it
            for name, rel, rel0 in ((f"{side}_knee_b", rel_b, self._knee0_b), (f"{side}_knee_d", rel_d, self._knee0_d)):
                knee = _fill_nan(rel - rel0)
                q[:, r.qpos_adr(name)] = knee
        return q

    def pose(self, data: mujoco.MjData, qpos_row: np.ndarray) -> None:
        """Put one row's pose into `data` and compute the body frames and centres of mass (a tracking camera looks at those)."""
        data.qpos[:] = qpos_row
        data.qvel[:] = 0.0
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)


def _fill_nan(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float).copy()
    bad = ~np.isfinite(x)
    if bad.all():
        return np.zeros_like(x)
    if bad.any():
        idx = np.where(~bad, np.arange(len(x)), 0)
        np.maximum.accumulate(idx, out=idx)
        x = x[idx]
        first = int(np.flatnonzero(~bad)[0])
        x[:first] = x[first]
    return x
