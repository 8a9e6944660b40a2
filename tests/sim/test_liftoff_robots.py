"""The off-ground detector on robots of the default campaign (issue 17, "estimation robust to the robot it is on").

Each case is one run of tests/sim/campaign_robots_default.toml (the default campaign, frozen), exactly as
`wheelleg run s13_jump_in_place --campaign tests/sim/campaign_robots_default.toml --sample K` runs it,
chosen because it failed the named criterion before the fix that the test guards (controller/contact.rs).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"


def _figure(sample: int, label: str, scenario: str = "s13_jump_in_place"):
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), sample, scenario)
    result = run_scenario(run.scenario, seed=run.imu_seed)
    return next(f for f in result.figures if f.label == label), run


# sample: worst lift-off latency of the five take-offs, before the wheel's rise was watched in the
# thrust (ContactConfig::rise_speed_m_s) -> after (bound 0.02 s):
#    8 (3.0 ms of latency, no pushes): 0.070 s -> 0.014 s  (the force estimate sat at 4-8 N, above 3 N)
#   23 (4.6 ms, no pushes):            0.024 s -> 0.012 s  (all three late take-offs 24 ms)
@pytest.mark.parametrize("sample", [8, 23])
def test_a_jumps_take_off_is_seen_within_20_ms(sample: int):
    latency, run = _figure(sample, "lift-off detection latency")
    assert latency.value <= 0.02, f"sample {sample}: lift-off seen after {latency.value_text()} ({run.params})"


def test_a_landing_onto_a_hip_stop_is_no_liftoff():
    """Robot 19 (1.9 ms of latency, hip friction 0.19 N·m): the third landing drives a hip into its stop,
    which carries load the motor's torque reading does not show, and the support estimate read the wheel
    unloaded under 144 N of MuJoCo's force (a false lift-off). At a stop a low estimate is no lift-off
    (ContactConfig::stop_margin_rad): none."""
    fp, run = _figure(19, "off-ground false positives")
    assert fp.value == 0, f"{fp.value} false lift-offs ({run.params})"


# sample: worst lift-off latency, before the support estimate took out the hips' friction fitted in the
# jumps' flights (controller/contact.rs HipFriction) and the Recover's threshold was 4 N
# (ContactConfig::recover_liftoff_n) -> after (bound 0.02 s): a wheel lifted after a one-sided landing
# while its leg extends in the Recover, friction and the leg's weight reading as 3-8 N of support
#    1 (hip friction 0.167 N·m): 0.046 s -> 0.014 s
#   12 (hip friction 0.158 N·m): never (one of 86 ms) -> 0.014 s
#   22 (hip friction 0.170 N·m): 0.082 s -> 0.010 s
@pytest.mark.parametrize("sample", [1, 12, 22])
def test_a_wheel_lifted_in_the_recover_is_seen_within_20_ms_on_a_robot_with_hip_friction(sample: int):
    latency, run = _figure(sample, "lift-off detection latency")
    assert latency.value <= 0.02, f"sample {sample}: lift-off seen after {latency.value_text()} ({run.params})"


def test_a_load_read_for_a_moment_after_the_start_is_no_measured_load():
    """Robot 113 on s07a: started from the keyframe the robot rocks, the left wheel bounces off for 46 ms,
    and its braking leg read 12.5 N for 4 ms in that flight; the loss of that "load" was declared 2 ms
    after the wheel had landed under 44 N (a false lift-off). A load counts as measured once it held for
    the touchdown's debounce (ContactConfig::touchdown_debounce_s): none."""
    fp, run = _figure(113, "off-ground false positives", "s07a_roll_slope")
    assert fp.value == 0, f"{fp.value} false lift-offs ({run.params})"


def test_a_light_robot_over_the_bumps_takes_no_curb_reach():
    """Robot 188 on s07b (4.43 kg against the parameters' 4.64, hip friction 0.14 N·m): its larger wheel
    support read 18-21 N over the bumps, under 0.9 of the nominal 22.7 N, so a bump that dropped both
    wheels for 10 ms took the curb reach (edge.rs, tip_support_fraction): both legs to full length, which
    threw the left wheel off for 20 ms with its leg extending at 0.9 m/s (declared as it landed under
    52 N: a false lift-off) and rolled the body 2.7 deg (bound 2). The fraction is of the wheel load
    measured standing (contact::StaticLoad, ~19.5 N there): no reach, none, 1.25 deg."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 188, "s07b_roll_bumps")
    result = run_scenario(run.scenario, seed=run.imu_seed)
    judged = {c.label: c for c in result.criteria}
    fp, roll = judged["off-ground false positives"], judged["body roll over the bumps"]
    assert fp.value == 0 and roll.passed, f"{fp.value} false lift-offs, roll {roll.value_text()} ({run.params})"
