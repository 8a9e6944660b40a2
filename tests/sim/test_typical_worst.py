"""The typical-worst scenarios (s40*, issue #15): each runs the s40 manoeuvre (drive, a turn while
driving, stop, a push) with one imperfection at its typical-worst value on top of the typical plant.
Here: each file moves only its own imperfection's keys past the typical values, and its criteria
catch deliberately broken controllers (knobs of `wheelleg.Controller`, as in test_mutants.py)."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

import wheelleg
from wheelleg.sim import load_scenario, run_scenario, scenario_paths
from wheelleg.sim.plant_model import PlantModel
from wheelleg.sim.variant import RobotVariant

TYPICAL_WORST = [p for p in scenario_paths() if p.name.startswith("s40")]


def test_there_is_one_typical_worst_scenario_per_imperfection():
    assert len(TYPICAL_WORST) == 11
    typical, nominal = PlantModel.typical(), RobotVariant()
    for path in TYPICAL_WORST:
        doc = tomllib.loads(path.read_text())
        sc = load_scenario(path)
        moved = {f.name for f in dataclasses.fields(sc.plant_model) if getattr(sc.plant_model, f.name) != getattr(typical, f.name)}
        robot = sc.robot.to_dict() if sc.robot is not None else {}
        own = set(doc.get("plant", {})) | set(doc.get("robot", {}))
        assert moved | set(robot) | ({"control_hz"} if sc.control_hz != 500.0 else set()) == own, path.name
        assert own, f"{path.name} sets no imperfection"
        assert sc.duration_s <= 10.0, path.name  # CI time
        assert sc.robot is None or sc.robot != nominal


@pytest.mark.parametrize(
    ("scenario", "knobs", "criterion"),
    [
        # no anti-split: the legs scissor in the turn and a wheel unloads (an off-ground false positive)
        ("s40h_worst_jitter", {"split_gain_scale": 0.0}, "off-ground false positives"),
        ("s40a_worst_current_loop", {"split_gain_scale": 0.0}, "off-ground false positives"),
        # the support model's mass 20 % low adds to the readings' 10 % gain error (0.144)
        ("s40b_worst_torque_reading", {"support_mass_scale": 0.8},
         "F_N RMS error / static load, standing and driving (0.083-0.084; typical parts 0.042)"),
        ("s40b_worst_torque_reading", {"liftoff_n": 10.0}, "off-ground false positives"),
    ],
)  # fmt: skip
def test_a_broken_controller_fails_a_typical_worst_scenario(scenario, knobs, criterion):
    sc = load_scenario(scenario)
    assert any(c.label == criterion for c in sc.criteria)
    result = run_scenario(sc, seed=0, controller=wheelleg.Controller(**knobs))
    assert criterion in {f.label for f in result.failures}, [f"{f.label}={f.value_text()}" for f in result.figures]


def test_every_hip_every_period_at_1_khz_fails_the_can_scenario():
    # s40j runs the firmware's 1 kHz schedule (hips in turns); the schedule the firmware does
    # not run, every hip every period, overloads CAN2 and the robot falls
    sc = load_scenario("s40j_can_over_capacity")
    every = dataclasses.replace(sc, plant_model=dataclasses.replace(sc.plant_model, can_hip_divider=1))
    result = run_scenario(every, seed=0)
    failed = {f.label for f in result.failures}
    assert {"no fall", "CAN2 load, measured"} <= failed, [f"{f.label}={f.value_text()}" for f in result.figures]
