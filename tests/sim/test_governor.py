"""The command governor and the controlled sit-down (issue 17): the scenarios that show them
(s20*, s21*, and the sit-down criteria of s16b and s18) must fail without them.

Each case runs its scenario at seed 0 with the feature switched off through its documented
knob of `wheelleg.Controller(...)` (`governor=False`: commands pass ungoverned, as before;
`sit_down=False`: the torque goes off at once on disable or a fault, as before) and asserts
that the named criterion fails. That the scenarios pass with the features on, at every seed,
is tests/sim/test_scenarios.py's job.
"""

from __future__ import annotations

import numpy as np
import pytest

import wheelleg
from wheelleg.sim import load_scenario, run_scenario

CASES = (
    ("s22a_governor_speed_step", {"governor": False}, "no fall"),
    # (since traction control's μ̂ stopped ratcheting to its floor, calm #17, the ungoverned 50 rad/s
    # step no longer falls at seed 0 — it rolls 53 deg and spins a wheel to 56 rad/s; without traction
    # control too it falls, 64 deg)
    ("s22b_governor_yaw_step", {"governor": False}, "|roll| through the spin"),
    ("s22c_governor_combined_step", {"governor": False}, "no fall"),
    ("s21a_sitdown_standing", {"sit_down": False}, "body lowered onto its bumper, not dropped (bumper speed)"),
    ("s21a_sitdown_standing", {"sit_down": False}, "peak body acceleration of the sit-down"),
    ("s21b_sitdown_driving", {"sit_down": False}, "body lowered onto its bumper, not dropped (bumper speed)"),
    ("s16b_fault_wheel_offline", {"sit_down": False}, "body lowered onto its bumper, not dropped (bumper speed)"),
    ("s18_fault_remote_drop", {"sit_down": False}, "body lowered onto its bumper, not dropped (bumper speed)"),
)


@pytest.mark.parametrize(("scenario", "knobs", "criterion"), CASES, ids=[f"{c[0]}-{c[2]}" for c in CASES])
def test_without_the_feature_the_scenario_fails(scenario: str, knobs: dict, criterion: str):
    sc = load_scenario(scenario)
    assert any(c.label == criterion for c in sc.criteria), f"{scenario} has no criterion {criterion!r}"
    result = run_scenario(sc, seed=0, controller=wheelleg.Controller(**knobs))
    failed = {f.label for f in result.failures}
    print(f"{scenario} with {knobs}: fails {sorted(failed)}")
    assert criterion in failed


def test_the_governor_publishes_its_limits_from_the_robot():
    """The telemetry carries the envelope; its speed bound comes from the wheel's no-load speed
    and radius (wheelleg.ROBOT), below the no-load rim speed and above the remote's 1.5 m/s."""
    result = run_scenario("s22a_governor_speed_step", seed=0)
    log = result.log
    rim_m_s = wheelleg.ROBOT["wheel_no_load_speed_rad_s"] * wheelleg.ROBOT["wheel_radius_m"]
    v_max = log.telemetry("gov_speed_max_m_s")[-1]
    assert 1.5 < v_max < rim_m_s
    after = log.window(1.1, 3.9)
    assert np.all(log.telemetry("gov_limited")[after] == 1.0)
    assert np.max(np.abs(log.telemetry("gov_speed_cmd_m_s")[after])) <= v_max * (1 + 1e-6)
    assert np.max(np.abs(log.telemetry("v_ref_m_s"))) <= v_max * (1 + 1e-6)
    assert np.all(log.telemetry("gov_accel_max_m_s2") > 0.0)


def test_the_sit_down_is_in_the_telemetry():
    """Disabled while standing: the phases Lower → Lean → Settle → Off follow one another and
    the torque goes off with Off."""
    result = run_scenario("s21a_sitdown_standing", seed=0)
    log = result.log
    state = np.round(log.telemetry("sitdown_state")).astype(int)
    seen = [int(s) for i, s in enumerate(state) if i == 0 or s != state[i - 1]]
    assert seen == [0, 1, 2, 3, 4]
    off = np.flatnonzero(state == 4)[0]
    # one period of command latency, then nothing
    assert np.max(np.abs(log["torque_applied_nm"][off + 2 :])) <= 1e-3


SPIN_WITH_LONG_LEGS = """
description = "s22b's 50 rad/s yaw-rate step in place, the legs at the top of the robot's range"
scene = "scene.xml"
keyframe = "standing"
duration_s = 7.0

[[command]]
t_s = 0.0
enable = true

[[command]]
t_s = 0.3
ramp_s = 0.5
leg_length_m = {leg_m}

[[command]]
t_s = 1.5
yaw_rate_rad_s = 50.0

[[command]]
t_s = 4.5
yaw_rate_rad_s = 0.0

[[criterion]]
label = "no fall"
metric = "fell"
window_s = [0.0, 7.0]
op = "=="
threshold = false
"""


@pytest.mark.parametrize("seed", range(4))
def test_a_spin_with_the_legs_extended_does_not_fall(tmp_path, seed: int):
    """The spin's yaw-rate bound at the leg the robot has (governor.rs `yaw_rate_max_at`): bounded
    at the standing leg only, the reference robot spun at 11.2 rad/s with its legs at the 0.27 m top
    of its range fell (seed 3; |roll| 47-57 deg at seeds 0 and 3)."""
    leg_m = wheelleg.RemoteMapper.config_dict(None)["leg_max_m"]  # the gain table's top (lqr_design/config.toml)
    path = tmp_path / "spin_long_legs.toml"
    path.write_text(SPIN_WITH_LONG_LEGS.format(leg_m=leg_m))
    result = run_scenario(load_scenario(path), seed=seed)
    log = result.log
    spin = log.window(2.5, 4.5)
    bound = log.telemetry("gov_yaw_rate_max_rad_s")[spin]
    standing = run_scenario("s22b_governor_yaw_step", seed=0).log.telemetry("gov_yaw_rate_max_rad_s")
    print(
        f"seed {seed}: bound {bound.min():.2f}..{bound.max():.2f} rad/s (standing {standing.max():.2f}), "
        f"|roll| {np.degrees(np.max(np.abs(log.telemetry('roll_rad')))):.1f} deg"
    )
    assert np.max(bound) < 0.8 * np.max(standing)
    assert np.max(np.abs(log.telemetry("yaw_rate_ref_rad_s")[spin])) <= np.max(bound) * (1 + 1e-6)
    assert not result.failures, result.report()
