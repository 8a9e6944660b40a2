"""A robot that leaves the ground turning lands with its wheels near its centre of mass (issue 17, s13 falls).

Campaign robot 153 (0.8 kg payload 12 cm back) is pushed forward (11.2 N for 0.09 s) in its second
jump's flight: the whole robot turns at ~1.5 rad/s, which the wheels' speed range cannot take up. The
flight's pitch hold swung the legs against the body's pitch error until the wheels touched down 0.74 rad
behind the vertical, and the landing impulse tipped it over (42.5 deg, a fall, three jumps lost). The
flight's leg target now stays within `LandingLeanConfig::max_dev_rad` of the landing lean in the world
(`controller/landing_lean.rs`): its legs stay within 0.45 rad of the vertical and it lands within the bound.
Since the thrust's wheels give 0.65 of the balance's torque (`JumpConfig::thrust_wheel_scale`, pushland) it
leaves the ground turning less: its wheels reach 36 of their 45 rad/s in that flight, its legs 0.36 rad. The case runs
exactly as `wheelleg run s13_jump_in_place --campaign tests/sim/campaign_robots_default.toml --sample 153`.
"""

from __future__ import annotations

import numpy as np
from test_jump_landing import lands_within_the_bound

JUMP_2 = (3.5, 5.0)  # s13's second jump, request to the end of its clearance window (s)
LAND = 4  # JumpState::Land's telemetry code


def test_a_robot_pushed_in_its_flight_lands_with_its_wheels_near_the_centre_of_mass():
    result = lands_within_the_bound(153)
    assert not any(f.label in ("never falls", "jumps that landed") and not f.passed for f in result.figures)
    log = result.log
    t = log["time_s"]
    flight = (t > JUMP_2[0]) & (t < JUMP_2[1]) & (log["tel_jump_state"] == LAND)
    # the case is what it says: the robot turns in the air faster than the wheels can take up, so the
    # legs, held to the body's pitch, would swing far off the vertical (0.74 rad at touchdown before)
    assert np.abs(log["tel_theta_rad_l"][flight]).max() > 0.25
    assert (np.abs(log["sensor_motor_velocity_rad_s"][flight][:, 4:6]) > 30.0).any(), "wheels not near their speed bound"
    assert np.abs(log["tel_theta_rad_l"][flight]).max() < 0.5, "the legs swung far off the landing lean"
