"""A jump's travel estimate through the thrust and the flight (issue 17, s13's drift part (c)).

Over the default campaign's first 32 unpushed s13 robots (160 jumps) the controller's travel `x_m`
lost 2.2 cm median, 3.8 cm at the 90th percentile, against the wheels' true travel between a jump's
thrust and its touchdown: the flight held the speed the thrust began at, but the balance law's wheel
torque during the 80 ms stroke pushes the floor and the centre of mass left 0.05-0.11 m/s off it;
and the hips were taken for the centre of mass while the legs swing 31 % of the mass about it. Now
the take-off speed adds the floor's push measured from the wheel torques by momentum, and the wheels
swing about the ballistic centre of mass (rust/core/src/controller/flight_odometry.rs): 0.5 cm median,
0.9 cm at the 90th percentile.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import wheelleg
from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen
THRUST = 2  # JumpState::code() of Thrust (rust/core/src/controller/jump.rs)


def jump_travel_errors_m(robot: int, flight_odometry: bool, rolled_crouch: bool = True) -> np.ndarray:
    """Per jump: the estimate's travel minus the wheels' true travel (m), from the thrust's start to touchdown."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), robot, "s13_jump_in_place")
    assert not run.pushes, f"robot {robot} runs without pushes"
    log = run_scenario(
        run.scenario, seed=run.imu_seed, controller=wheelleg.Controller(flight_odometry=flight_odometry, rolled_crouch=rolled_crouch)
    ).log
    state = log.telemetry("jump_state")
    airborne = log.telemetry("airborne") > 0.5
    x = log.telemetry("x_m")
    dt = np.diff(log.time_s, prepend=log.time_s[0])
    truth = np.cumsum(log["truth_wheel_forward_vel_m_s"].mean(axis=1) * dt)
    errors = []
    for start in np.flatnonzero((state[1:] == THRUST) & (state[:-1] != THRUST)) + 1:
        liftoff = start + int(np.argmax(airborne[start:]))
        touchdown = liftoff + int(np.argmin(airborne[liftoff:]))
        assert airborne[liftoff] and touchdown > liftoff, f"robot {robot}: a jump at {log.time_s[start]:.2f} s never flew"
        errors.append((x[touchdown] - x[start]) - (truth[touchdown] - truth[start]))
    assert len(errors) == 5, f"robot {robot}: {len(errors)} jumps"
    return np.array(errors)


@pytest.mark.parametrize("robot", [44, 115])
def test_the_travel_through_a_jump_is_the_wheels(robot: int):
    """Robots 44 and 115 lost 3-5 cm a jump (44: a 0.6 kg payload; 115: the issue's sample, 12 cm after
    five jumps); now under 2 mm each."""
    # sidedrift (#17): crouched rolled (jump_roll.rs) robot 44 loses 0.2-0.4 cm a jump, 115 0-0.23 cm;
    # crouched level 0.02-0.1 cm and 0.07-0.29 cm
    err = jump_travel_errors_m(robot, True)
    assert np.max(np.abs(err)) < 0.01, f"robot {robot}: travel lost per jump {np.round(err, 4)} m"
    level = jump_travel_errors_m(robot, True, rolled_crouch=False)
    assert np.max(np.abs(level)) < 0.01, f"robot {robot}, crouched level: travel lost per jump {np.round(level, 4)} m"
    # the thrust-start speed held, the hips for the centre of mass, crouched level: 2.9-5.0 cm (the test can
    # fail); since session 9's merges (main alone too; the later jumps sized by the robot's flights are
    # shorter and carry the speed error for less time) robot 44 0.4-0.7 cm (median 0.62, 10x the fix's),
    # robot 115 0.7-2.7 cm (median 1.2, 5x)
    old = jump_travel_errors_m(robot, False, rolled_crouch=False)
    old_m, fixed_m = float(np.median(np.abs(old))), float(np.median(np.abs(level)))
    assert old_m > max(0.004, 3.0 * fixed_m), f"robot {robot}: without the fix only {np.round(old, 4)} m"
