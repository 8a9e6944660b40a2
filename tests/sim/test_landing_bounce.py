"""s13's landings where a wheel leaves the ground again in Recover (issue 17, landing |pitch| peak <= 6 deg).

A landing's bounce, or a loaded wheel that the support estimate takes for one during a push, made
the controller treat the robot as falling off an edge: the legs swung toward `fall_theta_rad`
(0.6 rad ahead) and the wheels went slack, and the swing's reaction threw the body 7-15 deg within
40-250 ms of the touchdown. In Recover the legs and wheels now keep the flight's hold (the legs at the
landing angle to the body, the wheels on the pitch: `Controller::jump_air_hold`). And the flight's
legs swing 5 rad per rad of the body's pitch error (`JumpConfig::flight_pitch_leg_gain`, was 3),
which brings robots that touched down just over the bound under it. Each case is one
campaign run, exactly as `wheelleg run s13_jump_in_place --campaign
tests/sim/campaign_robots_default.toml --sample K` runs it.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from test_jump_landing import lands_within_the_bound

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen
LABEL = "landings: |pitch| peak"


# sample: landing |pitch| peak with the edge fall's pose in a Recover bounce -> with the flight's hold
#   151 (a 12.5 N sideways push in the 2nd thrust, one wheel lands first): 11.5 deg -> 1.5 deg
#   166 (pushes just before the 5th jump and after its landing):            14.6 deg -> 3.5 deg
#   70  (a 14.7 N sideways push after the 4th landing):                      7.5 deg -> 1.3 deg
@pytest.mark.parametrize("sample", [151, 166, 70])
def test_a_wheel_off_the_ground_in_recover_is_no_edge(sample: int):
    result = lands_within_the_bound(sample)
    # the case is what it says: the run has a Recover period with a wheel declared off the ground
    log = result.log
    recover = log["tel_jump_state"] == 5
    off = (log["tel_grounded_l"] < 0.5) | (log["tel_grounded_r"] < 0.5)
    assert (recover & off).any(), f"sample {sample}: no wheel left the ground in Recover"
    assert not any(f.label == "never falls" and not f.passed for f in result.figures)


# sample: landing |pitch| peak with the legs' flight gain 3 -> 5 (both with the Recover hold), made at
# touchdown by the rotation the robot takes into the air
#   116 (unpushed, 0.46 kg payload 10 cm back, 5.2 ms latency): 6.9 deg -> 3.9 deg
#   0   (unpushed, CoM 1.5 cm ahead, 5.9 ms latency):          6.2 deg -> 4.6 deg (9.8 deg after session 8's
#       merges, a late take-off; 5.0 deg with the flight's legs held near the landing lean, landing_lean.rs;
#       9.1 deg with the rolled crouch; 1.9 deg with the thrust's wheels at 0.65, JumpConfig::thrust_wheel_scale)
#   98  (CoM 1.8 cm ahead, 6 pushes, one in the 3rd flight):    6.1 deg -> 4.9 deg
@pytest.mark.parametrize("sample", [116, 0, 98])
def test_the_legs_turn_the_body_level_in_the_flight(sample: int):
    lands_within_the_bound(sample)
