"""The controller on robots of the default campaign (issue 17, "estimation robust to the robot it is on").

Each case is one campaign run, exactly as `wheelleg run SCENARIO --campaign tests/sim/campaign_robots.toml
--sample K` runs it (robot variant, latency, pushes, IMU seed), chosen because it failed the named
criterion before the fix that the test guards.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import wheelleg._native
from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import load_scenario, metrics, run_scenario

CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots.toml"  # the robots as the fix found them


@pytest.mark.parametrize("latency_periods", [2, 3])
def test_a_start_with_commands_in_flight_is_no_liftoff(latency_periods: int):
    """With 2-3 periods of latency the first hip torques are still in flight while the robot settles onto
    its legs; the detector declared a lift-off 4 ms in (MuJoCo's wheel force 10-23 N) until a lift-off
    needed a load measured first."""
    sc = dataclasses.replace(load_scenario("s02_balance_rest"), latency_periods=latency_periods, duration_s=2.0)
    result = run_scenario(sc, seed=0)
    fp = next(f for f in result.figures if f.label == "off-ground false positives")
    assert fp.value == 0, f"{fp.value} false lift-offs at {latency_periods} periods of latency"


# sample: steady speed error before the speed loop's integral (estimator::TravelBias) -> after
#   9: 13.4 % -> 0.2 %,  12: 12.2 % -> 0.1 %  (both 1 period of latency, no pushes; the bound is 2.5 %)
@pytest.mark.parametrize("sample", [9, 12])
def test_drive_holds_its_speed_on_a_campaign_robot(sample: int):
    run = make_run(load_campaign(CAMPAIGN), sample, "s03_drive")
    result = run_scenario(run.scenario, seed=run.imu_seed)
    speed = next(f for f in result.figures if f.label == "steady speed error")
    # on a run the campaign pushes (sample 9: 4 pushes) the criterion is recorded, not judged: the bound holds
    bound = next(c.threshold for c in load_scenario("s03_drive").criteria if c.label == "steady speed error")
    assert speed.value <= bound, f"sample {sample}: steady speed error {speed.value_text()} ({run.params})"


DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen


def test_a_payload_off_centre_is_no_drift_at_rest():
    """Robot 2 (payload 0.2 kg at the plate's rear edge, CoM 2 cm back, 3.7 ms of latency, no pushes) stands
    only with its leg tilted ~7°, which the law got from a 0.2 m position error: the robot rolled there and
    was still creeping after 1 s (s02 drift 0.053 m). The speed loop's integral at rest takes the offset
    over (estimator::TravelBias, rest_ki_per_s): 0.0095 m."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 2, "s02_balance_rest")
    assert not run.pushes
    result = run_scenario(run.scenario, seed=run.imu_seed)
    drift = next(f for f in result.figures if f.label == "drift")
    assert drift.passed, f"drift {drift.value_text()} ({run.params})"


def test_bounces_on_bumps_are_no_liftoffs():
    """Robot 23 (4.6 ms of latency, no pushes) on the bumps: its wheels bounce off for 2-8 ms while the other
    wheel carries the body, and the lagging support estimate declared 10 of those bounces 2-4 ms after the
    wheel had landed again (MuJoCo's force 11-93 N). Beside a loaded wheel a lift-off now needs 12 ms
    (ContactConfig::single_liftoff_debounce_s): none."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 23, "s07b_roll_bumps")
    assert not run.pushes
    result = run_scenario(run.scenario, seed=run.imu_seed)
    fp = next(f for f in result.figures if f.label == "off-ground false positives")
    assert fp.value == 0, f"{fp.value} false lift-offs ({run.params})"


def test_a_bump_under_one_wheel_is_no_curb_corner():
    """Robot 188 (body mass x0.86, 5 ms of latency, no pushes) on the bumps: on a bump's back under the left
    wheel both wheels' supports read below 0.9 of the nominal static load and both accelerate downward
    (-1.6 / -0.4 m/s^2), which the edge machine took for the wheels tipping over a curb's corner: both legs
    reached down to 0.27 m, the body rolled 2.67 deg (bound 2) and the unloaded left wheel was declared off
    the ground while loaded. Off a corner square to the path the legs stand at one length (|dL0| <= 1.8 mm
    in s20b/c/e/f/g), over the bump they differ by it (18 mm): the tipping needs them within
    `EdgeConfig::tip_leg_spread_m`. Now no reach, 1.11 deg, no false positive."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 188, "s07b_roll_bumps")
    assert not run.pushes
    result = run_scenario(run.scenario, seed=run.imu_seed)
    by_label = {c.label: c for c in result.criteria}
    assert by_label["body roll over the bumps"].passed, f"rolled {by_label['body roll over the bumps'].value_text()}"
    assert by_label["off-ground false positives"].passed, f"{by_label['off-ground false positives'].value_text()}"
    # the step down reaches for the gain schedule's longest leg (EdgeConfig::step_down_l0_fraction 1);
    # over the bumps the references stay below 0.2 m, 55 % up the range
    lo, hi = wheelleg._native.L0_MIN_M, wheelleg._native.L0_MAX_M
    reach_m = lo + 0.75 * (hi - lo)
    for side in ("l", "r"):
        l0_ref = result.log.telemetry(f"l0_ref_m_{side}")
        assert l0_ref.max() < reach_m, f"the legs reached down to {l0_ref.max():.3f} m on the bumps"


# sample: s01 before the stand-up's wheel bound while lying (StandUpConfig::rise_lying_*) -> after
#   12 (hip friction 0.16 N·m, CoM 1.7 cm back):  balanced after 2.87 s -> 0.89 s (bound 1.5 s)
#   35:                                            balanced after 3.86 s -> 0.78 s
#    8 (payload 0.18 kg at the plate's rear edge): pitch overshoot 1.41 deg -> 0.2 deg (bound 1 deg)
#   17:                                            pitch overshoot 1.70 deg -> 0.5 deg
@pytest.mark.parametrize(
    ("sample", "label"), [(12, "balanced within 1.5 s"), (35, "balanced within 1.5 s"), (8, "pitch overshoot"), (17, "pitch overshoot")]
)
def test_a_campaign_robot_stands_up(sample: int, label: str):
    """Lying, the LQR's θ term asks ~9 N·m of the wheels; legs slowed by hip friction or a load behind the
    axle let the wheels' reaction tip the body back (late or never up) or overshoot the set point: a leg not
    yet under the body now gets little wheel torque."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), sample, "s01_stand_up")
    result = run_scenario(run.scenario, seed=run.imu_seed)
    # rise (#17): on a pushed run (12, 35) "balanced within 1.5 s" is recorded, not judged: held to its bound here
    bound = next(c for c in load_scenario("s01_stand_up").criteria if c.label == label)
    got = next(c for c in (*result.criteria, *result.figures) if c.label == label)
    assert bound.op == "<=" and isinstance(bound.threshold, (int, float)), bound
    value = got.value
    if got.check.metric == "settle_time_s" and run.pushes:
        # lowmu (#17): the stand-up's own settling, up to the first push (12: 2.81 s, 35: 3.81 s); over the
        # whole run the push decides (with the wheel bound at 3 N·m: balanced from 0.77 / 0.45 s, then the push
        # takes the pitch rate past the 20 deg/s band: 2.87 / 3.86 s over the run)
        params = got.check.params or {}
        value = metrics.settle_time_s(result.log, 0.0, min(p.t_s for p in run.pushes), **params)
    assert value <= bound.threshold, f"sample {sample}: {label} {value:.3f} ({run.params})"
