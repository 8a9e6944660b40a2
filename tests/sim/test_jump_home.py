"""After each landing the robot holds its place and goes back to where it took off (issue 17, s13's drift:
92 of the default campaign's 105 unpushed robots drifted more than 0.25 m over five jumps).

Measured per jump phase on campaign robots: a robot whose centre of mass is off its hips balances with
its legs leaning, their torque held by a steady position error (0.1-0.24 m). In the air the hold point
followed the robot, so each landing set that error to zero and the wheels ran out with the leaning legs'
torque (0.2-0.3 m/s), and the hold point walked home only once the robot rolled slower than 0.1 m/s,
while the speed loop's integral learnt the run-out as an offset. Now the hold point lands off the robot
by the offset it stood at, goes home as soon as the landing has settled, and the integral waits until
the robot is back (controller/jump_home.rs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen
RECOVER, COOLDOWN = 5, 6  # JumpState::code() of Recover and Cooldown (rust/core/src/controller/jump.rs)


def _travel_after_landings_m(robot: int) -> tuple[float, float]:
    """How far robot `robot` rolled away from where it started (truth, along its first heading) through
    the five jumps' Recover and Cooldown phases, summed (m; rolling back toward it counts nothing), and the
    scenario's drift (m)."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), robot, "s13_jump_in_place")
    assert not run.pushes, f"robot {robot} runs without pushes"
    result = run_scenario(run.scenario, seed=run.imu_seed)
    log = result.log
    state = log.telemetry("jump_state")
    after = np.isin(state, (RECOVER, COOLDOWN))
    landings = np.flatnonzero(after[1:] & ~after[:-1]) + 1
    assert len(landings) == 5, f"{len(landings)} landings"
    yaw0 = float(log["truth_yaw_rad"][0])
    forward = log["truth_pos_m"][:, :2] @ np.array([np.cos(yaw0), np.sin(yaw0)])
    ends = np.flatnonzero(after[:-1] & ~after[1:])
    away = sum(max(0.0, abs(forward[e] - forward[0]) - abs(forward[s] - forward[0])) for s, e in zip(landings, ends))
    drift = next(c for c in result.criteria if c.label == "jumps in place: drift")
    return float(away), float(drift.value)


# robot 34: a 0.56 kg payload, stands 0.2 m off its hold point; ran out 1.17 m in all (drift 2.07 m);
# robot 115: a 0.09 kg payload, 5.8 ms of latency; ran out 0.29 m away (drift 0.40 m). Since session 8's
# merges (the hold point lands off the robot, the flight's odometry, the thrust sized to the clearance)
# 0.025 m and 0 m away (the landings roll them back toward where they started), drift 0.41 m and 0.18 m.
@pytest.mark.parametrize(
    ("robot", "travel_max_m", "drift_max_m"),
    [
        (34, 0.1, 0.8),
        # (0.175 m away with the rolled crouch; back under 0.1 m with the thrust's wheels at 0.65 of the
        # balance's, JumpConfig::thrust_wheel_scale, which take-off spins less)
        (115, 0.1, 0.36),
    ],
)
def test_the_landings_hold_their_place(robot: int, travel_max_m: float, drift_max_m: float):
    travel_m, drift_m = _travel_after_landings_m(robot)
    assert travel_m < travel_max_m, f"robot {robot} rolled {travel_m:.3f} m away after its landings"
    assert drift_m < drift_max_m, f"robot {robot} drifted {drift_m:.3f} m"
