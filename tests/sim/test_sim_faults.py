"""Issue 7 in the SIL: codec-routed bus, CAN frame loss, device faults, remote-driven commands, fault metrics."""

from __future__ import annotations

import math
import textwrap

import mujoco
import numpy as np
import pytest

import wheelleg
from sim_helpers import fixed_base_model, posed_data, synthetic_log
from wheelleg import model as wm
from wheelleg.sim import Simulation, ZeroController, load_scenario
from wheelleg.sim import plant as pl
from wheelleg.sim.metrics import METRICS
from wheelleg.sim.plant import Plant
from wheelleg.sim.scenario import ScenarioError


HIP_LSB = np.array([8 * math.pi, 60.0, 24.0]) / pl.U16_MAX  # angle rad, speed rad/s, torque N·m
WHEEL_LSB = np.array([2 * math.pi / 8192 / pl.M3508_GEAR_RATIO, 2 * math.pi / 60 / pl.M3508_GEAR_RATIO, 20.0 / 16384 * 0.3])
F32_SLACK = 1e-5  # the codecs compute in f32


@pytest.fixture(scope="module")
def fixed_model() -> mujoco.MjModel:
    return fixed_base_model()


def _readings(plant: Plant, data: mujoco.MjData) -> np.ndarray:
    rd = plant.read(data)
    return np.stack([rd.motor_angle_rad, rd.motor_velocity_rad_s, rd.motor_torque_nm]).copy()


# -- codec routing --------------------------------------------------------------------------------
def test_codec_feedback_equals_the_ideal_path_within_the_codecs_quantisation(fixed_model):
    data = posed_data(fixed_model, seed=5)
    ideal = Plant(fixed_model, quantise=False)
    codec = Plant(fixed_model, bus="codec")
    applied = [1.5, -2.0, 3.0, -4.0, 2.5, -1.25]
    ideal.joint_applied_nm[:] = applied
    codec.joint_applied_nm[:] = applied
    exact = _readings(ideal, data)
    got = _readings(codec, data)
    err = np.abs(got - exact)
    assert np.all(err[:, :4] <= 0.5 * HIP_LSB[:, None] + F32_SLACK), err[:, :4]
    assert np.all(err[:, 4:] <= 0.5 * WHEEL_LSB[:, None] + F32_SLACK), err[:, 4:]
    assert got[0, 5] == pytest.approx(12.5, abs=WHEEL_LSB[0])  # right wheel mirrored: −q
    assert codec.readings.fresh.all()


def test_codec_wheel_odometer_tracks_many_turns_from_the_single_turn_rotor_angle(fixed_model):
    data = posed_data(fixed_model, seed=5)
    robot = wm.Robot(fixed_model)
    codec = Plant(fixed_model, bus="codec")
    adr = [robot.qpos_adr("left_wheel"), robot.qpos_adr("right_wheel")]
    worst = 0.0
    for k in range(400):  # 0.12 rad of output per period = 0.37 rotor turns: below the half-turn limit
        data.qpos[adr[0]] = 37.123 + 0.12 * k
        data.qpos[adr[1]] = -12.5 - 0.09 * k
        angle = _readings(codec, data)[0, 4:]
        truth = pl.MOTOR_SIGN[4:] * np.array([data.qpos[a] for a in adr])
        worst = max(worst, float(np.max(np.abs(angle - truth))))
    assert 0.12 * 399 > 45.0  # more than 7 output turns, 130 rotor turns
    assert worst <= 1.5 * WHEEL_LSB[0] + F32_SLACK, worst


def test_codec_commands_apply_what_the_motor_decodes(fixed_model):
    codec = Plant(fixed_model, bus="codec")
    ideal = Plant(fixed_model, quantise=False)
    tau = [3.3, -11.9, 0.004, 7.77, 5.5, -2.345]
    codec.command(tau)
    ideal.command(tau)
    err = np.abs(codec.joint_command_nm - ideal.joint_command_nm)
    assert np.all(err[:4] <= 0.5 * HIP_LSB[2] + F32_SLACK)
    assert np.all(err[4:] <= 0.5 * WHEEL_LSB[2] + F32_SLACK)
    # beyond what the fields carry: the hips saturate at ±12 N·m, the wheels at ±20 A × 0.3 N·m/A
    codec.command([20.0, -20.0, 0.0, 0.0, 9.0, -9.0])
    np.testing.assert_allclose(codec.joint_command_nm, pl.MOTOR_SIGN * [12.0, -12.0, 0.0, 0.0, 6.0, -6.0], atol=2e-4)


