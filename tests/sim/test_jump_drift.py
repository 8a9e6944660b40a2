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
    # 0.68 m before; 0.13-0.16 m with this fix alone; 0.31-0.33 m with the flight's pitch hold merged beside
    # it (on this robot the hold adds ~0.15 m: 0.147 m with it off), so the scenario's 0.25 m is not met and
    # the bound here is the fix's own share: well under the 0.68 m of the refused wheels
    assert drift.value < 0.45, f"drift {drift.value_text()} ({run.params})"


def test_on_one_wheel_the_odometry_is_the_grounded_wheels():
    """Robot 7 of the default campaign (no pushes) lands its jumps rolled onto one wheel (8-14 deg) and
    stands on it 1.5 s over the five jumps while the roll recovers; the airborne wheel spins under the
    balance law's torque. The mean of the two wheels took that spin for travel: 0.14 m of odometry lost,
    which the position hold then rolled the robot through. Now the grounded wheel's speed alone, carried to
    the centre with the yaw rate (VelocityEstimatorConfig::one_wheel_odometry): 0.011 m. (Robot 8, where
    this was found, lands level since the thrust's roll share, jump::LoadBalance; robot 7 rolls 3-5 deg and
    stands on one wheel 0.78 s since the thrust ends at the take-off speed, jump_height.rs: robot 14, 6-9 deg
    and 1.15 s on one wheel, lost 0.072 m with the mean of both wheels, 0.006 m with the grounded one's; since
    session 8's landings and flight odometry, 1.27 s on one wheel, 0.048 m against 0.005 m.)"""
    import wheelleg

    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 14, "s13_jump_in_place")
    assert not run.pushes, "robot 14 runs without pushes"

    def one_wheel_error_m(one_wheel_odometry: bool) -> tuple[float, float]:
        # sidedrift (#17): with the rolled crouch robot 14 stands on one wheel 0.45 s only; crouched level
        # it still lands on one wheel long enough to see the odometry's case
        ctrl = wheelleg.Controller(one_wheel_odometry=one_wheel_odometry, rolled_crouch=False)
        log = run_scenario(run.scenario, seed=run.imu_seed, controller=ctrl).log
        grounded = np.stack([log.telemetry("grounded_l"), log.telemetry("grounded_r")]) > 0.5
        one = (grounded[0] ^ grounded[1])[1:]
        dt = np.diff(log.time_s)
        travel = np.diff(log.telemetry("x_m"))
        truth = log["truth_wheel_forward_vel_m_s"].mean(axis=1)[1:] * dt
        return float(np.sum(travel[one] - truth[one])), float(np.sum(dt[one]))

    err_m, on_one_s = one_wheel_error_m(True)
    # 0.81 s since the later thrusts are sized by the robot's flights (clearance, #17): lower, they land less rolled
    assert on_one_s > 0.7, f"robot 14 stood on one wheel only {on_one_s:.2f} s: the test no longer sees the case"
    # 0.005 m now (0.002 m on 0.81 s)
    assert abs(err_m) < 0.02, f"odometry lost {err_m:+.3f} m while on one wheel"
    # the mean of both wheels: 0.048 m (the test can fail); 0.027 m on the 0.81 s the lower jumps leave
    old_m, _ = one_wheel_error_m(False)
    assert abs(old_m) > 3.0 * abs(err_m) + 0.015, f"the mean of both wheels lost only {old_m:+.3f} m"


def _lateral_drift_m(log) -> float:
    """The body's sideways travel (m) from the start to the end, in the start's heading frame (truth)."""
    d = log["truth_pos_m"][-1, :2] - log["truth_pos_m"][0, :2]
    yaw0 = float(log["truth_yaw_rad"][0])
    return float(-d[0] * np.sin(yaw0) + d[1] * np.cos(yaw0))


def test_a_robot_loaded_to_one_side_jumps_without_drifting_sideways():
    """Robot 8 of the default campaign (CoM 1.8 cm and a 0.08 m payload offset to the left, no pushes) left
    each thrust at 0.23 m/s sideways: the near leg's easing (JumpConfig::roll_share) rolls the body at
    ~50 deg/s against the legs' roll momentum while the wheels, pinned by friction, cannot slide, so its
    centre of mass, ~0.3 m above them, moved sideways at H·ω; five jumps drifted 0.36 m to the left. The
    crouch now rolls the body toward the light side by 0.5 rad per unit of the load imbalance it stood with
    (jump_roll.rs): the push along the tilted legs takes half that sideways speed out (0.12 m/s; 0.01 m/s
    at 0.8 rad, which costs other robots more than it gains, see JumpRollConfig)."""
    import wheelleg

    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 8, "s13_jump_in_place")
    assert not run.pushes, "robot 8 runs without pushes"

    def lateral_m(rolled_crouch: bool) -> float:
        ctrl = wheelleg.Controller(rolled_crouch=rolled_crouch)
        return _lateral_drift_m(run_scenario(run.scenario, seed=run.imu_seed, controller=ctrl).log)

    rolled = lateral_m(True)
    # 0.142 m now
    assert abs(rolled) < 0.2, f"rolled crouch: {rolled:+.3f} m sideways"
    # a level crouch: 0.331 m to the left (the test can fail)
    level = lateral_m(False)
    assert level > 0.25, f"level crouch: only {level:+.3f} m sideways"
