"""The IMU off the hip line (`[robot] imu_offset_m`, wheelleg.sim.variant): the physics is the same robot, the
accelerometer carries the lever arm's tangential and centripetal accelerations, and the key is validated."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.sim.simulation import Simulation, ZeroController
from wheelleg.sim.variant import RobotVariant, VariantError


def _fall(robot):
    sim = Simulation(robot=robot, controller=ZeroController(), noise=False, attitude="imu", seed=1)
    sim.set_command(enable=True)
    return sim, sim.run(0.4)


def test_the_accelerometer_carries_the_lever_arm():
    r = np.array([0.06, 0.0, 0.04])
    sim, off = _fall({"imu_offset_m": r.tolist()})
    _, on_line = _fall(None)
    assert np.array_equal(off["truth_pos_m"], on_line["truth_pos_m"])  # the site moves, not the robot
    w = on_line["sensor_imu_gyro_rad_s"]
    # the accelerometer is one physics step older than the gyro (sampled at the last mj_step2)
    dt = sim.period_s
    alpha = np.gradient(w, dt, axis=0)
    lever = np.cross(alpha, r) + np.cross(w, np.cross(w, r))
    got = off["sensor_imu_accel_m_s2"] - on_line["sensor_imu_accel_m_s2"]
    k = slice(5, -5)
    assert np.max(np.abs(got[k])) > 0.2  # the falling robot pitches: a visible lever-arm term
    # α by differences is poor across the contact impacts: nine samples in ten within 10 % (+ 0.01 m/s²)
    close = np.all(np.abs(got[k] - lever[k]) <= 0.1 * np.abs(lever[k]) + 0.01, axis=1)
    assert np.mean(close) >= 0.9, np.mean(close)
    # a broken lever arm (the centripetal term alone) does not pass
    wrong = np.all(np.abs(got[k] - np.cross(w, np.cross(w, r))[k]) <= 0.1 * np.abs(lever[k]) + 0.01, axis=1)
    assert np.mean(wrong) < 0.5
    assert np.array_equal(off["sensor_imu_gyro_rad_s"], w)  # a rigid body turns at one rate everywhere


def test_a_bad_imu_offset_is_named():
    with pytest.raises(VariantError, match=r"RobotVariant: imu_offset_m\[0\] = 0.5: must be 3 numbers, each in \[-0.2, 0.2\]"):
        RobotVariant(imu_offset_m=(0.5, 0.0, 0.0))
    with pytest.raises(VariantError, match=r"imu_offset_m = 0.05: must be 3 numbers"):
        RobotVariant.from_dict({"imu_offset_m": 0.05})