# -- CAN frame loss -------------------------------------------------------------------------------
def test_feedback_loss_rate_is_the_probability_within_3_sigma(fixed_model):
    data = posed_data(fixed_model, seed=5)
    plant = Plant(fixed_model, bus="codec", seed=4)
    plant.set_can_loss(0.2, "both")
    n = 10_000
    stale = np.zeros((n, pl.N_DEVICES), dtype=bool)
    for k in range(n):
        stale[k] = ~plant.read(data).fresh
    frac = stale.mean(axis=0)
    sigma = math.sqrt(0.2 * 0.8 / n)
    assert np.all(np.abs(frac[:6] - 0.2) <= 3 * sigma), frac
    assert frac[6] == 0.0  # the IMU is on SPI, not CAN
    # independent per frame: two motors lost together at p², not p
    both = np.mean(stale[:, 0] & stale[:, 4])
    assert abs(both - 0.04) <= 3 * math.sqrt(0.04 * 0.96 / n)


def test_loss_on_one_bus_only_and_a_lost_frame_holds_the_last_value(fixed_model):
    data = posed_data(fixed_model, seed=5)
    robot = wm.Robot(fixed_model)
    plant = Plant(fixed_model, bus="codec")
    before = _readings(plant, data)
    plant.set_can_loss(1.0, "can1")  # wheels only
    data.qvel[robot.dof_adr("left_wheel")] += 5.0
    data.qvel[robot.dof_adr("left_hip_a")] += 5.0
    after = _readings(plant, data)
    np.testing.assert_array_equal(plant.readings.fresh, [True] * 4 + [False, False, True])
    np.testing.assert_array_equal(after[:, 4:], before[:, 4:])  # held
    assert after[1, 0] == pytest.approx(before[1, 0] + 5.0, abs=HIP_LSB[1])
    # command frames: the C620 frame is lost, the wheels keep the last current they received
    plant.set_can_loss(0.0)
    plant.read(data)
    plant.command([1.0, 1.0, 1.0, 1.0, 2.0, 2.0])
    plant.set_can_loss(1.0, "can1")
    plant.read(data)
    plant.command([-1.0, -1.0, -1.0, -1.0, -3.0, -3.0])
    np.testing.assert_allclose(plant.joint_command_nm, pl.MOTOR_SIGN * [-1, -1, -1, -1, 2, 2], atol=1e-3)
    # two periods with can1 lost: each lost both wheel feedback frames and the C620 command frame
    assert plant.frames_lost.tolist() == [0, 0, 0, 0, 2, 2] + [0, 0, 0, 0, 2]


def test_lost_commands_survive_the_latency_line_without_nan(fixed_model):
    data = posed_data(fixed_model, seed=5)
    plant = Plant(fixed_model, latency_periods=1)
    plant.read(data)
    plant.command([1.0] * 6)
    plant.set_can_loss(1.0)
    plant.read(data)
    plant.command([2.0] * 6)  # lost, and queued behind the 1.0 frame
    plant.set_can_loss(0.0)
    plant.read(data)
    plant.command([3.0] * 6)
    np.testing.assert_allclose(plant.joint_command_nm, pl.MOTOR_SIGN * 1.0, atol=1e-3)  # the lost frame: keep 1.0
    plant.command([4.0] * 6)
    np.testing.assert_allclose(plant.joint_command_nm, pl.MOTOR_SIGN * 3.0, atol=1e-3)


# -- device faults --------------------------------------------------------------------------------
def test_offline_motor_sends_nothing_and_applies_no_torque():
    sim = Simulation(controller=ZeroController(), bus="codec")
    sim.set_motor_offline("right_wheel")
    sim.plant.read(sim.data)
    assert sim.plant.readings.fresh.tolist() == [True] * 5 + [False, True]
    sim.plant.command([1.0] * 6)
    sim.plant.command([1.0] * 6)  # one period of latency
    assert sim.plant.joint_command_nm[5] == 0.0 and sim.plant.joint_command_nm[4] == pytest.approx(1.0, abs=1e-3)
    log = sim.run(0.01)
    assert np.all(log["sensor_fresh"][:, 5] == 0.0) and np.all(log["sensor_fresh"][:, :5] == 1.0)
    assert np.all(log["fault_injected"] == 1 << 5)
    sim.set_motor_offline("right_wheel", False)
    assert sim.run(0.004)["sensor_fresh"].min() == 1.0
    with pytest.raises(ValueError, match="left_hip_a"):
        sim.set_motor_offline("left_knee")


