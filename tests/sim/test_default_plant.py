"""The realistic plant is the default (issue #15's done-when): every shipped scenario runs on the typical real
parts unless it names another preset; on s03 the hip torque reading differs from the applied torque by a modelled
error of at least 3 % RMS, and the applied torque is not a pure delay of the command — against the ideal preset,
where both are the bus quantisation only."""

from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest

from wheelleg.sim import load_scenario, run_scenario, scenario_paths
from wheelleg.sim.plant_model import PlantModel


def test_every_shipped_scenario_runs_on_the_typical_parts():
    typical = PlantModel.typical()
    for path in scenario_paths():
        pm = load_scenario(path).plant_model
        assert not pm.ideal, path
        # a scenario may set its own keys over the preset (the s40 files: their one imperfection at its
        # typical-worst value); every other key is the typical value
        own = set(tomllib.loads(path.read_text()).get("plant", {}))
        moved = {f.name for f in dataclasses.fields(pm) if getattr(pm, f.name) != getattr(typical, f.name)}
        assert moved <= own | ({"latency_s"} if "latency_periods" in own else set()), (path, moved - own)


@pytest.fixture(scope="module")
def s03_logs():
    typical = run_scenario("s03_drive", seed=0)
    sc = load_scenario("s03_drive")
    ideal = run_scenario(dataclasses.replace(sc, plant_model=PlantModel.preset("ideal")), seed=0)
    return typical.log, ideal.log


def _reading_error(log) -> float:
    """RMS of (hip torque read at k+1 − torque applied at k) over the RMS applied torque."""
    read, applied = log["sensor_motor_torque_nm"][1:, :4], log["torque_applied_nm"][:-1, :4]
    return float(np.sqrt(np.mean((read - applied) ** 2)) / np.sqrt(np.mean(applied**2)))


def _closest_delay_gap(log) -> float:
    """The smallest, over delays of 0–3 periods, of the largest |applied − delayed command| of the hips, N·m."""
    cmd, applied = log["torque_cmd_nm"][:, :4], log["torque_applied_nm"][:, :4]
    return min(float(np.max(np.abs(applied[d:] - cmd[: len(cmd) - d]))) for d in range(4))


def test_the_default_hip_torque_reading_carries_a_modelled_error(s03_logs):
    typical, ideal = s03_logs
    err, err0 = _reading_error(typical), _reading_error(ideal)
    print(f"s03 hip torque reading vs applied, RMS: typical {err:.2%}, ideal {err0:.3%}")
    assert err >= 0.03
    assert err0 < 0.005  # the ideal plant: the 16-bit field only


def test_the_default_applied_torque_is_not_a_pure_delay_of_the_command(s03_logs):
    typical, ideal = s03_logs
    gap, gap0 = _closest_delay_gap(typical), _closest_delay_gap(ideal)
    print(f"s03 applied vs the closest pure delay of the command, max |gap|: typical {gap:.3f} N·m, ideal {gap0:.5f} N·m")
    assert gap > 0.05
    assert gap0 < 1e-3
    # the modelled parts are in the log
    assert np.all(np.isfinite(typical["plant_battery_voltage_v"])) and np.all(np.isnan(ideal["plant_battery_voltage_v"]))
    assert typical["plant_can_load"][-1] == pytest.approx([0.3375, 0.64], abs=0.01)
