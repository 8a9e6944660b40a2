"""The five-bar loops stay closed: <= 0.1 mm standing, <= 1 mm through a 1 m drop and a full-power jump."""

from __future__ import annotations

import mujoco
from model_sim import HIPS

from wheelleg import model as wm


def standing_hold(sim):
    r, d = sim.robot, sim.data
    r.reset(d, "standing")
    return {h: r.joint_pos_rad(d, h) for h in HIPS}


def test_gap_standing(sim):
    hold = standing_hold(sim)
    while sim.data.time < 1.0:
        sim.hold_hips(hold)
        sim.step()
    print(f"\nloop gap standing: {sim.max_gap_m * 1e3:.4f} mm")
    assert sim.max_gap_m <= 1e-4


def test_gap_drop_1m(sim):
    hold = standing_hold(sim)
    sim.data.qpos[2] += 1.0
    mujoco.mj_forward(sim.model, sim.data)
    peak_force = 0.0
    while sim.data.time < 1.5:
        sim.hold_hips(hold)
        sim.step()
        peak_force = max(peak_force, sum(sim.robot.wheel_normal_force_n(sim.data, s) for s in wm.SIDES))
    print(f"\nloop gap 1 m drop: {sim.max_gap_m * 1e3:.4f} mm (peak wheel load {peak_force:.0f} N)")
    assert peak_force > 200.0  # it did land hard
    assert sim.max_gap_m <= 1e-3


def test_gap_full_power_jump(sim):
    r, d = sim.robot, sim.data
    hold = standing_hold(sim)
    for side in wm.SIDES:  # crouch: both thighs 0.15 rad off the stop
        r.set_hips(d, side, 0.15, 0.15)
    d.qpos[2] -= d.body("left_wheel").xpos[2] - 0.05
    mujoco.mj_forward(sim.model, d)
    z0, z_max, thrust = d.qpos[2], d.qpos[2], True
    while d.time < 2.0:
        if thrust and min(r.joint_pos_rad(d, h) for h in HIPS) > 1.2:
            thrust = False
        if thrust:
            for h in HIPS:
                r.set_ctrl(d, h, 12.0)  # the envelope in Sim.step cuts it with speed
        else:
            sim.hold_hips(hold)
        sim.step()
        z_max = max(z_max, d.qpos[2])
    print(f"\nloop gap full-power jump: {sim.max_gap_m * 1e3:.4f} mm (base rose {z_max - z0:.3f} m)")
    assert z_max - z0 > 0.2  # it did jump
    assert sim.max_gap_m <= 1e-3
