"""Every scene compiles, has the robot's dimensions and masses, and steps 2 s of random torques without MuJoCo warnings."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from model_sim import Sim

from wheelleg import model as wm

SEED_MASSES_KG = {"body": 2.839, "leg": 0.715, "wheel": 0.183, "total": 4.635}
LEG_BODIES = ("thigh_a", "thigh_e", "shank_b", "shank_d")


@pytest.mark.parametrize("scene", wm.SCENES)
def test_scene_steps_without_warnings(scene):
    m = wm.load(scene)
    assert (m.nq, m.nv, m.nu, m.neq) == (17, 16, 6, 2)
    assert m.opt.timestep == 0.001
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    sim = Sim(m)
    key = "standing_slope" if scene == "scene_slope.xml" else "standing"
    sim.robot.reset(sim.data, key)
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    while sim.data.time < 2.0:
        if round(sim.data.time * 1000) % 50 == 0:  # new random torques every 50 ms
            sim.data.ctrl[:] = rng.uniform(lo, hi)
        sim.step()
    assert sim.warnings() == [0] * len(sim.data.warning), scene
    assert np.all(np.isfinite(sim.data.qpos))


def test_masses_add_up(scene_model):
    m = scene_model
    mass = {m.body(i).name: float(m.body_mass[i]) for i in range(m.nbody)}
    assert mass["base"] == pytest.approx(SEED_MASSES_KG["body"], abs=1e-9)
    for side in wm.SIDES:
        assert sum(mass[f"{side}_{b}"] for b in LEG_BODIES) == pytest.approx(SEED_MASSES_KG["leg"], abs=1e-9)
        assert mass[f"{side}_wheel"] == pytest.approx(SEED_MASSES_KG["wheel"], abs=1e-9)
    assert sum(mass.values()) == pytest.approx(SEED_MASSES_KG["total"], abs=1e-9)


def test_names_from_conventions(scene_model):
    m = scene_model
    for j in wm.MOTOR_JOINTS + wm.KNEE_JOINTS + ("root",):
        assert m.joint(j).id >= 0
    assert [m.actuator(i).name for i in range(m.nu)] == list(wm.ACTUATORS)
    sensors = {m.sensor(i).name for i in range(m.nsensor)}
    assert {"imu_quat", "imu_gyro", "imu_acc"} <= sensors
    assert {f"{j}_{k}" for j in wm.MOTOR_JOINTS for k in ("pos", "vel")} <= sensors
    assert {m.key(i).name for i in range(m.nkey)} == {"standing", "lying"}
    # hip axes: A about -y, E about +y (qpos grows as each thigh swings down)
    for side in wm.SIDES:
        np.testing.assert_array_equal(m.jnt_axis[m.joint(f"{side}_hip_a").id], [0, -1, 0])
        np.testing.assert_array_equal(m.jnt_axis[m.joint(f"{side}_hip_e").id], [0, 1, 0])
        np.testing.assert_array_equal(m.jnt_axis[m.joint(f"{side}_wheel").id], [0, 1, 0])


def test_wheels_only_robot_geoms_touch_each_other_never(scene_model):
    """Robot geoms (contype 2, conaffinity 1) collide with the world (1/1) and never with one another."""
    m = scene_model
    base = m.body("base").id
    robot = [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == base and m.geom_contype[g]]
    assert robot
    for a in robot:
        for b in robot:
            assert not (m.geom_contype[a] & m.geom_conaffinity[b]), (m.geom(a).name, m.geom(b).name)
    floor = m.geom("floor").id
    assert m.geom_contype[m.geom("left_wheel").id] & m.geom_conaffinity[floor] or (
        m.geom_contype[floor] & m.geom_conaffinity[m.geom("left_wheel").id]
    )
