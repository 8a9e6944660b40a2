"""The controller on robots of the default campaign (issue 17, "estimation robust to the robot it is on").

Each case is one campaign run, exactly as `wheelleg run SCENARIO --campaign tests/sim/campaign_robots.toml
--sample K` runs it (robot variant, latency, pushes, IMU seed), chosen because it failed the named
criterion before the fix that the test guards.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import load_scenario, run_scenario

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
    assert speed.passed, f"sample {sample}: steady speed error {speed.value_text()} ({run.params})"
