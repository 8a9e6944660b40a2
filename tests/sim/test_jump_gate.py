"""A jump asked for while a push speeds the robot up waits for the push to be over (issue 17, s13 pushed runs).

The crouch shortens the legs at once; asked for while a push accelerated the robot (campaign robot 119,
jump 5: an 11.4 N sideways, 8.9 N backward push 0.1 s before the request, the robot at -0.23 m/s and
speeding up at 1.9 m/s², one wheel unloaded) it lifted both wheels off in the crouch and the body pitched
9.2 deg. The request is now held until the robot's speed is steady and its body still, at most 0.5 s
(`controller/jump_gate.rs`). The case runs exactly as `wheelleg run s13_jump_in_place --campaign
tests/sim/campaign_robots_default.toml --sample 119` runs it.
"""

from __future__ import annotations

import numpy as np
from test_jump_landing import lands_within_the_bound

JUMP_5_REQUEST_S = 11.0  # s13's fifth request
CROUCH = 1  # JumpState::Crouch's telemetry code


def test_a_jump_asked_for_in_a_push_waits_for_it_and_lands_within_the_bound():
    result = lands_within_the_bound(119)  # 9.2 deg before the gate, 2.2 deg with it
    log = result.log
    t, state = log["time_s"], log["tel_jump_state"]
    # the case is what it says: the robot was being pushed when the fifth jump was asked for ...
    i = int(np.searchsorted(t, JUMP_5_REQUEST_S))
    accel_m_s2 = np.gradient(log["tel_v_est_m_s"][i - 25 : i + 1], t[i - 25 : i + 1]).mean()
    assert abs(accel_m_s2) > 1.0, f"speeding up at {accel_m_s2:.2f} m/s² when asked: no push"
    # ... and the crouch started once the push was over, not at the request, nor later than 0.5 s after it
    crouch_s = t[i:][state[i:] == CROUCH][0]
    assert JUMP_5_REQUEST_S + 0.02 < crouch_s <= JUMP_5_REQUEST_S + 0.5 + 0.01, f"crouch at {crouch_s:.3f} s"
    assert not any(f.label == "never falls" and not f.passed for f in result.figures)
