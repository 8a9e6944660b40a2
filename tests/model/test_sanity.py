"""Physical sanity of the plant: it falls without control, its wheels stop at the no-load speed, its keys are at rest."""

from __future__ import annotations

import re

import mujoco
import numpy as np
import pytest
from model_sim import HIPS, Sim

from wheelleg import model as wm
from wheelleg import motors

G = 9.81


def test_falls_over_without_torques(sim):
    r, d = sim.robot, sim.data
    r.reset(d, "standing")
    while d.time < 2.0:
        sim.step()
    bumpers = {"bumper_front", "bumper_rear"}
    touching = {sim.model.geom(c.geom2).name for c in d.contact[: d.ncon]} | {sim.model.geom(c.geom1).name for c in d.contact[: d.ncon]}
    print(f"\nzero torque from standing: pitch {r.base_pitch_rad(d):+.3f} rad after 2 s, base z {d.qpos[2]:.3f} m")
    assert abs(r.base_pitch_rad(d)) > 0.5
    assert touching & bumpers


def fixed_base_model() -> mujoco.MjModel:
    """The robot with its base welded to the world (no free joint): wheels spin in the air."""
    xml = wm.model_path("wheelleg.xml").read_text()
    xml = xml.replace('<freejoint name="root"/>', "")
    xml = re.sub(r"<keyframe>.*</keyframe>", "", xml, flags=re.S)
    return mujoco.MjModel.from_xml_string(xml)


def spin_up(timestep_s: float) -> tuple[float, float]:
    """Drive both free wheels with the peak command through the envelope for 1 s: (left, right) speed, rad/s."""
    m = fixed_base_model()
    m.opt.timestep = timestep_s
    sim = Sim(m)
    r, d = sim.robot, sim.data
    while d.time < 1.0:
        sim.hold_hips({h: 0.0 for h in HIPS})  # legs held at the stop, so wheel speed = speed w.r.t. the shank
        for s in wm.SIDES:
            r.set_ctrl(d, f"{s}_wheel", motors.M3508_PEAK_TORQUE_NM)
        sim.step()
    assert sim.max_gap_m < 1e-5
    return r.joint_vel_rad_s(d, "left_wheel"), r.joint_vel_rad_s(d, "right_wheel")


def test_wheel_saturates_at_no_load_speed():
    w0 = motors.M3508_NO_LOAD_SPEED_RAD_S
    fine, _ = spin_up(1e-4)
    print(f"\nfree wheel at full command, 0.1 ms step: {fine:.3f} rad/s (no-load {w0:.3f} rad/s)")
    assert fine == pytest.approx(w0, rel=0.005)


def test_wheel_speed_overshoot_at_1ms_is_one_step():
    """At the 1 ms step the envelope acts on the previous step's speed: a free wheel overshoots
    the no-load speed by at most one step of peak acceleration, then coasts (no torque above no-load)."""
    m = fixed_base_model()
    j = m.joint("left_wheel")
    inertia = float(m.dof_armature[j.dofadr[0]] + m.body_inertia[m.body("left_wheel").id][1])
    w0 = motors.M3508_NO_LOAD_SPEED_RAD_S
    left, right = spin_up(1e-3)
    bound = motors.M3508_PEAK_TORQUE_NM * 1e-3 / inertia
    print(f"\nfree wheel at full command, 1 ms step: {left:.3f} rad/s (no-load {w0:.3f}, one-step bound +{bound:.2f} rad/s)")
    assert w0 <= left <= w0 + bound
    assert right == pytest.approx(left, rel=1e-9)


def test_standing_wheel_loads_carry_the_weight(sim):
    r, d = sim.robot, sim.data
    r.reset(d, "standing")
    hold = {h: r.joint_pos_rad(d, h) for h in HIPS}
    while d.time < 0.2:
        sim.hold_hips(hold)
        sim.step()
    total = sum(r.wheel_normal_force_n(d, s) for s in wm.SIDES)
    weight = float(np.sum(sim.model.body_mass)) * G
    print(
        f"\nstanding wheel loads {r.wheel_normal_force_n(d, 'left'):.2f} + {r.wheel_normal_force_n(d, 'right'):.2f} N, weight {weight:.2f} N"
    )
    assert total == pytest.approx(weight, rel=0.05)
    # at rest the accelerometer reads +g along body z and the gyro ~0
    acc = r.sensor(d, "imu_acc")
    assert acc[2] == pytest.approx(G, rel=0.05)


def test_lying_key_is_at_rest(sim):
    r, d = sim.robot, sim.data
    r.reset(d, "lying")
    start = d.qpos[:3].copy()
    while d.time < 1.0:
        sim.step()
    names = {sim.model.geom(g).name for c in d.contact[: d.ncon] for g in (c.geom1, c.geom2)}
    moved = float(np.linalg.norm(d.qpos[:3] - start))
    print(f"\nlying: pitch {r.base_pitch_rad(d):+.3f} rad, base moved {moved * 1e3:.2f} mm in 1 s, contacts {sorted(names)}")
    assert moved < 0.005
    assert {"left_wheel", "right_wheel", "bumper_rear"} <= names
    for h in HIPS:
        assert abs(r.joint_pos_rad(d, h)) < 0.01  # resting on the mechanical stop
    assert r.base_pitch_rad(d) > 0.3  # nose up, on the rear bumper
