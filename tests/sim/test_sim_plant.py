"""The plant (rust/sil) reports what the hardware would: motor frames, quantisation, IMU, latency, envelopes.

Each test runs the one plant through `Simulation` with a Python probe controller that
records the MuJoCo state at the sample instant: the readings it got are checked against
that truth. (The quantisers, latency line, envelope and codecs have Rust unit tests in
rust/sil without MuJoCo.)
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from sim_helpers import pose_sim, probed

import wheelleg
from wheelleg import model as wm
from wheelleg import motors
from wheelleg.sim import Simulation, ZeroController
from wheelleg.sim import plant as pl
from wheelleg.sim.plant import ImuNoise, RandomStreams

U16 = 65535.0
HIP_ANGLE_LSB_RAD = 8 * math.pi / U16
HIP_SPEED_LSB_RAD_S = 60.0 / U16
HIP_TORQUE_LSB_NM = 24.0 / U16
GEAR = 3591 / 187
WHEEL_ANGLE_LSB_RAD = 2 * math.pi / 8192 / GEAR
WHEEL_SPEED_LSB_RAD_S = 2 * math.pi / 60 / GEAR
WHEEL_TORQUE_LSB_NM = motors.C620_MAX_CURRENT_A / 16384 * motors.M3508_TORQUE_CONSTANT_NM_PER_A


def _frame_motors(frame) -> np.ndarray:
    """(3, 6) angle, velocity, torque of a PySensorFrame, MOTOR_JOINTS order."""
    return np.array(
        [
            frame.hip_angle_rad + frame.wheel_angle_rad,
            frame.hip_velocity_rad_s + frame.wheel_velocity_rad_s,
            frame.hip_torque_nm + frame.wheel_torque_nm,
        ]
    )


def test_layouts_come_from_the_plant_by_name():
    assert pl.MOTOR_JOINTS == ("left_hip_a", "left_hip_e", "right_hip_a", "right_hip_e", "left_wheel", "right_wheel")
    assert [n for n, _ in wheelleg._native.SENSOR_COLUMNS][:3] == ["motor_angle_rad", "motor_velocity_rad_s", "motor_torque_nm"]
    log = Simulation(plant="ideal", controller=ZeroController()).run(0.004)
    for name, width in wheelleg._native.TRUTH_COLUMNS:
        assert log[name].shape == ((2,) if width == 1 else (2, width)), name
    for name, width in wheelleg._native.SENSOR_COLUMNS:
        assert log["sensor_" + name].shape == (2, width), name


# -- motor frames -------------------------------------------------------------------------------
def test_motor_readings_decode_to_the_joint_state():
    sim, probe = probed(noise=False, latency=False)
    pose_sim(sim)
    sim.run(0.002)
    q, qd = probe.joint("qpos", 0), probe.joint("qvel", 0)
    rd = _frame_motors(probe.frames[0])
    # decode through the conventions table: q = sign·(reading − zero)
    q_dec = pl.MOTOR_SIGN * (rd[0] - pl.MOTOR_ZERO_RAD)
    qd_dec = pl.MOTOR_SIGN * rd[1]
    assert np.all(np.abs(q_dec[:4] - q[:4]) <= 0.5 * HIP_ANGLE_LSB_RAD + 1e-9)
    assert np.all(np.abs(q_dec[4:] - q[4:]) <= WHEEL_ANGLE_LSB_RAD + 1e-9)
    assert np.all(np.abs(qd_dec[:4] - np.clip(qd[:4], -30, 30)) <= 0.5 * HIP_SPEED_LSB_RAD_S + 1e-9)
    assert np.all(np.abs(qd_dec[4:] - qd[4:]) <= 0.5 * WHEEL_SPEED_LSB_RAD_S + 1e-9)
    # the right motors are mirrored and offset: their raw readings differ from q
    assert rd[0, 2] == pytest.approx(-q[2] + 0.3, abs=HIP_ANGLE_LSB_RAD)
    assert rd[0, 3] == pytest.approx(-q[3] - 0.3, abs=HIP_ANGLE_LSB_RAD)
    assert rd[0, 5] == pytest.approx(12.5, abs=WHEEL_ANGLE_LSB_RAD)
    # the wheel encoder truncates: the reading is at most one count behind
    assert 0.0 <= q[4] - q_dec[4] < WHEEL_ANGLE_LSB_RAD


def test_unquantised_readings_are_exact_and_torque_reads_what_was_applied():
    sim, probe = probed(noise=False, latency=False, quantise=False, torques_at=lambda k: [1.5, -2.0, 3.0, -4.0, 2.5, -1.25])
    pose_sim(sim)
    log = sim.run(0.004)
    q = probe.joint("qpos", 0)
    np.testing.assert_allclose(_frame_motors(probe.frames[0])[0], pl.MOTOR_SIGN * q + pl.MOTOR_ZERO_RAD, atol=1e-15)
    # period 1 reads the torque applied in period 0 (motor frame)
    np.testing.assert_allclose(_frame_motors(probe.frames[1])[2], log["torque_applied_nm"][0], atol=1e-15)


def test_hip_speed_saturates_at_the_cybergear_range():
    sim, probe = probed(noise=False)
    sim.data.qvel[sim.robot.dof_adr("left_hip_a")] = 45.0
    sim.run(0.002)
    assert probe.frames[0].hip_velocity_rad_s[0] == pytest.approx(30.0)


def test_frames_split_hips_and_wheels_and_are_fresh():
    sim, probe = probed()
    log = sim.run(0.002)
    f = probe.frames[0]
    assert f.hip_angle_rad == log["sensor_motor_angle_rad"][0, :4].tolist()
    assert f.wheel_velocity_rad_s == log["sensor_motor_velocity_rad_s"][0, 4:].tolist()
    assert f.fresh == [True] * 7


# -- IMU ----------------------------------------------------------------------------------------
def test_imu_at_rest_without_noise_reads_the_sensors():
    sim, probe = probed(noise=False, attitude="imu")
    sim.run(0.002)
    s, m = probe.sensordata[0], sim.model
    adr = {n: int(m.sensor_adr[m.sensor(n).id]) for n in ("imu_quat", "imu_gyro", "imu_acc")}
    f = probe.frames[0]
    np.testing.assert_array_equal(f.imu_accel_m_s2, s[adr["imu_acc"] : adr["imu_acc"] + 3])
    np.testing.assert_array_equal(f.imu_gyro_rad_s, s[adr["imu_gyro"] : adr["imu_gyro"] + 3])
    np.testing.assert_array_equal(f.imu_quat_wxyz, s[adr["imu_quat"] : adr["imu_quat"] + 4])


def test_imu_noise_statistics_and_seeded_bias():
    noise = ImuNoise()
    sim, probe = probed(noise=noise, seed=7, attitude="imu")  # the ideal attitude sensor model
    n = 5000  # spans more than one block of the noise stream
    sim.run(n * sim.period_s)
    m = sim.model
    ga, aa = (int(m.sensor_adr[m.sensor(k).id]) for k in ("imu_gyro", "imu_acc"))
    gyro = np.array([f.imu_gyro_rad_s for f in probe.frames]) - np.array([s[ga : ga + 3] for s in probe.sensordata])
    accel = np.array([f.imu_accel_m_s2 for f in probe.frames]) - np.array([s[aa : aa + 3] for s in probe.sensordata])
    bias = RandomStreams(7, noise).biases
    np.testing.assert_allclose(gyro.mean(0), bias[0:3], atol=4 * noise.gyro_std_rad_s / math.sqrt(n))
    np.testing.assert_allclose(accel.mean(0), bias[3:6], atol=4 * noise.accel_std_m_s2 / math.sqrt(n))
    np.testing.assert_allclose(gyro.std(0), noise.gyro_std_rad_s, rtol=0.05)
    np.testing.assert_allclose(accel.std(0), noise.accel_std_m_s2, rtol=0.05)
    quats = np.array([f.imu_quat_wxyz for f in probe.frames])
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-12)
    assert np.any(np.array(bias) != 0.0)
    assert RandomStreams(7, noise).biases == bias and RandomStreams(8, noise).biases != bias


def test_imu_follows_the_body_attitude_when_lying_at_rest():
    # the lying key, controller off: the robot settles on its rear bumper, nose up ~38 deg
    sim = Simulation(plant="ideal", controller=ZeroController(), noise=False, latency=False, attitude="imu")
    sim.reset("lying")
    log = sim.run(1.5)
    quat = log["truth_quat_wxyz"][-1]
    np.testing.assert_allclose(log["sensor_imu_quat_wxyz"][-1], quat, atol=1e-6)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    g_body = rot.reshape(3, 3).T @ np.array([0.0, 0.0, 9.81])
    np.testing.assert_allclose(log["sensor_imu_accel_m_s2"][-1], g_body, atol=0.02)
    assert g_body[0] > 5.0
    assert math.degrees(log["truth_phi_rad"][-1]) == pytest.approx(37.9, abs=1.0)
    np.testing.assert_allclose(log["sensor_imu_gyro_rad_s"][-1], 0.0, atol=1e-3)


def test_attitude_from_the_core_ahrs_tracks_truth_and_bad_sources_are_refused():
    """attitude="ahrs": the quaternion the controller sees is the core's filter on the noisy
    gyro and accelerometer (as on the robot); it stays within a degree of the truth here."""
    sim = Simulation(plant="ideal", seed=0, attitude="ahrs")
    sim.reset("standing")
    sim.set_command(enable=True, speed_m_s=0.5)
    log = sim.run(3.0)
    q = log["sensor_imu_quat_wxyz"]
    pitch_seen = -np.arcsin(np.clip(2 * (q[:, 0] * q[:, 2] - q[:, 3] * q[:, 1]), -1, 1))  # seed φ, nose up
    err_deg = np.degrees(np.abs(pitch_seen - log["truth_phi_rad"]))
    assert err_deg[log.time_s > 0.5].max() < 1.0, err_deg.max()
    # the filter's gyro-bias estimate is removed: the seen rate is not the raw noisy one
    imu = Simulation(plant="ideal", seed=0, attitude="imu")
    imu.set_command(enable=True, speed_m_s=0.5)
    raw = imu.run(3.0)["sensor_imu_gyro_rad_s"]
    assert not np.array_equal(raw[-100:], log["sensor_imu_gyro_rad_s"][-100:])
    with pytest.raises(ValueError, match="attitude must be one of"):
        Simulation(plant="ideal", attitude="magic")


def test_offline_device_holds_its_reading_and_clears_fresh():
    sim, probe = probed(noise=False)
    sim.run(0.002)
    first = _frame_motors(probe.frames[0])
    sim.set_imu_fault("freeze")
    sim.set_motor_offline(0)
    log = sim.run(0.02)
    assert log["sensor_fresh"][0].tolist() == [0, 1, 1, 1, 1, 1, 0]
    assert all(f.hip_angle_rad[0] == first[0, 0] for f in probe.frames[1:])
    assert all(f.imu_quat_wxyz == probe.frames[0].imu_quat_wxyz for f in probe.frames[1:])
    sim.set_imu_fault("none")
    sim.set_motor_offline(0, False)
    assert sim.run(0.004)["sensor_fresh"].min() == 1.0
    with pytest.raises(ValueError, match="motor must be"):
        sim.set_motor_offline(7)


# -- actuation ----------------------------------------------------------------------------------
def test_command_sign_and_quantisation():
    cmd = np.array([1.0, -2.0, 3.0, -4.0, 1.0, 1.0])
    sim, _ = probed(noise=False, latency=False, envelope=False, torques_at=lambda k: cmd if k == 0 else [np.nan, 0, 0, 0, np.inf, 0])
    log = sim.run(0.004)
    got = log["torque_applied_nm"]  # motor frame
    assert np.all(np.abs(got[0, :4] - cmd[:4]) <= 0.5 * HIP_TORQUE_LSB_NM + 1e-12)
    assert np.all(np.abs(got[0, 4:] - cmd[4:]) <= 0.5 * WHEEL_TORQUE_LSB_NM + 1e-12)
    assert np.all(np.isfinite(got[1])) and abs(got[1, 0]) < HIP_TORQUE_LSB_NM  # non-finite commands never reach the model
    np.testing.assert_array_equal(log["torque_cmd_nm"][0], cmd)


@pytest.mark.parametrize("periods", [0, 1, 2])
def test_latency_delays_commands_by_exactly_the_periods(periods):
    sim, _ = probed(noise=False, latency=periods, quantise=False, envelope=False, torques_at=lambda k: np.full(6, float(k + 1)))
    applied = sim.run(0.010)["torque_applied_nm"][:, 0]
    assert applied.tolist() == [0.0] * periods + [float(k + 1) for k in range(5 - periods)]
    with pytest.raises(ValueError, match="latency"):
        Simulation(plant="ideal", latency=-1)


def test_envelope_matches_motor_specs():
    rng = np.random.default_rng(4)
    tau = rng.uniform(-14, 14, (40, 6))
    sim, probe = probed(noise=False, latency=False, quantise=False, torques_at=lambda k: tau[k])
    pose_sim(sim)
    log = sim.run(40 * sim.period_s)
    for k in range(40):
        w = probe.joint("qvel", k)
        joint_tau = pl.MOTOR_SIGN * tau[k]
        want = [motors.ACTUATOR_MOTORS[j].limit(t, v) for j, t, v in zip(pl.MOTOR_JOINTS, joint_tau, w)]
        np.testing.assert_allclose(log["torque_applied_nm"][k] * pl.MOTOR_SIGN, want, atol=1e-12)


def test_envelope_cuts_motoring_torque_near_no_load_speed():
    sim, _ = probed(noise=False, latency=False, quantise=False, torques_at=lambda k: [12.0, -12.0, 0, 0, 6.0, 0])
    r = sim.robot
    sim.data.qvel[r.dof_adr("left_hip_a")] = 30.0  # above the CyberGear's corner speed
    sim.data.qvel[r.dof_adr("left_wheel")] = 50.0  # near the M3508's 50.5 rad/s no-load speed
    applied = sim.run(0.002)["torque_applied_nm"][0]
    hip_cap = motors.CYBERGEAR.max_motoring_torque_nm(30.0)
    assert applied[0] == pytest.approx(hip_cap) and hip_cap < 1.0
    assert applied[1] == -12.0  # left_hip_e at rest: full peak
    wheel_cap = motors.M3508.max_motoring_torque_nm(50.0)
    assert applied[4] == pytest.approx(wheel_cap) and wheel_cap < 1.5  # of the 6 N·m peak
    # braking against the motion: the full peak
    sim, _ = probed(noise=False, latency=False, quantise=False, torques_at=lambda k: [-12.0, 0, 0, 0, -6.0, 0])
    sim.data.qvel[r.dof_adr("left_hip_a")] = 30.0
    sim.data.qvel[r.dof_adr("left_wheel")] = 50.0
    applied = sim.run(0.002)["torque_applied_nm"][0]
    assert applied[0] == -12.0 and applied[4] == -6.0


def test_model_edits_before_the_first_step_reach_the_plant():
    """The plant works on the Simulation's own MjModel: an edit after construction is seen."""
    sim = Simulation(plant="ideal", controller=ZeroController(), noise=False)
    sim.model.opt.gravity[:] = 0.0
    log = sim.run(0.2)
    assert abs(log["truth_pos_m"][-1, 2] - log["truth_pos_m"][0, 2]) < 1e-3  # nothing falls without gravity
    assert wm.load("scene.xml").opt.gravity[2] < 0.0
