"""The battery, winding temperature, backlash, jitter and CAN-timing models (wheelleg.sim.plant_model, rust/sil
battery.rs, thermal.rs, actuator.rs, timing.rs) from Python: each key validated with its name and value, each
model's effect in the Log's plant_* columns and readings, the presets."""

from __future__ import annotations

import numpy as np
import pytest
from sim_helpers import ScriptedController

from wheelleg.sim import ScenarioError, load_scenario
from wheelleg.sim.plant_model import TYPICAL, PlantModel, PlantModelError
from wheelleg.sim.simulation import Simulation, ZeroController

BASE = 'description = "x"\nscene = "scene.xml"\nduration_s = 1.0\n[[criterion]]\nmetric = "fell"\nop = "=="\nthreshold = false\n'


@pytest.mark.parametrize(
    ("table", "key", "value"),
    [
        ({"battery_open_circuit_v": 30.0}, "battery_open_circuit_v", "30.0"),
        ({"battery_resistance_ohm": -0.1}, "battery_resistance_ohm", "-0.1"),
        ({"battery_open_circuit_v": 24.0, "battery_voltage_scale": 0.9}, "battery_voltage_scale", "0.9"),
        ({"hip_winding_start_c": 95.0}, "hip_winding_start_c", "95.0"),
        ({"hip_backlash_rad": 0.2}, "hip_backlash_rad", "0.2"),
        ({"control_jitter_s": 0.01}, "control_jitter_s", "0.01"),
        ({"imu_sample_jitter_s": -1e-4}, "imu_sample_jitter_s", "-0.0001"),
        ({"can_timing": 1}, "can_timing", "1"),
    ],
)
def test_bad_part_model_keys_are_named(table, key, value):
    with pytest.raises(PlantModelError, match=rf"PlantModel: {key} = {value}: "):
        PlantModel.from_dict(table)


def test_presets_and_the_scenario_plant_table(tmp_path):
    assert PlantModel.preset("ideal").ideal and PlantModel.preset("typical") == PlantModel(**TYPICAL)
    with pytest.raises(PlantModelError, match=r"PlantModel: preset = 'real': must be one of ideal, typical"):
        Simulation(plant="real")
    f = tmp_path / "p.toml"
    f.write_text(BASE + '[plant]\npreset = "typical"\nhip_backlash_rad = 0.01\n')
    sc = load_scenario(f)
    assert sc.plant_model.hip_backlash_rad == 0.01 and sc.plant_model.can_timing and sc.plant_model.latency_s == TYPICAL["latency_s"]
    f.write_text(BASE + '[plant]\npreset = "typical"\nlatency_periods = 2\n')
    assert load_scenario(f).plant_model.latency_s is None  # whole periods asked for
    for extra, match in (
        ('[plant]\npreset = "real"\n', r"plant.preset: must be one of ideal, typical \(got 'real'\)"),
        ("[plant]\ncan_timing = 1\n", r"plant.can_timing: must be true or false .*\(got 1\)"),
        ("[plant]\nbattery_open_circuit_v = 24.0\nbattery_voltage_scale = 0.9\n", r"plant.battery_voltage_scale: the battery model"),
    ):
        f.write_text(BASE + extra)
        with pytest.raises(ScenarioError, match=rf"{f}: {match}"):
            load_scenario(f)


def _run(plant, duration_s=0.5, **kw):
    # one model at a time on the ideal plant (None: the ideal plant itself)
    plant = "ideal" if plant is None else {"preset": "ideal", **plant} if isinstance(plant, dict) else plant
    sim = Simulation(plant=plant, **kw)
    sim.set_command(enable=True)
    return sim, sim.run(duration_s)


def test_the_battery_sags_under_the_motors_summed_current():
    sim = Simulation(plant={"preset": "ideal", "battery_open_circuit_v": 24.0, "battery_resistance_ohm": 0.5})
    sim.set_command(enable=True, speed_m_s=1.5)  # accelerating: the wheels draw
    log = sim.run(1.0)
    v, i = log["plant_battery_voltage_v"], log["plant_battery_current_a"]
    ocv = 24.0  # 1 s at a few amperes drains nothing visible of 4.5 A·h
    assert np.allclose(v, ocv - 0.5 * i, atol=2e-3)
    assert np.max(i) > 0.5 and np.min(v) < 23.75, (np.max(i), np.min(v))
    # each motor's current is its torque over its torque constant
    hip_i = log["plant_motor_current_a"][:, :4]
    assert np.max(np.abs(hip_i)) > 0.5
    _, ideal = _run(None)
    assert np.all(np.isnan(ideal["plant_battery_voltage_v"]))


