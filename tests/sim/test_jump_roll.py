"""s13's jumps land level in roll on a robot whose centre of mass is off to a side (issue 17).

Every default-campaign robot landed rolled (samples 0-31: 6.8 deg median per jump, up to 25 deg; the
nominal robot 0.2 deg), the roll rate (+/-15-60 deg/s) made in the air within ~10 ms of lift-off as
the legs meet their extension stop. The legs leave the ground extending at the hips' no-load speed
alike; with the centre of mass off to a side that motion carries roll momentum about it, which the
stop hands to the whole robot. The leg on the centre of mass's side (the one the crouch loads more)
now eases off in the thrust stroke's second half (`JumpConfig::roll_share`), which sets the body
rolling the other way on the ground and cancels it.

Robot 8 of the default campaign (CoM 1.7 cm and a 0.7 kg payload to the left, no pushes) landed
rolled 10.7-16.1 deg on its five jumps (+25...+34 deg/s in the air); 1.5-3.7 deg now. Run as
`wheelleg run s13_jump_in_place --campaign tests/sim/campaign_robots_default.toml --sample 8` runs it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen
THRUST, RETRACT = 2, 3  # JumpState::code() (rust/core/src/controller/jump.rs)
LANDING_ROLL_MAX_DEG = 6.0  # 10.7-16.1 deg before, <= 3.7 deg now


def test_a_robot_with_its_centre_of_mass_to_a_side_lands_level_in_roll():
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 8, "s13_jump_in_place")
    assert not run.pushes, "robot 8 runs without pushes"
    result = run_scenario(run.scenario, seed=run.imu_seed)
    log = result.log
    state = log.telemetry("jump_state")
    t = log.time_s
    ends = np.flatnonzero((state[1:] == RETRACT) & (state[:-1] == THRUST)) + 1
    assert len(ends) == 5, f"{len(ends)} thrusts ended"
    roll_deg = np.degrees(log["truth_roll_rad"])
    # from the flight's middle through the touchdown and recovery
    peaks = [float(np.max(np.abs(roll_deg[(t >= t[i] + 0.3) & (t < t[i] + 0.9)]))) for i in ends]
    assert max(peaks) <= LANDING_ROLL_MAX_DEG, f"landing roll peaks {np.round(peaks, 1)} deg ({run.params})"
    for f in result.figures:
        if f.label.endswith("wheel clearance"):
            assert f.passed, f"{f.label} {f.value_text()}"
