"""The floor friction a stand-up from the rear bumper needs: MuJoCo statics of a robot's lying pose.

Lifting the rear bumper, the wheels' friction (at most μN, applied h below the centre of mass) must turn
the robot against their normal force's moment N·d (d: the CoM's horizontal distance behind the wheels,
h: its height), so a rise needs μ ≥ d/h (README, Limits). `lying_lean` measures d/h of a robot (any
compiled model: the nominal one or a campaign's sampled variant) settled on its bumper with its hips held;
`rise_friction_margin` is the run's own floor μ minus that bound (< 0: the floor cannot raise it).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from wheelleg import model as wm

#: the keyframe the stand-up starts from (s01_stand_up)
LYING_KEYFRAME = "lying"
#: floor friction during the statics, so the pose settles without sliding (well above any campaign floor)
NO_SLIP_FRICTION = 2.0
#: settling time of the lying pose (the bumper and wheels at rest well before)
SETTLE_S = 1.0
#: the hips' position hold during the statics (stiff enough to hold the legs against their weight)
HOLD_KP_NM_RAD = 60.0
HOLD_KD_NM_S_RAD = 2.0
HOLD_LIMIT_NM = 12.0


@dataclass(frozen=True)
class LyingLean:
    """A robot settled on its rear bumper: d/h (the floor μ a rise needs) and the wheels' share of the weight."""

    d_over_h: float
    wheel_weight_share: float
    #: the sliding μ of the wheel–floor contact in the model as given (MuJoCo's priority/max rule)
    floor_mu: float

    @property
    def margin(self) -> float:
        """floor μ − d/h: < 0 where the floor's friction cannot turn the robot up."""
        return self.floor_mu - self.d_over_h


def lying_lean(model: mujoco.MjModel, hip_rad: float = 0.0, hip_e_rad: float = 0.0) -> LyingLean:
    """The robot of `model` on its rear bumper, both legs' hips held `hip_rad`/`hip_e_rad` off the stop, wheels
    free, on a floor it cannot slide on (`model` itself is not changed)."""
    m = copy.deepcopy(model)
    m.geom_friction[:, 0] = NO_SLIP_FRICTION
    d = mujoco.MjData(m)
    robot = wm.Robot(m)
    robot.reset(d, LYING_KEYFRAME)
    for _ in range(round(SETTLE_S / m.opt.timestep)):
        for side in wm.SIDES:
            for joint, q in (("hip_a", hip_rad), ("hip_e", hip_e_rad)):
                name = f"{side}_{joint}"
                err = q - robot.joint_pos_rad(d, name)
                torque = HOLD_KP_NM_RAD * err - HOLD_KD_NM_S_RAD * robot.joint_vel_rad_s(d, name)
                robot.set_ctrl(d, name, float(np.clip(torque, -HOLD_LIMIT_NM, HOLD_LIMIT_NM)))
            robot.set_ctrl(d, f"{side}_wheel", 0.0)
        mujoco.mj_step(m, d)
    base = m.body("base").id
    com = d.subtree_com[base]
    wheel_x = np.mean([d.xpos[m.body(f"{side}_wheel").id][0] for side in wm.SIDES])
    weight_n = m.body_subtreemass[base] * float(np.linalg.norm(m.opt.gravity))
    share = sum(robot.wheel_normal_force_n(d, side) for side in wm.SIDES) / weight_n
    return LyingLean(float((wheel_x - com[0]) / com[2]), float(share), _wheel_floor_mu(model, m, d))


def rise_friction_margin(model: mujoco.MjModel) -> float:
    """The run's floor μ minus the d/h of its robot lying with the hips on their stops (< 0: cannot rise)."""
    return lying_lean(model).margin


def _wheel_floor_mu(model: mujoco.MjModel, settled: mujoco.MjModel, d: mujoco.MjData) -> float:
    """The sliding μ `model` gives the contacts the wheels make with the world in the settled pose (the lowest
    if several): the higher-priority geom's, else the larger of the two (MuJoCo's contact mixing)."""
    wheels = {settled.geom(f"{side}_wheel").id for side in wm.SIDES}
    mus = []
    for i in range(d.ncon):
        c = d.contact[i]
        pair = (c.geom1, c.geom2)
        if not wheels & set(pair):
            continue
        other = pair[1] if pair[0] in wheels else pair[0]
        if settled.body_rootid[settled.geom_bodyid[other]] != 0:
            continue
        mus.append(_mixed_mu(model, c.geom1, c.geom2))
    if not mus:
        raise ValueError("the robot's wheels do not touch the world lying on the rear bumper: no rise bound")
    return min(mus)


def _mixed_mu(model: mujoco.MjModel, g1: int, g2: int) -> float:
    p1, p2 = model.geom_priority[g1], model.geom_priority[g2]
    if p1 != p2:
        return float(model.geom_friction[g1 if p1 > p2 else g2, 0])
    return float(max(model.geom_friction[g1, 0], model.geom_friction[g2, 0]))