def test_a_hot_hip_faults_at_its_limit_and_stops_driving():
    sim, log = _run({"hip_winding_start_c": 79.99}, 1.0, bus="codec")
    hot = log["plant_hip_over_temperature"]
    assert hot[0].sum() == 0 and np.all(hot[-1] == 1.0)
    k = int(np.argmax(hot[:, 0] > 0))
    assert log["plant_hip_temperature_c"][k, 0] >= 80.0
    assert np.all(log["torque_applied_nm"][k + 1 :, 0] == 0.0)  # the faulted motor stops driving


def test_a_wheel_motor_at_the_c620_limit_is_cut_and_reports_its_temperature():
    # (the heating to the limit under current: rust/sil/tests/plant.rs; a balancing robot's wheels
    # draw too little current to heat measurably in a second)
    _, log = _run({"wheel_winding_start_c": 125.0}, 0.3, bus="codec", controller=ZeroController(), noise=False)
    hot, temp = log["plant_wheel_over_temperature"], log["plant_wheel_temperature_c"]
    assert hot.shape == (len(log["time_s"]), 2) and np.all(hot == 1.0) and np.all(temp <= 125.0) and np.all(temp > 124.9)
    assert np.all(log["plant_hip_temperature_c"] != log["plant_hip_temperature_c"])  # NaN: no hip model asked for
    _, cold = _run({"wheel_winding_start_c": 25.0}, 0.3, bus="codec", controller=ScriptedController(lambda k: np.full(6, 1.0)))
    _, cut = _run({"wheel_winding_start_c": 125.0}, 0.3, bus="codec", controller=ScriptedController(lambda k: np.full(6, 1.0)))
    assert np.all(cut["torque_applied_nm"][:, 4:] == 0.0) and np.all(cold["torque_applied_nm"][3:12, 4:] != 0.0)
    assert np.all(cut["torque_applied_nm"][3:12, :4] != 0.0)  # the hips drive on


def test_backlash_puts_play_between_the_encoder_and_the_joint():
    _, free = _run({"hip_backlash_rad": 0.02}, 0.3, controller=ZeroController(), noise=False)
    _, rigid = _run(None, 0.3, controller=ZeroController(), noise=False)
    # no torque: the motor side sits where it started, the joint falls away inside the play
    d = free["sensor_motor_angle_rad"][:, :4] - rigid["sensor_motor_angle_rad"][:, :4]
    assert np.all(np.abs(d) <= 0.01 + 2e-3) and np.max(np.abs(d)) > 1e-3


def test_the_can_buses_report_their_load_and_drop_past_capacity():
    sim, log = _run({"can_timing": True})
    assert sim.plant.bus_load == pytest.approx([0.3375, 0.64], abs=0.005)
    assert log["plant_can_load"][-1] == pytest.approx([0.3375, 0.64], abs=0.005)
    assert sum(sim.plant.frames_dropped) == 0 and sim.plant.hip_divider == 1
    # 1 kHz on the firmware's schedule: the hips take turns, each fresh every other period
    fast, flog = _run({"can_timing": True}, 0.3, control_hz=1000.0)
    assert fast.plant.hip_divider == 2 and sum(fast.plant.frames_dropped) == 0
    assert fast.plant.bus_load == pytest.approx([0.405, 0.64], abs=0.005)
    assert np.mean(flog["sensor_fresh"][2:, :4]) == 0.5 and np.all(flog["sensor_fresh"][:, 4:])
    # every hip every period: 128 % of CAN2, frames drop
    every, elog = _run({"can_timing": True, "can_hip_divider": 1}, 0.3, control_hz=1000.0)
    assert every.plant.bus_load[1] > 0.95 and sum(every.plant.frames_dropped[:4]) > 100
    assert np.mean(elog["sensor_fresh"][:, :4]) < 0.9
    # the frames' expected stuff bits instead of the worst case: 15 % less bus time
    avg, _ = _run({"can_timing": True, "can_expected_stuffing": True})
    assert avg.plant.bus_load == pytest.approx([0.3375 * 114.27 / 135.0, 0.64 * 134.93 / 160.0], abs=0.005)


def test_imu_sample_jitter_reads_between_the_ticks():
    _, ideal = _run(None, 0.3, controller=ZeroController(), noise=False, attitude="imu")
    _, late = _run({"imu_sample_jitter_s": 0.002}, 0.3, controller=ZeroController(), noise=False, attitude="imu")
    g, g0 = late["sensor_imu_gyro_rad_s"][1:, 1], ideal["sensor_imu_gyro_rad_s"][:, 1]
    lo, hi = np.minimum(g0[:-1], g0[1:]), np.maximum(g0[:-1], g0[1:])
    assert np.all((g >= lo - 1e-12) & (g <= hi + 1e-12)) and not np.allclose(g, g0[1:])
