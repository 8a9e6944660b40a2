"""s13's landings on robots of the default campaign (issue 17, landing |pitch| peak <= 6 deg).

Where the peak is made (samples 0-31 of the default campaign, 160 jumps): at touchdown, by the
rotation the robot takes into the air — 2.2 deg median (6.2 deg 90th pct) in the first 30 ms (the legs
stopping at the thrust's end) and 4.6 deg median (8.2 deg) through the rest of the flight; the
touchdown and recovery add < 1 deg. The wheels now hold the body's pitch through the flight
(`JumpConfig::flight_pitch_torque`) and the legs swing against its error (`flight_pitch_leg_gain`),
toward level. Each case is one campaign run, exactly as `wheelleg run s13_jump_in_place --campaign
tests/sim/campaign_robots_default.toml --sample K` runs it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import load_scenario, run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen
LABEL = "landings: |pitch| peak"


# sample: landing |pitch| peak before -> the wheels' flight pitch hold only -> with the legs', level
#   13 (CoM 1.1 cm back, 5 pushes, 3.3 ms latency): 10.1 deg -> 2.3 deg -> 2.2 deg (each jump spun ~20 deg/s)
#   12 (CoM 1.7 cm back, 5 pushes, 5.4 ms latency):  7.2 deg -> 3.0 deg -> 2.6 deg
#   22 (0.76 kg payload, 6 pushes, 3.2 ms latency): 10.1 deg -> 8.7 deg -> 3.9 deg (the wheels run out of speed)
@pytest.mark.parametrize("sample", [13, 12, 22])
def test_a_campaign_robot_lands_level(sample: int):
    result = lands_within_the_bound(sample)
    # the jumps still clear the floor by the scenario's bound
    for f in result.figures:
        if f.label.endswith("wheel clearance"):
            assert f.passed, f"sample {sample}: {f.label} {f.value_text()}"


def lands_within_the_bound(sample: int):
    """Campaign robot `sample`'s s13 run, asserted to land within s13's landing-pitch bound."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), sample, "s13_jump_in_place")
    result = run_scenario(run.scenario, seed=run.imu_seed)
    peak = next(f for f in result.figures if f.label == LABEL)
    bound = next(c.threshold for c in load_scenario("s13_jump_in_place").criteria if c.label == LABEL)
    assert isinstance(bound, float)
    assert peak.value <= bound, f"sample {sample}: landing pitch peak {peak.value_text()} ({run.params})"
    return result
