"""The plant's imperfection models (wheelleg.sim.plant_model, rust/sil): every key validated with its name and
value, reaching the Rust plant from a scenario's [plant] table and from Simulation(plant=...), and each model's
effect seen in the Log (applied vs reported torque, encoder angle, IMU vectors, latency at physics-step
resolution). Simulation's default (plant=None) is the ideal plant, bit for bit; scenarios default to the typical
preset."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from wheelleg.sim import ScenarioError, load_scenario
from wheelleg.sim.plant import RandomStreams
from wheelleg.sim.plant_model import PlantModel, PlantModelError
from wheelleg.sim.simulation import Simulation, ZeroController
from wheelleg.sim.variant import VariantError

BASE = 'description = "x"\nscene = "scene.xml"\nduration_s = 1.0\n[[criterion]]\nmetric = "fell"\nop = "=="\nthreshold = false\n'


@pytest.mark.parametrize(
    ("table", "key", "value"),
    [
        ({"hip_current_tau_s": -0.001}, "hip_current_tau_s", "-0.001"),
        ({"hip_strength": 3.0}, "hip_strength", "3.0"),
        ({"hip_torque_reading_gain": "high"}, "hip_torque_reading_gain", "'high'"),
        ({"latency_s": 0.5}, "latency_s", "0.5"),
        ({"hip_encoder_offset_rad": [0.0, 0.0]}, "hip_encoder_offset_rad", r"\[0.0, 0.0\]"),
        ({"imu_misalignment_rad": [0.0, 1.0, 0.0]}, r"imu_misalignment_rad\[1\]", "1.0"),
        ({"gyro_bias_walk": 0.1}, "gyro_bias_walk", "0.1"),
    ],
)
def test_bad_plant_model_keys_are_named(table, key, value):
    with pytest.raises(PlantModelError, match=rf"PlantModel: {key} = {value}: "):
        PlantModel.from_dict(table)


def test_scenario_plant_table_takes_the_models_and_names_file_key_and_value(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text(BASE + "[plant]\nhip_current_tau_s = 0.0005\nlatency_s = 0.003\nhip_encoder_offset_rad = [0.01, 0.0, 0.0, -0.02]\n")
    sc = load_scenario(good)
    # the table's keys over the default preset (the typical parts)
    want = dataclasses.replace(
        PlantModel.typical(), hip_current_tau_s=0.0005, latency_s=0.003, hip_encoder_offset_rad=(0.01, 0.0, 0.0, -0.02)
    )
    assert sc.plant_model == want
    assert load_scenario("s03_drive").plant_model == PlantModel.typical()
    good.write_text(BASE + '[plant]\npreset = "ideal"\nhip_current_tau_s = 0.0005\n')
    assert load_scenario(good).plant_model == PlantModel(hip_current_tau_s=0.0005)
    for extra, match in (
        ("[plant]\nhip_strength = 0.1\n", r"plant.hip_strength: must be a number in \[0.5, 1.5\].*\(got 0.1\)"),
        ("[plant]\nimu_misalignment_rad = 0.02\n", r"plant.imu_misalignment_rad: must be 3 numbers, each in \[-0.2, 0.2\].*\(got 0.02\)"),
        ("[plant]\nlatency_s = 0.003\nlatency_periods = 2\n", r"plant.latency_s: latency_s replaces latency_periods"),
        ("[plant]\nlatency_ms = 3\n", r"plant.latency_ms: unknown plant key"),
    ):
        bad = tmp_path / "bad.toml"
        bad.write_text(BASE + extra)
        with pytest.raises(ScenarioError, match=rf"{bad}: {match}"):
            load_scenario(bad)


def _balance(plant: dict | None, duration_s: float = 1.0, **kw) -> dict[str, np.ndarray]:
    # one model at a time on the ideal plant (None: the ideal plant itself)
    plant = "ideal" if plant is None else {"preset": "ideal", **plant} if isinstance(plant, dict) else plant
    sim = Simulation(plant=plant, **kw)
    sim.set_command(enable=True)
    log = sim.run(duration_s)
    keys = ("torque_cmd_nm", "torque_applied_nm", "sensor_motor_torque_nm", "sensor_motor_angle_rad", "truth_pos_m", "tel_support_n_l")
    return {k: log[k] for k in keys}


def test_the_torque_reading_is_an_estimate_and_the_log_keeps_both():
    gain, offset = 0.9, 0.05
    for plant, expect in ((None, (1.0, 0.0)), ({"hip_torque_reading_gain": gain, "hip_torque_reading_offset_nm": offset}, (gain, offset))):
        log = _balance(plant)
        applied, read = log["torque_applied_nm"][:-1, :4], log["sensor_motor_torque_nm"][1:, :4]
        # the next period reads what was applied, through the estimate (and the 16-bit field)
        assert np.max(np.abs(read - (expect[0] * applied + expect[1]))) < 2e-3, plant
    # the controller's support-force estimate (from the hip torque readings) carries the error
    err = log["tel_support_n_l"] - _balance(None)["tel_support_n_l"]
    assert np.sqrt(np.mean(err[100:] ** 2)) > 0.5, err


def test_the_current_loop_makes_the_applied_torque_more_than_a_delayed_command():
    ideal = _balance(None)
    shaped = _balance({"hip_current_tau_s": 0.0005, "hip_strength": 0.9})
    for log, lo, hi in ((ideal, 0.0, 1e-3), (shaped, 0.02, np.inf)):
        # latency one period: what acts at period k is the command of period k - 1 (quantised)
        gap = np.max(np.abs(log["torque_applied_nm"][1:, :4] - log["torque_cmd_nm"][:-1, :4]))
        assert lo <= gap < hi, gap


def test_latency_as_a_time_at_physics_step_resolution():
    one_period = _balance(None, 0.5)
    as_time = _balance({"latency_s": 0.002}, 0.5)  # 2 ms = one 2 ms control period
    assert all(np.array_equal(one_period[k], as_time[k]) for k in one_period)
    three_ms = _balance({"latency_s": 0.0025}, 0.5)  # rounds up to 3 physics steps
    assert not np.array_equal(one_period["truth_pos_m"], three_ms["truth_pos_m"])
    assert Simulation(plant={"latency_s": 0.0025}).latency_periods == 0


def _open_loop(plant: dict | None, duration_s: float = 0.3):
    """No feedback (the robot falls the same way whatever the sensors say): readings differ only by the models."""
    # one model at a time on the ideal plant (None: the ideal plant itself)
    plant = "ideal" if plant is None else {"preset": "ideal", **plant} if isinstance(plant, dict) else plant
    sim = Simulation(plant=plant, controller=ZeroController(), noise=False, attitude="imu", seed=3)
    return sim, sim.run(duration_s)


def test_encoder_offsets_and_imu_misalignment_and_scale_are_in_the_readings():
    _, ideal = _open_loop(None)
    offsets = [0.01, -0.02, 0.03, 0.0]
    plant = {"hip_encoder_offset_rad": offsets, "imu_misalignment_rad": [0.0, 0.02, 0.0], "gyro_scale_error": 0.05}
    _, log = _open_loop(plant)
    assert np.array_equal(log["truth_pos_m"], ideal["truth_pos_m"])
    d = log["sensor_motor_angle_rad"][:, :4] - ideal["sensor_motor_angle_rad"][:, :4]
    assert np.allclose(d, offsets, atol=2e-3)  # the CyberGear's 16-bit angle field
    # a sensor pitched by 0.02 rad about y sees a_x' = a_x cos θ − a_z sin θ
    a, a0 = log["sensor_imu_accel_m_s2"], ideal["sensor_imu_accel_m_s2"]
    th = 0.02
    assert np.allclose(a[:, 0], a0[:, 0] * np.cos(th) - a0[:, 2] * np.sin(th), atol=1e-9)
    g, g0 = log["sensor_imu_gyro_rad_s"][:, 1], ideal["sensor_imu_gyro_rad_s"][:, 1]
    assert np.allclose(g, 1.05 * g0, atol=1e-9)


def test_imu_bias_random_walk_follows_its_seeded_stream():
    walk = {"gyro_bias_walk_rad_s_sqrt_s": 0.01, "accel_bias_walk_m_s2_sqrt_s": 0.1}
    _, ideal = _open_loop(None)
    sim, log = _open_loop(walk)
    n = len(log["time_s"])
    steps = RandomStreams(3, sim.noise, (0.01, 0.1), sim.period_s).imu_walk_block()[:n]
    bias = np.cumsum(steps, axis=0)
    assert np.allclose(log["sensor_imu_gyro_rad_s"] - ideal["sensor_imu_gyro_rad_s"], bias[:, :3], atol=1e-12)
    assert np.allclose(log["sensor_imu_accel_m_s2"] - ideal["sensor_imu_accel_m_s2"], bias[:, 3:], atol=1e-12)
    # σ·√t after t: the scale is per √s
    assert 0.1 * np.sqrt(0.3) / 10 < np.max(np.abs(bias[-1, 3:])) < 0.1 * np.sqrt(0.3) * 5


def test_a_sagging_battery_narrows_the_envelopes_in_the_plant():
    ideal = Simulation(plant="ideal").plant.envelopes
    sag = Simulation(plant={"preset": "ideal", "battery_voltage_scale": 22.0 / 24.0}).plant.envelopes
    for e, s in zip(ideal, sag):
        assert s[:2] == e[:2] and s[2] == pytest.approx(e[2] * 22.0 / 24.0, rel=1e-12)


def test_the_default_plant_is_the_typical_one_and_ideal_is_asked_for():
    assert Simulation().plant_model == PlantModel.typical()
    assert Simulation(plant=PlantModel()).plant_model.ideal
    a, b = _balance(None, 0.3), _balance(PlantModel(), 0.3)  # type: ignore[arg-type]
    assert all(np.array_equal(a[k], b[k]) for k in a)
    # a dict reads as a scenario's [plant] table: the typical preset unless it names one
    over = Simulation(plant={"hip_backlash_rad": 0.01}).plant_model
    assert over == dataclasses.replace(PlantModel.typical(), hip_backlash_rad=0.01)
    assert Simulation(plant={"preset": "ideal", "hip_backlash_rad": 0.01}).plant_model == PlantModel(hip_backlash_rad=0.01)
    with pytest.raises(PlantModelError, match=r"PlantModel: hip_strength = 2.0: must be a number in \[0.5, 1.5\]"):
        Simulation(plant={"hip_strength": 2.0})
    with pytest.raises(PlantModelError, match=r"preset = 'real': must be one of ideal, typical"):
        Simulation(plant={"preset": "real"})
    with pytest.raises(PlantModelError, match=r"hip_strenght = 1.0: unknown plant model key"):
        Simulation(plant={"hip_strenght": 1.0})
    # whole periods of latency replace the preset's time, as latency_periods does in a scenario
    two = Simulation(latency=2)
    assert two.latency_periods == 2 and two.plant_model.latency_s is None and two.plant_model.can_timing
    with pytest.raises(PlantModelError, match=r"latency_s = 0.003: replaces the latency in whole periods"):
        Simulation(latency=2, plant={"latency_s": 0.003})


def test_simulation_and_a_scenario_build_the_same_plant_and_robot(tmp_path):
    table = {"hip_backlash_rad": 0.0175, "latency_s": 0.006, "wheel_winding_start_c": 120.0}
    robot = {"hip_friction_nm": 0.2, "body_mass_scale": 1.1}
    f = tmp_path / "same.toml"
    plant_lines = "".join(f"{k} = {v}\n" for k, v in table.items())
    robot_lines = "".join(f"{k} = {v}\n" for k, v in robot.items())
    f.write_text(BASE + "[plant]\n" + plant_lines + "[robot]\n" + robot_lines)
    sc = load_scenario(f)
    sim = Simulation(plant=table, robot=robot)
    assert sim.plant_model == sc.plant_model and sim.variant == sc.robot
    # and the same errors, naming the key and the value
    f.write_text(BASE + "[robot]\nhip_friction_nm = -1.0\n")
    with pytest.raises(ScenarioError, match=r"robot.hip_friction_nm: must be a number in \[0, 12\].*\(got -1.0\)"):
        load_scenario(f)
    with pytest.raises(VariantError, match=r"hip_friction_nm = -1.0: must be a number in \[0, 12\]"):
        Simulation(robot={"hip_friction_nm": -1.0})
