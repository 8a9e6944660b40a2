"""Scenario parsing and validation: shipped files load; bad files fail naming file, key and value."""

from __future__ import annotations

import math
import re
import textwrap

import numpy as np
import pytest
from sim_helpers import synthetic_log

from wheelleg.sim import ScenarioError, ZeroController, load_scenario, run_scenario, scenario_paths
from wheelleg.sim.scenario import evaluate

GOOD = """
description = "test"
scene = "scene.xml"
duration_s = 4.0

[[command]]
t_s = 0.0
enable = true

[[command]]
t_s = 1.0
ramp_s = 0.5
speed_m_s = 1.0

[[disturbance]]
kind = "push"
t_s = 2.0
impulse_n_s = [4.0, 0.0, 0.0]

[[criterion]]
metric = "max_abs_pitch_deg"
window_s = [1.0, 4.0]
op = "<="
threshold = 5.0

[[criterion]]
metric = "fell"
op = "=="
threshold = false
"""


def write(tmp_path, text, name="case.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_shipped_scenarios_load_and_cover_the_issue():
    paths = scenario_paths()
    names = [p.stem for p in paths]
    # issue 5's fifteen files and the demo (issue 8); later issues add more
    # (issue 13 added s04d, the compensation on/off pair in one run)
    assert len([n for n in names if n.startswith("s") and n[1:3].isdigit() and int(n[1:3]) <= 10]) == 16
    assert "demo" in names
    balance = {"s01_stand_up", "s02_balance_rest", "s03_drive", "s04a_turn_90", "s04b_turn_drive_comp",
               "s04c_turn_drive_nocomp", "s05_leg_length", "s06_setpoints", "s07a_roll_slope", "s07b_roll_bumps",
               "s08a_push", "s08b_sustained_push", "s08c_wall", "s09_low_friction", "s10_disabled"}  # fmt: skip
    contact = {"s11a_support_standing", "s11b_support_driving", "s11c_support_bumps", "s13_jump_in_place",
               "s14_jump_onto_step", "s15_jump_turning"} | {f"s12_drop_{h}_v{v}" for h in ("030", "050", "100") for v in ("05", "10")}  # fmt: skip
    assert balance | contact <= set(names), sorted((balance | contact) - set(names))
    for p in paths:
        sc = load_scenario(p)
        assert sc.criteria and sc.noise and sc.latency_periods == 1, sc.name
    # the figures the issue asks for, at its thresholds or tighter (issue 13: 1.5-3x the worst
    # seed); a file may add more
    want = {
        "s01_stand_up": {("settle_time_s", "<=", 1.5), ("pitch_overshoot_deg", "<=", 10.0)},
        "s02_balance_rest": {("max_abs_pitch_deg", "<=", 1.0), ("drift_m", "<=", 0.02), ("pitch_std_deg", "<=", 0.2)},
        "s03_drive": {("speed_error_frac", "<=", 0.1), ("max_abs_pitch_deg", "<=", 12.0), ("stop_distance_m", "<=", 0.5)},
        "s04a_turn_90": {("yaw_reach_time_s", "<=", 1.0)},
        "s04b_turn_drive_comp": {("fell", "==", False), ("max_abs_roll_deg", "<=", 3.0)},
        "s04c_turn_drive_nocomp": {("fell", "==", False), ("max_abs_roll_deg", "<=", 3.0)},
        "s05_leg_length": {("max_abs_pitch_deg", "<=", 3.0)},
        "s07a_roll_slope": {("max_abs_roll_deg", "<=", 2.0)},
        "s07b_roll_bumps": {("max_abs_roll_deg", "<=", 2.0)},
        "s08b_sustained_push": {("fell", "==", False), ("displacement_m", "<=", 0.5)},
        "s08c_wall": {("fell", "==", False)},
        "s09_low_friction": {("vel_est_rms_err_m_s", "<=", 0.1), ("slip_flagged", "==", True)},
        "s10_disabled": {("fell", "==", True)},
        # ground contact and jumping
        "s11a_support_standing": {("support_rms_err_frac", "<=", 0.15)},
        "s11b_support_driving": {("support_rms_err_frac", "<=", 0.15)},
        # the worst of four seeds reaches 0.144: the issue's 0.15 left no margin (issue 13)
        "s11c_support_bumps": {("support_rms_err_frac", "<=", 0.22)},
        **{
            f"s12_drop_{h}_v{v}": {("liftoff_latency_s", "<=", 0.02), ("flight_detected", "==", True), ("fell", "==", False)}
            for h in ("030", "050", "100")
            for v in ("05", "10")
        },  # fmt: skip
        "s13_jump_in_place": {("max_wheel_clearance_m", ">=", 0.15), ("jumps_landed", ">=", 5), ("fell", "==", False)},
        "s14_jump_onto_step": {("final_height_m", ">=", 0.3), ("fell", "==", False)},
        "s15_jump_turning": {("jumps_landed", ">=", 1), ("fell", "==", False)},
        # curbs (issue 17): down without the body touching anything, and up again
        **{
            n: {("body_contact_s", "<=", 0.0), ("fell", "==", False), ("recovered", "==", True)}
            for n in (
                "s20a_curb_010_v05",
                "s20b_curb_015_v05",
                "s20c_curb_015_v02",
                "s20d_curb_015_v15",
                "s20e_curb_010_v02",
                "s20f_curb_015_v03",
                "s20g_curb_015_v04",
            )
        },  # fmt: skip
    }
    # issue 17, aided attitude: pitch/roll estimate error <= 1 deg through circles and
    # figure-eights at 1.5 m/s and 1.5 rad/s, the fast turn, the jumps and the drops
    aided = ["s30a_drive_circles", "s30b_drive_figure_eight", "s04b_turn_drive_comp", "s13_jump_in_place"]
    for name in aided + [f"s12_drop_{h}_v{v}" for h in ("030", "050", "100") for v in ("05", "10")]:
        want.setdefault(name, set()).add(("max_attitude_err_deg", "<=", 1.0))
    # zero off-ground false positives over every balance and motion scenario
    for name in balance - {"s10_disabled"} | {"s11a_support_standing", "s11b_support_driving", "s11c_support_bumps"}:
        assert ("false_liftoffs", "<=", 0) in {(c.metric, c.op, c.threshold) for c in load_scenario(name).criteria}, name
    for name, checks in want.items():
        have = [(c.metric, c.op, c.threshold) for c in load_scenario(name).criteria]
        for metric, op, threshold in checks:
            assert any(m == metric and o == op and _as_tight(o, t, threshold) for m, o, t in have), (name, metric, op, threshold)
    s06 = load_scenario("s06_setpoints")
    tracking = [(c.metric, c.threshold) for c in s06.criteria if c.metric.endswith("_tracking_err_deg")]
    assert [m for m, _ in tracking] == ["pitch_tracking_err_deg"] * 2 + ["roll_tracking_err_deg"] * 2
    assert all(t <= 1.0 for _, t in tracking)
    comp = {load_scenario(n).commands[0].fields["turn_compensation"] for n in ("s04b_turn_drive_comp", "s04c_turn_drive_nocomp")}
    assert comp == {True, False}
    assert load_scenario("s09_low_friction").disturbances[0].friction == 0.2


def _as_tight(op: str, have, want) -> bool:
    """`have` is the issue's threshold `want` or stricter."""
    if op == "<=":
        return have <= want
    if op == ">=":
        return have >= want
    return have == want


def test_good_file_parses(tmp_path):
    sc = load_scenario(write(tmp_path, GOOD))
    assert sc.name == "case" and sc.keyframe == "standing" and sc.control_hz == 500.0
    assert sc.commands[1].ramp_s == 0.5 and sc.commands[1].fields == {"speed_m_s": 1.0}
    assert sc.disturbances[0].duration_s == 0.05 and sc.disturbances[0].body == "base"
    assert sc.criteria[1].window_s == (0.0, 4.0) and sc.criteria[1].threshold is False


BAD = [
    # (replace this, with that, key in the message, value in the message)
    ("duration_s = 4.0", "duration_s = 4.0\nspeed = 3", "speed", "3"),
    ("duration_s = 4.0", "duration_s = -1.0", "duration_s", "-1.0"),
    ('scene = "scene.xml"', 'scene = "scene_moon.xml"', "scene", "scene_moon.xml"),
    ('scene = "scene.xml"', 'scene = "scene.xml"\nkeyframe = "sitting"', "keyframe", "sitting"),
    ("duration_s = 4.0", "duration_s = 4.0\ncontrol_hz = 400.0", "control_hz", "400.0"),
    ("duration_s = 4.0", "duration_s = 4.0\nlatency_periods = 0.5", "latency_periods", "0.5"),
    ("enable = true", "enabled = true", "command[0].enabled", "True"),
    ("enable = true", 'enable = "yes"', "command[0].enable", "yes"),
    ("t_s = 1.0\nramp_s = 0.5", "t_s = 9.0\nramp_s = 0.5", "command[1].t_s", "9.0"),
    ("t_s = 1.0\nramp_s = 0.5\nspeed_m_s = 1.0", "t_s = 1.0\nramp_s = 0.5\nenable = false", "command[1].ramp_s", "0.5"),
    ('kind = "push"', 'kind = "shove"', "disturbance[0].kind", "shove"),
    ("impulse_n_s = [4.0, 0.0, 0.0]", "impulse_n_s = [4.0, 0.0]", "disturbance[0].impulse_n_s", "[4.0, 0.0]"),
    ("impulse_n_s = [4.0, 0.0, 0.0]", 'impulse_n_s = [4.0, 0.0, 0.0]\nbody = "head"', "disturbance[0].body", "head"),
    ('metric = "max_abs_pitch_deg"', 'metric = "max_pitch"', "criterion[0].metric", "max_pitch"),
    ("window_s = [1.0, 4.0]", "window_s = [1.0, 5.0]", "criterion[0].window_s[1]", "5.0"),
    ("window_s = [1.0, 4.0]", "window_s = [3.0, 2.0]", "criterion[0].window_s", "[3.0, 2.0]"),
    ('op = "<="', 'op = "<"', "criterion[0].op", "<"),
    ("threshold = 5.0", 'threshold = "five"', "criterion[0].threshold", "five"),
    ("threshold = 5.0", "threshold = 5.0\nparams = { band_deg = 1.0 }", "criterion[0].params.band_deg", "1.0"),
    ("threshold = false", "threshold = 0.0", "criterion[1].threshold", "0.0"),
    ('op = "=="', 'op = "<="', "criterion[1].op", "<="),
]


@pytest.mark.parametrize(("old", "new", "key", "value"), BAD, ids=[b[2] for b in BAD])
def test_bad_files_name_file_key_and_value(tmp_path, old, new, key, value):
    assert old in GOOD
    p = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: {key}:"), msg
    assert value in msg, msg
    assert isinstance(e.value, ValueError)


def test_missing_required_keys_and_bad_toml(tmp_path):
    with pytest.raises(ScenarioError, match=r"criterion: missing required key"):
        load_scenario(write(tmp_path, GOOD.split("[[criterion]]")[0]))
    with pytest.raises(ScenarioError, match=re.escape(f"{tmp_path / 'case.toml'}: not valid TOML")):
        load_scenario(write(tmp_path, "scene = "))
    with pytest.raises(ScenarioError, match="no such shipped scenario"):
        load_scenario("s99_moon_landing")


def test_evaluate_judges_against_thresholds(tmp_path):
    sc = load_scenario(write(tmp_path, GOOD))
    t = np.arange(0, 4.0 + 1e-9, 0.002)
    ok = evaluate(sc, synthetic_log(t, truth_phi_rad=np.radians(4.0) * np.sin(t)))
    assert ok.passed and [f.passed for f in ok.figures] == [True, True]
    assert ok.figures[0].value == pytest.approx(4.0 * math.sin(1.0 + (math.pi / 2 - 1.0)), abs=1e-3)
    bad = evaluate(sc, synthetic_log(t, truth_phi_rad=np.radians(6.0) * np.sin(t)))
    assert not bad.passed and [f.label for f in bad.failures] == ["max_abs_pitch_deg"]
    assert "FAIL" in bad.report() and "<= 5 deg" in bad.report()


def test_metric_error_is_a_failed_criterion_not_a_crash(tmp_path):
    text = GOOD.replace('metric = "max_abs_pitch_deg"', 'metric = "vel_est_rms_err_m_s"')
    sc = load_scenario(write(tmp_path, text))
    result = evaluate(sc, synthetic_log(np.arange(0, 4.0, 0.002)))
    assert not result.passed and "no telemetry" in result.figures[0].value_text()


def test_run_scenario_with_the_controller_off_falls():
    """Scenario 10 semantics with the Python "controller off": the sanity scenario passes."""
    result = run_scenario("s10_disabled", controller=ZeroController())
    assert result.passed, result.report()
    assert result.log.meta["scenario"] == "s10_disabled"
    assert len(result.log) == 1500
    # and the same controller cannot pass a balance scenario
    assert not run_scenario("s08c_wall", controller=ZeroController()).passed