def test_imu_freeze_is_not_fresh_and_imu_stuck_is_fresh_with_constant_values():
    sim = Simulation(controller=ZeroController())  # noisy IMU: live samples never repeat
    live = sim.run(0.01)["sensor_imu_gyro_rad_s"]
    assert np.all(np.abs(np.diff(live, axis=0)) > 0.0)
    for kind, fresh in (("freeze", 0.0), ("stuck", 1.0)):
        sim.set_imu_fault(kind)
        log = sim.run(0.02)
        assert np.all(log["sensor_fresh"][:, 6] == fresh), kind
        for name in ("sensor_imu_quat_wxyz", "sensor_imu_gyro_rad_s", "sensor_imu_accel_m_s2"):
            assert np.all(log[name] == log[name][0]), (kind, name)
        sim.set_imu_fault("none")
        assert np.all(np.diff(sim.run(0.01)["sensor_imu_gyro_rad_s"], axis=0) != 0.0)


# -- the remote -----------------------------------------------------------------------------------
def test_remote_events_become_dbus_bytes_then_the_mappers_command():
    sim = Simulation(controller=ZeroController(), command_source="remote")
    with pytest.raises(ValueError, match="remote"):
        sim.set_command(enable=True)
    log = sim.run(0.1)  # S2 down from the start: armed, disabled
    assert np.all(log["cmd_enable"] == 0.0) and np.all(log["remote_link"] == 0.0)
    sim.set_remote(switch_right="middle", right_y=1.0, right_x=1.0)
    log = sim.run(0.1)
    on = np.flatnonzero(log["cmd_enable"] > 0.5)
    assert on.size and log.time_s[on[0]] - 0.1 <= 0.014 + 1e-9  # with the next DBUS frame
    assert log["cmd_speed_m_s"][-1] == pytest.approx(1.5, abs=1e-3)
    assert log["cmd_yaw_rate_rad_s"][-1] == pytest.approx(-3.0, abs=1e-3)  # stick right = turn right
    sim.set_remote(right_x=0.0, right_y=0.0, switch_left="down", left_y=1.0)
    log = sim.run(0.3)
    # the leg length integrates at 0.2 m/s at full deflection (after the ≤ 14 ms frame delay), from 0.18 m
    assert log["cmd_leg_length_m"][-1] - log["cmd_leg_length_m"][0] == pytest.approx(0.2 * 0.3, abs=0.2 * 0.016)
    sim.set_remote(left_y=0.0, keys=["W"])
    assert sim.run(0.05)["cmd_speed_m_s"][-1] == pytest.approx(1.5, abs=1e-3)
    sim.set_remote(keys=[])
    sim.set_remote_online(False)
    log = sim.run(2.2)
    link = log["remote_link"]
    t_hold = log.time_s[np.flatnonzero(link == 1.0)[0]] - log.time_s[0]
    t_release = log.time_s[np.flatnonzero(link == 2.0)[0]] - log.time_s[0]
    assert 0.036 <= t_hold <= 0.052  # 50 ms after the last frame (sent up to 14 ms before the drop)
    assert t_release - t_hold == pytest.approx(2.0, abs=0.003)
    assert log["cmd_enable"][-1] == 0.0 and np.all(log["fault_injected"] == 1 << 7)


def test_remote_validation():
    sim = Simulation(controller=ZeroController(), command_source="remote")
    for bad in ({"right_y": 1.5}, {"switch_left": "centre"}, {"keys": ["W", "Enter"]}, {"throttle": 0.1}):
        with pytest.raises(ValueError):
            sim.set_remote(**bad)
    with pytest.raises(ValueError, match="remote"):
        Simulation(controller=ZeroController()).set_remote_online(False)


# -- scenario format ------------------------------------------------------------------------------
def _write(tmp_path, body: str):
    p = tmp_path / "case.toml"
    p.write_text('description = "t"\nscene = "scene.xml"\nduration_s = 2.0\n' + textwrap.dedent(body)
                 + '\n[[criterion]]\nmetric = "fell"\nop = "=="\nthreshold = false\n')  # fmt: skip
    return p


