"""Balancing at rest and the attitude estimate while turning, on robots of the default campaign (issue 17).

Each case is one campaign run, exactly as `wheelleg run SCENARIO --campaign tests/sim/campaign_robots_default.toml
--sample K` runs it (robot, latency, IMU seed; none of them pushed), chosen because it failed the named criterion
before the fix that the test guards.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import load_scenario, run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen


def _criterion(run, label: str):
    assert not run.pushes, "a pushed run records these criteria instead of judging them"
    result = run_scenario(run.scenario, seed=run.imu_seed)
    return next(f for f in result.figures if f.label == label), result


# sample: s02 pitch RMS about the mean before the trim's settling (config TrimSettleConfig) -> after
#   41 (hip friction 0.15 N·m, payload 0.4 kg, CoM 1.6 cm back, 3.5 ms): 0.217 deg -> 0.129 deg
#   43 (payload 0.77 kg, CoM 1.7 cm forward, 4.5 ms):                    0.188 deg -> 0.101 deg  (bound 0.15 deg)
@pytest.mark.parametrize("sample", [41, 43])
def test_a_campaign_robot_settles_at_rest_within_the_first_second(sample: int):
    """From the keyframe a robot with its CoM off the model's rolls to a leg tilt of up to ~10° and finds the pitch
    it balances at; the pitch trim at its slow rate took 2-3 s of it, a 0.5-1° swing inside s02's judged window.
    Settling fast after the stand-up (standing still), the swing is over within the take-over second."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), sample, "s02_balance_rest")
    rms, _ = _criterion(run, "pitch RMS about the mean")
    assert rms.passed, f"sample {sample}: pitch RMS about the mean {rms.value_text()} ({run.params})"


# sample: s02 drift (from 1 s on) before the wide rest gate while settling (TravelBiasConfig::settle_creep_m_s) -> after
#   37 (payload 0.77 kg at the plate's front edge, CoM 1.6 cm forward):  0.066 m -> 0.018 m
#   152 (payload 0.75 kg at its rear edge, CoM 1.6 cm back, 5 ms):       0.057 m -> 0.016 m  (bound 0.02 m)
@pytest.mark.parametrize("sample", [37, 152])
def test_a_campaign_robot_that_rolls_fast_to_its_balance_stops_within_the_first_second(sample: int):
    """From the keyframe these robots roll to the leg tilt their CoM needs at up to 0.32 m/s; the speed loop's
    integral learnt the creep only below 0.2 m/s, 1.1 s in, and they rolled on 3-6 cm inside s02's judged window.
    Settling after the stand-up it learns the creep up to 0.4 m/s and they stop within the take-over second."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), sample, "s02_balance_rest")
    drift, _ = _criterion(run, "drift")
    assert drift.passed, f"sample {sample}: drift {drift.value_text()} ({run.params})"


# sample: s04b AHRS error before the aid's turning term and the bias freeze -> after
#   81 (floor μ 0.54, payload 0.79 kg, leg leaning ~7° in the turn): 1.04 deg -> 0.61 deg (bound 1 deg)
def test_the_attitude_estimate_holds_through_a_fast_turn_on_a_leaning_robot():
    """In the 3 rad/s turn this robot balances with its legs leaning ~7°: the hips (and the IMU) ride 2 cm behind
    the axles' line the robot turns about and accelerate ψ̇²·d = 0.2 m/s² forward, which the aid did not remove
    (1.2° of pitch); the aid's few per cent of remaining error (the tyres' lateral creep) was learnt as gyro bias
    and went on tilting the estimate after the turn."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 81, "s04b_turn_drive_comp")
    err, _ = _criterion(run, "attitude estimate error (AHRS vs truth, roll or pitch)")
    bound = next(c.threshold for c in load_scenario("s04b_turn_drive_comp").criteria if c.label == err.label)
    assert err.value <= bound, f"AHRS error {err.value_text()} ({run.params})"
