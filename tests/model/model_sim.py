"""Simulation helper for the model tests: the motor envelope applied every step, the loop gap tracked."""

from __future__ import annotations

import mujoco

from wheelleg import model as wm
from wheelleg import motors

HIPS = tuple(f"{s}_{j}" for s in wm.SIDES for j in ("hip_a", "hip_e"))


class Sim:
    """One MjData on the robot with the motor envelope applied every step and the loop gap tracked."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.data = mujoco.MjData(model)
        self.robot = wm.Robot(model)
        self.max_gap_m = 0.0

    def hold_hips(self, targets: dict[str, float], kp_nm_rad: float = 80.0, kd_nm_s_rad: float = 2.0) -> None:
        r, d = self.robot, self.data
        for h in HIPS:
            r.set_ctrl(d, h, kp_nm_rad * (targets[h] - r.joint_pos_rad(d, h)) - kd_nm_s_rad * r.joint_vel_rad_s(d, h))

    def step(self) -> None:
        r, d = self.robot, self.data
        for a in wm.ACTUATORS:
            i = r.actuator_id(a)
            d.ctrl[i] = motors.ACTUATOR_MOTORS[a].limit(d.ctrl[i], r.joint_vel_rad_s(d, a))
        mujoco.mj_step(self.model, d)
        self.max_gap_m = max(self.max_gap_m, *(r.loop_gap_m(d, s) for s in wm.SIDES))

    def warnings(self) -> list[int]:
        return [int(w.number) for w in self.data.warning]