def test_scenario_fault_keys_parse_and_bad_ones_name_the_key(tmp_path):
    sc = load_scenario(_write(tmp_path, """
        bus = "codec"
        command_source = "remote"
        [[remote]]
        t_s = 0.1
        switch_right = "middle"
        keys = ["Shift"]
        [[disturbance]]
        kind = "can_loss"
        probability = 0.2
        bus = "can2"
        [[disturbance]]
        kind = "remote_drop"
        t_s = 1.0
        duration_s = 0.5
    """))  # fmt: skip
    assert sc.bus == "codec" and sc.command_source == "remote"
    assert sc.remotes[0].fields == {"switch_right": "middle", "keys": ["Shift"]}
    loss, drop = sc.disturbances
    assert (loss.kind, loss.probability, loss.can_bus, loss.t_s) == ("can_loss", 0.2, "can2", 0.0)
    assert (drop.t_s, drop.duration_s) == (1.0, 0.5)
    bad = {
        'bus = "fast"': "bus",
        '[[remote]]\nt_s = 0.1\nright_y = 1.0': "remote",  # no command_source = "remote"
        '[[disturbance]]\nkind = "motor_offline"\nt_s = 1.0\nduration_s = 0.5\ndevice = "left_knee"': "device",
        '[[disturbance]]\nkind = "can_loss"\nprobability = 1.5': "probability",
        '[[disturbance]]\nkind = "remote_drop"\nt_s = 1.0\nduration_s = 0.5': "remote_drop",
        'command_source = "remote"\n[[command]]\nt_s = 0.0\nenable = true': "command",
    }
    for body, key in bad.items():
        with pytest.raises(ScenarioError, match=key):
            load_scenario(_write(tmp_path, body))


# -- metrics --------------------------------------------------------------------------------------
def test_fault_metrics_on_a_synthetic_log():
    t = np.arange(0.0, 1.0, 0.002)
    n = len(t)
    mode = np.where(t < 0.52, 2.0, 4.0)
    mask = np.where(t >= 0.52, float(1 << 4 | 1 << 6), 0.0)
    fresh = np.ones((n, 7))
    fresh[250:255, 0] = 0.0  # 5 periods
    fresh[300:302, 0] = 0.0
    log = synthetic_log(
        t,
        tel_mode=mode,
        tel_offline_mask=mask,
        sensor_fresh=fresh,
        remote_link=np.where(t > 0.7, 1.0, 0.0),
        truth_wheel_forward_vel_m_s=np.tile(np.where(t > 0.6, 0.6, 0.0)[:, None], (1, 2)),
        torque_applied_nm=np.zeros((n, 6)),
    )
    r = wheelleg.ROBOT["wheel_radius_m"]
    assert METRICS["fault_reaction_s"](log, 0.4, 1.0, fault_t_s=0.5) == pytest.approx(0.02)
    assert METRICS["fault_reaction_s"](log, 0.0, 0.5) == math.inf
    assert METRICS["offline_reported"](log, 0.0, 1.0, device="left_wheel") == 1.0
    assert METRICS["offline_reported"](log, 0.0, 1.0, device="imu") == 1.0
    assert METRICS["offline_reported"](log, 0.0, 1.0, device="right_wheel") == 0.0
    assert METRICS["offline_reported"](log, 0.0, 0.5, device="left_wheel") == 0.0
    assert METRICS["offline_reported"](log, 0.0, 1.0, device="remote") == 1.0
    assert METRICS["mode_seen"](log, 0.0, 0.5, mode="Fault") == 0.0
    assert METRICS["mode_at_end"](log, 0.0, 1.0, mode="Fault") == 1.0
    assert METRICS["max_wheel_speed_rad_s"](log, 0.0, 1.0) == pytest.approx(0.6 / r)
    assert METRICS["stale_frac"](log, 0.0, 1.0, device="left_hip_a") == pytest.approx(7 / n)
    assert METRICS["longest_stale_s"](log, 0.0, 1.0, device="left_hip_a") == pytest.approx(0.010)
    assert METRICS["max_applied_torque_nm"](log, 0.0, 1.0) == 0.0


def test_the_codec_bus_drives_the_robot_like_the_ideal_one():
    figures = {}
    for bus in ("ideal", "codec"):
        sim = Simulation(bus=bus)
        sim.set_command(enable=True)
        log = sim.run(1.5)
        figures[bus] = (log["truth_phi_rad"][-250:], log["tel_mode"][-1])
    assert figures["codec"][1] == figures["ideal"][1] == 2.0  # Balance
    assert np.max(np.abs(figures["codec"][0] - figures["ideal"][0])) < math.radians(0.05)
