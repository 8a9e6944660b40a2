"""The floor friction a stand-up needs, per run (wheelleg.sim.rise_bound; README Limits, stand-up bullet).

A run of s01 measures its own robot's rise bound (floor μ − d/h lying, `rise_friction_margin`); on a floor
below it the stand-up's criteria (below_rise_bound = "recorded") are recorded, not judged, and the campaign
report counts those runs apart. A floor above the bound keeps every criterion judged.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from wheelleg import cli
from wheelleg.campaign import run_campaign
from wheelleg.campaign.results import ResultsDir
from wheelleg.sim import ScenarioError, load_scenario, run_scenario
from wheelleg.sim.rise_bound import lying_lean
from wheelleg.sim.scenario import RISE_MARGIN_METRIC, beyond_rise_bound
from wheelleg.sim.variant import RobotVariant, load_variant

ROOT = Path(__file__).resolve().parents[2]
STAND_UP = "s01_stand_up"


GAVE_UP = "stand-up ended (stood or gave up)"


def _stand_up_labels() -> set[str]:
    return {c.label for c in load_scenario(STAND_UP).criteria if c.below_rise_bound == "recorded"}


def _run(floor_mu: float):
    sc = load_scenario(STAND_UP)
    return run_scenario(dataclasses.replace(sc, robot=RobotVariant(floor_friction=floor_mu)))


def test_s01_marks_its_stand_up_criteria_and_keeps_the_false_positives_judged():
    labels = _stand_up_labels()
    assert {"balanced within 1.5 s", "standing from 1.5 s on", "pitch overshoot"} <= labels
    assert "off-ground false positives" not in labels
    assert {c.label for c in load_scenario(STAND_UP).criteria if c.below_rise_bound == "only"} == {GAVE_UP}


def test_a_robot_on_a_floor_below_its_rise_bound_is_recorded_not_judged():
    """μ 0.3 under the nominal robot's d/h (0.44): its stand-up criteria become figures; the measured margin
    is the floor's μ minus the statics' d/h of the same robot."""
    result = _run(0.3)
    lean = lying_lean(load_variant("scene.xml", RobotVariant(floor_friction=0.3)))
    by_label = {f.label: f for f in result.figures}
    margin = next(f for f in result.figures if f.check.metric == RISE_MARGIN_METRIC)
    assert margin.value == pytest.approx(0.3 - lean.d_over_h, abs=1e-9) and margin.value < 0
    assert lean.floor_mu == pytest.approx(0.3)
    for label in _stand_up_labels():
        assert by_label[label].passed is None, f"{label}: judged on a floor below the rise bound"
    assert by_label["standing from 1.5 s on"].value, "the robot rose on a floor below its rise bound: the bound is wrong"
    assert by_label["off-ground false positives"].passed is not None
    # judged instead: the stand-up gave up (Fallen, torques off) rather than spin the wheels on
    assert by_label[GAVE_UP].passed is True and by_label[GAVE_UP].value <= 4.5
    assert result.passed


def test_a_robot_on_a_floor_above_its_rise_bound_stays_judged():
    result = _run(1.0)
    margin = next(f for f in result.figures if f.check.metric == RISE_MARGIN_METRIC)
    assert margin.value > 0
    judged = {f.label for f in result.criteria}
    assert _stand_up_labels() <= judged
    assert GAVE_UP not in judged and any(f.label == GAVE_UP and f.passed is None for f in result.figures)
    assert result.passed, result.report()


def test_beyond_rise_bound_moves_only_the_marked_criteria():
    sc = load_scenario(STAND_UP)
    above = beyond_rise_bound(sc, 0.01)
    assert {c.label for c in above.criteria} == {c.label for c in sc.criteria} - {GAVE_UP}
    below = beyond_rise_bound(sc, -0.01)
    assert {c.label for c in below.criteria} == {c.label for c in sc.criteria} - _stand_up_labels()
    assert {c.label for c in below.figures if c.op is None} >= _stand_up_labels()


def test_a_bad_below_rise_bound_names_the_key(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(
        'description = "x"\nscene = "scene.xml"\nduration_s = 1.0\n[[criterion]]\nmetric = "fell"\nop = "=="\n'
        'threshold = false\nbelow_rise_bound = "sometimes"\n'
    )
    with pytest.raises(ScenarioError, match=re.escape("criterion[0].below_rise_bound") + ".*sometimes"):
        load_scenario(path)


def test_the_campaign_report_counts_the_runs_beyond_the_floors_friction(tmp_path):
    camp = tmp_path / "rise.toml"
    camp.write_text(
        'description = "s01 on a slippery and a grippy floor"\nscenarios = ["s01_stand_up"]\nsamples = 3\nseed = 1\n'
        '[robot]\nfloor_friction = { dist = "choice", values = [0.3, 1.2] }\n'
    )
    out = tmp_path / "out"
    run_campaign(camp, out, backend="local", jobs=1, progress=False)
    rows = ResultsDir(out).read().to_pylist()
    for r in rows:
        margin = next(f["value"] for f in r["figures"] if f["metric"] == RISE_MARGIN_METRIC)
        assert (margin < 0) == (r["robot.floor_friction"] == 0.3)
    beyond = sum(r["robot.floor_friction"] == 0.3 for r in rows)
    assert cli.main(["campaign", "report", str(out)]) == 0
    assert f"Beyond the floor's friction: {beyond}** of the {len(rows)} runs" in (out / "report.md").read_text()
