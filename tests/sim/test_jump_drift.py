"""Five jumps in place on a campaign robot stay in place (issue 17: s13's drift, 0.40 m median over the
default campaign's unpushed robots, 94 of 105 beyond 0.25 m).

Robot 25 of the default campaign (a 0.18 kg payload 9 cm behind the plate's centre, 3 ms of latency, no
pushes) drifted 0.68 m. Measured per phase: on two of its five jumps the velocity estimate, integrated
through the thrust's jolt, left the ground 0.2-0.4 m/s off; coasting on it, slip held the error through
the flight, and on the ground the odometry (more than `resync_m_s` away) was refused for the whole
`max_slip_s` (0.84-0.87 s) while the robot ran off at 0.3 m/s unseen. The flight now holds the take-off
speed and the wheels are believed again as soon as they roll with the body
(estimator::VelocityEstimator::hold); the hold point walks back to the take-off's after each landing
(jump_home.rs).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen
RECOVER = 5  # JumpState::code() of Recover (rust/core/src/controller/jump.rs)


def test_a_leaning_robot_jumps_in_place():
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 25, "s13_jump_in_place")
    assert not run.pushes, "robot 25 runs without pushes"
    result = run_scenario(run.scenario, seed=run.imu_seed)
    log = result.log
    state = log.telemetry("jump_state")
    slip = log.telemetry("slip") > 0.5
    touchdowns = np.flatnonzero((state[1:] == RECOVER) & (state[:-1] != RECOVER)) + 1
    assert len(touchdowns) == 5, f"{len(touchdowns)} touchdowns"
    period_s = float(np.median(np.diff(log.time_s)))
    # how long the estimate refuses the wheels after each touchdown: 0.87 s twice before, 0.09-0.13 s now
    refused_s = [period_s * int(np.argmin(slip[i:])) for i in touchdowns]
    assert max(refused_s) < 0.3, f"wheels refused for {np.round(refused_s, 2)} s after the touchdowns"
    drift = next(c for c in result.criteria if c.label == "jumps in place: drift")
    # 0.68 m before; 0.13-0.16 m now (the scenario's bound: 0.25 m)
    assert drift.passed, f"drift {drift.value_text()} ({run.params})"
