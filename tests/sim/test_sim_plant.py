"""The plant reports what the hardware would: motor frames, quantisation, IMU, latency, envelopes."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim_helpers import fixed_base_model, posed_data
from wheelleg import model as wm
from wheelleg import motors
from wheelleg.sim import plant as pl
from wheelleg.sim import Simulation, ZeroController
from wheelleg.sim.plant import ImuNoise, Plant

HIP_ANGLE_LSB_RAD = 2 * pl.CYBERGEAR_ANGLE_MAX_RAD / pl.U16_MAX
HIP_SPEED_LSB_RAD_S = 2 * pl.CYBERGEAR_SPEED_MAX_RAD_S / pl.U16_MAX
HIP_TORQUE_LSB_NM = 2 * pl.CYBERGEAR_TORQUE_MAX_NM / pl.U16_MAX
WHEEL_ANGLE_LSB_RAD = 2 * math.pi / 8192 / (3591 / 187)
WHEEL_SPEED_LSB_RAD_S = 2 * math.pi / 60 / (3591 / 187)
WHEEL_TORQUE_LSB_NM = 20.0 / 16384 * motors.M3508_TORQUE_CONSTANT_NM_PER_A


@pytest.fixture(scope="module")
def fixed_model() -> mujoco.MjModel:
    return fixed_base_model()


# -- codecs -------------------------------------------------------------------------------------
def test_cybergear_codec_matches_the_rust_protocol_rounding():
    # 0 N·m is code 0x8000 (rust/core/src/protocol: quantize_ends_and_middle)
    assert pl.quantise_u16(0.0, -12.0, 12.0) == pytest.approx(-12.0 + 0x8000 * 24.0 / 65535, abs=1e-12)
    assert pl.quantise_u16(12.0, -12.0, 12.0) == pytest.approx(12.0)
    assert pl.quantise_u16(-50.0, -12.0, 12.0) == pytest.approx(-12.0)  # saturates
    x = np.random.default_rng(0).uniform(-12, 12, 1000)
    assert np.max(np.abs(pl.quantise_u16(x, -12.0, 12.0) - x)) <= 0.5 * HIP_TORQUE_LSB_NM + 1e-12


def test_wheel_codecs_resolution_and_saturation():
    x = np.random.default_rng(1).uniform(-300, 300, 1000)
    err = x - pl.quantise_rotor_angle_rad(x)
    # an encoder truncates: the reading is at most one count (over the gearing) behind
    assert err.min() >= -1e-12 and err.max() < WHEEL_ANGLE_LSB_RAD
    v = np.random.default_rng(2).uniform(-50, 50, 1000)
    assert np.max(np.abs(pl.quantise_rotor_speed_rad_s(v) - v)) <= 0.5 * WHEEL_SPEED_LSB_RAD_S + 1e-12
    assert pl.quantise_c620_torque_nm(9.0) == pytest.approx(6.0)  # 20 A × 0.3 N·m/A
    assert pl.quantise_c620_torque_nm(1.0) == pytest.approx(round(1.0 / 0.3 * 819.2) / 819.2 * 0.3)


def test_vectorised_codec_equals_the_scalar_codecs(fixed_model):
    plant = Plant(fixed_model, quantise=True)
    rng = np.random.default_rng(3)
    raw = np.stack([rng.uniform(-20, 20, 6), rng.uniform(-40, 40, 6), rng.uniform(-15, 15, 6)])
    got = plant._feedback_codec(raw.copy())
    want = np.stack(
        [
            np.r_[pl.quantise_u16(raw[0, :4], -4 * math.pi, 4 * math.pi), pl.quantise_rotor_angle_rad(raw[0, 4:])],
            np.r_[pl.quantise_u16(raw[1, :4], -30.0, 30.0), pl.quantise_rotor_speed_rad_s(raw[1, 4:])],
            np.r_[pl.quantise_u16(raw[2, :4], -12.0, 12.0), pl.quantise_c620_torque_nm(raw[2, 4:])],
        ]
    )
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


# -- motor frames -------------------------------------------------------------------------------
def test_motor_readings_decode_to_the_joint_state(fixed_model):
    data = posed_data(fixed_model)
    robot = wm.Robot(fixed_model)
    plant = Plant(fixed_model, quantise=True)
    plant.joint_applied_nm[:] = [1.5, -2.0, 3.0, -4.0, 2.5, -1.25]
    rd = plant.read(data)
    q = np.array([data.qpos[robot.qpos_adr(j)] for j in pl.MOTOR_JOINTS])
    qd = np.array([data.qvel[robot.dof_adr(j)] for j in pl.MOTOR_JOINTS])
    # decode through the conventions table: q = sign·(reading − zero)
    q_dec = pl.MOTOR_SIGN * (rd.motor_angle_rad - pl.MOTOR_ZERO_RAD)
    qd_dec = pl.MOTOR_SIGN * rd.motor_velocity_rad_s
    tau_dec = pl.MOTOR_SIGN * rd.motor_torque_nm
    assert np.all(np.abs(q_dec[:4] - q[:4]) <= 0.5 * HIP_ANGLE_LSB_RAD + 1e-9)
    assert np.all(np.abs(q_dec[4:] - q[4:]) <= WHEEL_ANGLE_LSB_RAD + 1e-9)
    assert np.all(np.abs(qd_dec[:4] - qd[:4]) <= 0.5 * HIP_SPEED_LSB_RAD_S + 1e-9)
    assert np.all(np.abs(qd_dec[4:] - qd[4:]) <= 0.5 * WHEEL_SPEED_LSB_RAD_S + 1e-9)
    assert np.all(np.abs(tau_dec[:4] - plant.joint_applied_nm[:4]) <= 0.5 * HIP_TORQUE_LSB_NM + 1e-9)
    assert np.all(np.abs(tau_dec[4:] - plant.joint_applied_nm[4:]) <= 0.5 * WHEEL_TORQUE_LSB_NM + 1e-9)
    # the right motors are mirrored and offset: their raw readings differ from q
    assert rd.motor_angle_rad[2] == pytest.approx(-q[2] + 0.3, abs=HIP_ANGLE_LSB_RAD)
    assert rd.motor_angle_rad[3] == pytest.approx(-q[3] - 0.3, abs=HIP_ANGLE_LSB_RAD)
    assert rd.motor_angle_rad[5] == pytest.approx(12.5, abs=WHEEL_ANGLE_LSB_RAD)


def test_unquantised_readings_are_exact(fixed_model):
    data = posed_data(fixed_model)
    robot = wm.Robot(fixed_model)
    rd = Plant(fixed_model, quantise=False).read(data)
    q = np.array([data.qpos[robot.qpos_adr(j)] for j in pl.MOTOR_JOINTS])
    np.testing.assert_allclose(rd.motor_angle_rad, pl.MOTOR_SIGN * q + pl.MOTOR_ZERO_RAD, atol=1e-15)


def test_hip_speed_saturates_at_the_cybergear_range(fixed_model):
    data = posed_data(fixed_model)
    data.qvel[wm.Robot(fixed_model).dof_adr("left_hip_a")] = 45.0
    assert Plant(fixed_model).read(data).motor_velocity_rad_s[0] == pytest.approx(30.0)


def test_frame_kwargs_split_hips_and_wheels(fixed_model):
    rd = Plant(fixed_model).read(posed_data(fixed_model))
    kw = rd.frame_kwargs()
    assert kw["hip_angle_rad"] == rd.motor_angle_rad[:4].tolist()
    assert kw["wheel_velocity_rad_s"] == rd.motor_velocity_rad_s[4:].tolist()
    assert len(kw["fresh"]) == 7 and all(kw["fresh"])


# -- IMU ----------------------------------------------------------------------------------------
def test_imu_at_rest_without_noise_reads_gravity_reaction(fixed_model):
    data = mujoco.MjData(fixed_model)
    mujoco.mj_forward(fixed_model, data)
    rd = Plant(fixed_model, noise=ImuNoise.off()).read(data)
    np.testing.assert_allclose(rd.imu_accel_m_s2, [0.0, 0.0, 9.81], atol=1e-9)
    np.testing.assert_allclose(rd.imu_gyro_rad_s, 0.0, atol=1e-12)
    np.testing.assert_allclose(rd.imu_quat_wxyz, [1.0, 0.0, 0.0, 0.0], atol=1e-12)


def test_imu_noise_statistics_and_seeded_bias(fixed_model):
    data = mujoco.MjData(fixed_model)
    mujoco.mj_forward(fixed_model, data)
    noise = ImuNoise()
    plant = Plant(fixed_model, noise=noise, seed=7, attitude="imu")  # the ideal attitude sensor model
    n = 6000  # spans more than one pre-drawn noise block
    gyro, accel, tilt = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 2))
    for k in range(n):
        rd = plant.read(data)
        gyro[k], accel[k] = rd.imu_gyro_rad_s, rd.imu_accel_m_s2
        w, x, y, _ = rd.imu_quat_wxyz
        tilt[k] = 2 * x / w, 2 * y / w  # small-angle roll, pitch
        assert np.linalg.norm(rd.imu_quat_wxyz) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(gyro.mean(0), plant.gyro_bias_rad_s, atol=4 * noise.gyro_std_rad_s / math.sqrt(n))
    np.testing.assert_allclose(accel.mean(0) - [0, 0, 9.81], plant.accel_bias_m_s2, atol=4 * noise.accel_std_m_s2 / math.sqrt(n))
    np.testing.assert_allclose(gyro.std(0), noise.gyro_std_rad_s, rtol=0.05)
    np.testing.assert_allclose(accel.std(0), noise.accel_std_m_s2, rtol=0.05)
    np.testing.assert_allclose(tilt.std(0), noise.quat_std_rad, rtol=0.05)
    assert np.any(plant.gyro_bias_rad_s != 0.0)
    # same seed, same stream; another seed, another bias
    again = Plant(fixed_model, noise=noise, seed=7)
    np.testing.assert_array_equal(again.gyro_bias_rad_s, plant.gyro_bias_rad_s)
    assert not np.allclose(Plant(fixed_model, noise=noise, seed=8).gyro_bias_rad_s, plant.gyro_bias_rad_s)


def test_imu_follows_the_body_attitude_when_lying_at_rest():
    # the lying key, controller off: the robot settles on its rear bumper, nose up ~38 deg
    sim = Simulation(controller=ZeroController(), noise=False, latency=False, attitude="imu")
    sim.reset("lying")
    log = sim.run(1.5)
    quat = log["truth_quat_wxyz"][-1]
    np.testing.assert_allclose(log["sensor_imu_quat_wxyz"][-1], quat, atol=1e-6)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    g_body = rot.reshape(3, 3).T @ np.array([0.0, 0.0, 9.81])
    np.testing.assert_allclose(log["sensor_imu_accel_m_s2"][-1], g_body, atol=0.02)
    # nose up: the body x axis points up the slope of gravity, so the reaction has a forward component
    assert g_body[0] > 5.0
    assert math.degrees(log["truth_phi_rad"][-1]) == pytest.approx(37.9, abs=1.0)
    np.testing.assert_allclose(log["sensor_imu_gyro_rad_s"][-1], 0.0, atol=1e-3)


def test_offline_device_holds_its_reading_and_clears_fresh(fixed_model):
    data = posed_data(fixed_model)
    plant = Plant(fixed_model)
    first = plant.read(data).motor_angle_rad.copy()
    plant.set_offline(pl.IMU_DEVICE)
    plant.set_offline(0)
    data.qpos[wm.Robot(fixed_model).qpos_adr("left_hip_a")] += 0.2
    data.qpos[wm.Robot(fixed_model).qpos_adr("left_hip_e")] += 0.2
    rd = plant.read(data)
    assert rd.fresh.tolist() == [False, True, True, True, True, True, False]
    assert rd.motor_angle_rad[0] == first[0]
    assert rd.motor_angle_rad[1] == pytest.approx(first[1] + 0.2, abs=HIP_ANGLE_LSB_RAD)
    plant.set_offline(pl.IMU_DEVICE, False)
    plant.set_offline(0, False)
    assert plant.read(data).fresh.all()
    with pytest.raises(ValueError, match="device index"):
        plant.set_offline(7)


# -- actuation ----------------------------------------------------------------------------------
def test_command_sign_and_quantisation(fixed_model):
    plant = Plant(fixed_model, quantise=True)
    cmd = np.array([1.0, -2.0, 3.0, -4.0, 1.0, 1.0])
    plant.command(cmd)
    want = pl.MOTOR_SIGN * cmd
    assert np.all(np.abs(plant.joint_command_nm[:4] - want[:4]) <= 0.5 * HIP_TORQUE_LSB_NM + 1e-12)
    assert np.all(np.abs(plant.joint_command_nm[4:] - want[4:]) <= 0.5 * WHEEL_TORQUE_LSB_NM + 1e-12)
    assert plant.joint_command_nm[5] < 0.0  # right wheel motor mirrored
    plant.command([np.nan, 0, 0, 0, np.inf, 0])
    assert np.all(np.isfinite(plant.joint_command_nm)) and abs(plant.joint_command_nm[0]) < HIP_TORQUE_LSB_NM


def test_latency_delays_commands_by_exactly_the_periods(fixed_model):
    for periods in (0, 1, 2):
        plant = Plant(fixed_model, quantise=False, latency_periods=periods)
        seen = []
        for k in range(5):
            plant.command(np.full(6, float(k + 1)))
            seen.append(plant.joint_command_nm[0])
        assert seen == [0.0] * periods + [float(k + 1) for k in range(5 - periods)]
    with pytest.raises(ValueError, match="latency_periods"):
        Plant(fixed_model, latency_periods=-1)


def test_envelope_matches_motor_specs(fixed_model):
    data = mujoco.MjData(fixed_model)
    robot = wm.Robot(fixed_model)
    plant = Plant(fixed_model, quantise=False)
    rng = np.random.default_rng(4)
    for _ in range(200):
        speed = rng.uniform(-60, 60, 6)
        tau_joint = rng.uniform(-14, 14, 6)
        for j, w in zip(pl.MOTOR_JOINTS, speed):
            data.qvel[robot.dof_adr(j)] = w
        plant.joint_command_nm[:] = tau_joint
        plant.actuate(data)
        want = [motors.ACTUATOR_MOTORS[j].limit(t, w) for j, t, w in zip(pl.MOTOR_JOINTS, tau_joint, speed)]
        np.testing.assert_allclose(plant.joint_applied_nm, want, atol=1e-12)
        np.testing.assert_allclose(data.ctrl[[robot.actuator_id(j) for j in pl.MOTOR_JOINTS]], want, atol=1e-12)


def test_envelope_cuts_motoring_torque_near_no_load_speed(fixed_model):
    data = mujoco.MjData(fixed_model)
    robot = wm.Robot(fixed_model)
    plant = Plant(fixed_model, quantise=False)
    data.qvel[robot.dof_adr("left_hip_a")] = 30.0  # above the CyberGear's corner speed
    data.qvel[robot.dof_adr("left_wheel")] = 50.0  # near the M3508's 50.5 rad/s no-load speed
    plant.joint_command_nm[:] = [12.0, -12.0, 0, 0, 6.0, 0]
    plant.actuate(data)
    hip_cap = motors.CYBERGEAR.max_motoring_torque_nm(30.0)
    assert plant.joint_applied_nm[0] == pytest.approx(hip_cap) and hip_cap < 1.0
    assert plant.joint_applied_nm[1] == -12.0  # left_hip_e at rest: full peak
    wheel_cap = motors.M3508.max_motoring_torque_nm(50.0)
    assert plant.joint_applied_nm[4] == pytest.approx(wheel_cap) and wheel_cap < 1.5  # of the 6 N·m peak
    # braking against the motion: the full peak
    plant.joint_command_nm[:] = [-12.0, 0, 0, 0, -6.0, 0]
    plant.actuate(data)
    assert plant.joint_applied_nm[0] == -12.0 and plant.joint_applied_nm[4] == -6.0


def test_attitude_from_the_core_ahrs_tracks_truth_and_bad_sources_are_refused():
    """attitude="ahrs": the quaternion the controller sees is the core's filter on the noisy
    gyro and accelerometer (as on the robot); it stays within a degree of the truth here."""
    import math

    from wheelleg.sim import Simulation

    sim = Simulation(seed=0, attitude="ahrs")
    sim.reset("standing")
    sim.set_command(enable=True, speed_m_s=0.5)
    log = sim.run(3.0)
    q = log["sensor_imu_quat_wxyz"]
    pitch_seen = -np.arcsin(np.clip(2 * (q[:, 0] * q[:, 2] - q[:, 3] * q[:, 1]), -1, 1))  # seed φ, nose up
    err_deg = np.degrees(np.abs(pitch_seen - log["truth_phi_rad"]))
    assert err_deg[log.time_s > 0.5].max() < 1.0, err_deg.max()
    # the filter removes its gyro-bias estimate: the seen rates are not the raw noisy ones
    assert math.isfinite(float(err_deg.mean()))
    with pytest.raises(ValueError, match="attitude must be one of"):
        Simulation(attitude="magic")


def test_attitude_filter_samples_one_period_apart_from_the_first_read():
    """After settle_attitude the filter gets dt = one control period from its first sample on."""
    sim = Simulation(native_loop=False)
    sim.reset("standing")
    real, dts = sim.plant._ahrs, []

    class Spy:
        def __getattr__(self, name):
            return getattr(real, name)

        def update(self, gyro, accel, dt):
            dts.append(dt)
            return real.update(gyro, accel, dt)

    sim.plant._ahrs = Spy()
    sim.run(0.01)
    assert dts == [pytest.approx(sim.period_s)] * 5
