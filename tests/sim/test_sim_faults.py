"""Issue 7 in the SIL: codec-routed bus, CAN frame loss, device faults, remote-driven commands, fault metrics."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
from sim_helpers import pose_sim, probed, synthetic_log

import wheelleg
from wheelleg.sim import Simulation, ZeroController, load_scenario
from wheelleg.sim import plant as pl
from wheelleg.sim.metrics import METRICS
from wheelleg.sim.scenario import ScenarioError

GEAR = 3591 / 187
HIP_LSB = np.array([8 * math.pi, 60.0, 24.0]) / 65535.0  # angle rad, speed rad/s, torque N·m
WHEEL_LSB = np.array([2 * math.pi / 8192 / GEAR, 2 * math.pi / 60 / GEAR, 20.0 / 16384 * 0.3])
F32_SLACK = 1e-5  # the codecs compute in f32


def _motors(frame) -> np.ndarray:
    return np.array(
        [
            frame.hip_angle_rad + frame.wheel_angle_rad,
            frame.hip_velocity_rad_s + frame.wheel_velocity_rad_s,
            frame.hip_torque_nm + frame.wheel_torque_nm,
        ]
    )


# -- codec routing --------------------------------------------------------------------------------
def test_codec_feedback_equals_the_ideal_path_within_the_codecs_quantisation():
    tau = [1.5, -2.0, 3.0, -4.0, 2.5, -1.25]
    frames = {}
    for bus, quantise in (("ideal", False), ("codec", True)):
        sim, probe = probed(bus=bus, quantise=quantise, noise=False, latency=False, envelope=False, torques_at=lambda k: tau)
        pose_sim(sim, seed=5)
        log = sim.run(0.004)
        frames[bus] = _motors(probe.frames[0])  # the posed state
        frames[bus][2] = _motors(probe.frames[1])[2] - log["torque_applied_nm"][0]  # torque: period 0's, read in period 1
        frames[bus][2] += np.array(tau)  # (ideal: exactly tau)
        assert log["sensor_fresh"].min() == 1.0
    err = np.abs(frames["codec"] - frames["ideal"])
    assert np.all(err[:, :4] <= 0.5 * HIP_LSB[:, None] + F32_SLACK), err[:, :4]
    assert np.all(err[:, 4:] <= 1.0 * WHEEL_LSB[:, None] + F32_SLACK), err[:, 4:]
    assert frames["codec"][0, 5] == pytest.approx(frames["ideal"][0, 5], abs=WHEEL_LSB[0] + F32_SLACK)


def test_codec_wheel_odometer_tracks_many_turns_from_the_single_turn_rotor_angle():
    # the wheels spun up and free in the air (controller off, gravity off): 0.1 rad of output
    # per period = 0.3 rotor turns, below the odometer's half-turn limit
    sim, probe = probed(bus="codec", noise=False)
    sim.model.opt.gravity[:] = 0.0
    r = sim.robot
    sim.data.qpos[r.qpos_adr("root") + 2] += 0.3  # clear of the floor
    sim.data.qvel[r.dof_adr("left_wheel")] = 50.0
    sim.data.qvel[r.dof_adr("right_wheel")] = -40.0
    sim.run(0.8)
    angle = np.array([_motors(f)[0, 4:] for f in probe.frames])
    truth = np.array([pl.MOTOR_SIGN[4:] * probe.joint("qpos", k)[4:] for k in range(len(probe.frames))])
    assert np.abs(truth[-1] - truth[0]).min() > 25.0  # several output turns, ~80 rotor turns
    assert np.max(np.abs(angle - truth)) <= 1.5 * WHEEL_LSB[0] + F32_SLACK


def test_codec_commands_apply_what_the_motor_decodes():
    tau = [3.3, -11.9, 0.004, 7.77, 5.5, -2.345]
    applied = {}
    for bus, quantise in (("ideal", False), ("codec", True)):
        sim, _ = probed(bus=bus, quantise=quantise, noise=False, latency=False, envelope=False,
                        torques_at=lambda k: tau if k == 0 else [20.0, -20.0, 0.0, 0.0, 9.0, -9.0])  # fmt: skip
        applied[bus] = sim.run(0.004)["torque_applied_nm"]
    err = np.abs(applied["codec"][0] - applied["ideal"][0])
    assert np.all(err[:4] <= 0.5 * HIP_LSB[2] + F32_SLACK)
    assert np.all(err[4:] <= 0.5 * WHEEL_LSB[2] + F32_SLACK)
    # beyond what the fields carry: the hips saturate at ±12 N·m, the wheels at ±20 A × 0.3 N·m/A
    np.testing.assert_allclose(applied["codec"][1], [12.0, -12.0, 0.0, 0.0, 6.0, -6.0], atol=2e-4)


# -- CAN frame loss -------------------------------------------------------------------------------
def test_feedback_loss_rate_is_the_probability_within_3_sigma():
    sim = Simulation(plant="ideal", controller=ZeroController(), bus="codec", seed=4)
    sim.set_can_loss(0.2, "both")
    n = 10_000
    stale = sim.run(n * sim.period_s)["sensor_fresh"] == 0.0
    frac = stale.mean(axis=0)
    sigma = math.sqrt(0.2 * 0.8 / n)
    assert np.all(np.abs(frac[:6] - 0.2) <= 3 * sigma), frac
    assert frac[6] == 0.0  # the IMU is on SPI, not CAN
    # independent per frame: two motors lost together at p², not p
    both = np.mean(stale[:, 0] & stale[:, 4])
    assert abs(both - 0.04) <= 3 * math.sqrt(0.04 * 0.96 / n)
    lost = np.array(sim.plant.frames_lost)
    assert np.all(np.abs(lost / n - 0.2) <= 3 * sigma), lost


def test_loss_on_one_bus_only_and_a_lost_frame_holds_the_last_value():
    sim, probe = probed(bus="codec", noise=False, latency=False, envelope=False,
                        torques_at=lambda k: [1.0, 1.0, 1.0, 1.0, 2.0, 2.0] if k == 0 else [-1.0, -1.0, -1.0, -1.0, -3.0, -3.0])  # fmt: skip
    log0 = sim.run(0.002)
    sim.set_can_loss(1.0, "can1")  # wheels only
    log = sim.run(0.004)
    np.testing.assert_array_equal(log["sensor_fresh"][0], [1] * 4 + [0, 0, 1])
    held = [_motors(f)[:, 4:] for f in probe.frames]
    np.testing.assert_array_equal(held[1], held[0])
    np.testing.assert_array_equal(held[2], held[0])
    assert not np.array_equal(_motors(probe.frames[2])[:, :4], _motors(probe.frames[0])[:, :4])  # the hips still report
    # command frames: the C620 frame is lost, the wheels keep the last current they received
    np.testing.assert_allclose(log0["torque_applied_nm"][0], [1, 1, 1, 1, 2, 2], atol=1e-3)
    np.testing.assert_allclose(log["torque_applied_nm"][-1], [-1, -1, -1, -1, 2, 2], atol=1e-3)
    # two periods with can1 lost: each lost both wheel feedback frames and the C620 command frame
    assert sim.plant.frames_lost == [0, 0, 0, 0, 2, 2] + [0, 0, 0, 0, 2]
    with pytest.raises(ValueError, match="bus must be"):
        sim.set_can_loss(0.1, "can3")
    with pytest.raises(ValueError, match="probability"):
        sim.set_can_loss(1.5)


def test_lost_commands_survive_the_latency_line_without_nan():
    sim, _ = probed(noise=False, latency=1, envelope=False, torques_at=lambda k: np.full(6, float(k + 1)))
    applied = [sim.run(0.002)["torque_applied_nm"][0]]  # period 0 sends 1.0
    sim.set_can_loss(1.0)
    applied.append(sim.run(0.002)["torque_applied_nm"][0])  # 2.0 is lost, queued behind 1.0
    sim.set_can_loss(0.0)
    applied += list(sim.run(0.004)["torque_applied_nm"])  # 3.0, 4.0 sent
    applied = np.array(applied)
    assert np.all(np.isfinite(applied))
    np.testing.assert_allclose(applied[1], 1.0, atol=1e-3)
    np.testing.assert_allclose(applied[2], 1.0, atol=1e-3)  # the lost frame: keep 1.0
    np.testing.assert_allclose(applied[3], 3.0, atol=1e-3)


# -- device faults --------------------------------------------------------------------------------
def test_offline_motor_sends_nothing_and_applies_no_torque():
    sim, _ = probed(bus="codec", envelope=False, torques_at=lambda k: np.ones(6))
    sim.set_motor_offline("right_wheel")
    log = sim.run(0.01)
    assert np.all(log["sensor_fresh"][:, 5] == 0.0) and np.all(log["sensor_fresh"][:, :5] == 1.0)
    assert np.all(log["torque_applied_nm"][:, 5] == 0.0)
    assert log["torque_applied_nm"][-1, 4] == pytest.approx(1.0, abs=1e-3)
    assert np.all(log["fault_injected"] == 1 << 5)
    sim.set_motor_offline("right_wheel", False)
    log = sim.run(0.004)
    assert log["sensor_fresh"].min() == 1.0
    assert log["torque_applied_nm"][-1, 5] == pytest.approx(1.0, abs=1e-3)  # powered again: the next command
    with pytest.raises(ValueError, match="left_hip_a"):
        sim.set_motor_offline("left_knee")


# -- the remote -----------------------------------------------------------------------------------
def test_remote_events_become_dbus_bytes_then_the_mappers_command():
    sim = Simulation(plant="ideal", controller=ZeroController(), command_source="remote")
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
    sim = Simulation(plant="ideal", controller=ZeroController(), command_source="remote")
    for bad in ({"right_y": 1.5}, {"switch_left": "centre"}, {"keys": ["W", "Enter"]}, {"throttle": 0.1}):
        with pytest.raises(ValueError):
            sim.set_remote(**bad)
    with pytest.raises(ValueError, match="remote"):
        Simulation(plant="ideal", controller=ZeroController()).set_remote_online(False)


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
        "[[remote]]\nt_s = 0.1\nright_y = 1.0": "remote",  # no command_source = "remote"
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
        sim = Simulation(plant="ideal", bus=bus)
        sim.set_command(enable=True)
        log = sim.run(1.5)
        figures[bus] = (log["truth_phi_rad"][-250:], log["tel_mode"][-1])
    assert figures["codec"][1] == figures["ideal"][1] == 2.0  # Balance
    assert np.max(np.abs(figures["codec"][0] - figures["ideal"][0])) < math.radians(0.05)
