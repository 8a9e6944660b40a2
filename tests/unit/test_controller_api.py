"""The controller, gain schedule and constants through the bindings."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wheelleg
from wheelleg import model as wm

_TICK = iter(range(10**9))


def standing_frame() -> wheelleg.SensorFrame:
    """Standing still, level. The gyro carries last-bit noise that changes on every call, as
    a live IMU's does: the controller takes bit-identical samples for a stuck IMU."""
    q = 0.6 - wheelleg.ROBOT["hip_stop_rad"]  # thigh 0.6 rad below AE on both hips: L0 = 0.180 m
    sign = np.array([1, 1, -1, -1])
    zero = np.array([0.0, 0.0, 0.3, -0.3])
    jitter = 1e-6 * (next(_TICK) % 5)
    return wheelleg.SensorFrame(hip_angle_rad=list(sign * q + zero), imu_gyro_rad_s=[0.0, 0.0, jitter])


def test_gain_schedule_is_the_generated_cubic() -> None:
    for l0 in np.linspace(wheelleg.L0_MIN_M, wheelleg.L0_MAX_M, 7):
        powers = l0 ** np.arange(4)
        np.testing.assert_allclose(wheelleg.lqr_gain(l0), wheelleg.GAIN_COEFFS @ powers, rtol=1e-4, atol=1e-4)
    assert wheelleg.lqr_gain(0.18).shape == (2, 6)
    # Clamped outside the range, or an error when asked to be strict.
    np.testing.assert_array_equal(wheelleg.lqr_gain(0.5), wheelleg.lqr_gain(wheelleg.L0_MAX_M))
    with pytest.raises(ValueError, match="l0_m = 0.5 is outside the gain schedule"):
        wheelleg.lqr_gain(0.5, strict=True)


def test_robot_constants_are_the_parameter_files() -> None:
    """The compiled-in constants are the reference robot's parameter file (models/params.toml)."""
    r, p = wheelleg.ROBOT, wm.params()
    g, leg = p["geometry"], p["leg"]
    total = p["body"]["mass_kg"] + 2 * (
        2 * leg["thigh_mass_kg"] + 2 * leg["shank_mass_kg"] + leg["wheel_motor_mass_kg"] + p["wheel"]["mass_kg"]
    )
    assert r["total_mass_kg"] == pytest.approx(total, abs=1e-4)
    assert r["body_mass_kg"] + 2 * (r["leg_mass_kg"] + r["wheel_mass_kg"]) == pytest.approx(r["total_mass_kg"], abs=1e-4)
    keys = ("l1_m", "l2_m", "l3_m", "l4_m", "l5_m", "wheel_radius_m", "half_track_m")
    assert [r[k] for k in keys] == pytest.approx([g[k] for k in keys], abs=1e-6)
    assert r["hip_stop_rad"] == pytest.approx(g["thigh_stop_rad"], abs=1e-6)
    assert r["standing_l0_m"] == pytest.approx(p["keyframe"]["standing_l0_m"], abs=1e-6)
    assert (r["hip_torque_max_nm"], r["wheel_torque_max_nm"]) == pytest.approx(
        (p["motor"]["hip"]["peak_torque_nm"], p["motor"]["wheel"]["peak_torque_nm"])
    )


def test_controller_balances_a_standing_frame() -> None:
    c = wheelleg.Controller()
    assert c.mode == "Disabled"
    torques, tel = c.step(standing_frame(), wheelleg.Command(), 0.002)
    assert torques.shape == (6,) and not torques.any()
    assert tel.shape == (len(wheelleg.TELEMETRY_NAMES),)
    for _ in range(50):
        torques, tel = c.step(standing_frame(), wheelleg.Command(enable=True), 0.002)
    assert c.mode == "Balance"
    assert c.mode == "Balance"
    t = dict(zip(wheelleg.TELEMETRY_NAMES, tel.tolist()))
    assert t["l0_m_l"] == pytest.approx(0.1803, abs=1e-3) and t["l0_m_r"] == pytest.approx(0.1803, abs=1e-3)
    assert abs(t["theta_rad_l"]) < 1e-5 and t["mode"] == 2
    # Both legs push up with about half the body weight (2.839 kg / 2 * 9.81 = 13.9 N).
    assert 10 < t["f_n_l"] < 20 and 10 < t["f_n_r"] < 20
    assert np.abs(torques[:4]).max() <= 12 and np.abs(torques[4:]).max() <= 6
    c.reset()
    assert c.mode == "Disabled"


def test_flat_path_equals_object_path() -> None:
    a, b = wheelleg.Controller(), wheelleg.Controller()
    f = standing_frame()
    cmd = wheelleg.Command(enable=True, speed_m_s=0.5)
    for _ in range(20):
        ta, tela = a.step(f, cmd, 0.002)
        tb, telb = b.step_flat(f.to_flat(), np.ones(7, dtype=bool), cmd, 0.002)
    np.testing.assert_array_equal(ta, tb)
    np.testing.assert_array_equal(tela, telb)
    assert len(wheelleg.SENSOR_LAYOUT) == f.to_flat().shape[0] == 28


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="hip_angle_rad must have 4 elements, got 3"):
        wheelleg.SensorFrame(hip_angle_rad=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="sensor vector must have 28 values, got 5"):
        wheelleg.Controller().step_flat(np.zeros(5, np.float32), np.ones(7, bool), wheelleg.Command(), 0.002)
    c = wheelleg.Controller()
    torques, tel = c.step(standing_frame(), wheelleg.Command(enable=True), -1.0)
    assert not torques.any()
    assert tel[wheelleg.TELEMETRY_NAMES.index("bad_input")] == 1
    f = wheelleg.SensorFrame(imu_quat_wxyz=[math.nan, 0, 0, 0])
    torques, tel = c.step(f, wheelleg.Command(enable=True, speed_m_s=math.inf), 0.002)
    assert np.isfinite(torques).all()
    assert tel[wheelleg.TELEMETRY_NAMES.index("bad_input")] == 1


def test_command_fields_round_trip() -> None:
    c = wheelleg.Command(enable=True, speed_m_s=1.0)
    c.yaw_rate_rad_s = 2.0
    assert (c.enable, c.speed_m_s, c.yaw_rate_rad_s, c.turn_compensation) == (True, 1.0, 2.0, True)
    assert "speed_m_s=1" in repr(c)
