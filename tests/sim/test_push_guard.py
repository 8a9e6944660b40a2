"""The edge push after a false lift-off (controller/edge.rs, EdgeConfig::push_guard_rise_m).

Robot 152 of the default campaign (tests/sim/campaign_robots_default.toml, frozen) rolling over
s07b's bumps at 0.48 m/s had a lift-off declared on a bump with its wheels still carrying 8-21 N
(session 9's campaign); the edge machine took it for a slow roll-off and pushed. On today's
detector that robot sees no lift-off there, so the test reads the lift-off threshold up to 9 N
(`Controller(liftoff_n=9)`), which declares the same false lift-off at 8.296 s. Without the guard
the push ran its full 0.156 s into the tuck with the wheels on the floor; with it the push ends
when the body has risen 1 cm (the legs swinging back on the ground lift it; off an edge it falls).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import wheelleg
from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"

#: the edge machine's telemetry codes (EdgeState::code, the order of EdgeState::ALL)
EDGE_CODES = {name: code for code, name in enumerate(("Ground", "Landed", "Push", "Tuck", "Brace", "Fall"))}


def test_a_push_on_a_bump_that_lifts_the_body_ends_before_the_tuck():
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 152, "s07b_roll_bumps")
    result = run_scenario(run.scenario, seed=run.imu_seed, controller=wheelleg.Controller(liftoff_n=9.0))
    states = np.round(result.log.telemetry("edge_state")).astype(int)
    dt_s = float(np.median(np.diff(result.log["time_s"])))
    pushing = states == EDGE_CODES["Push"]
    assert pushing.any(), "the precondition: a false lift-off on a bump starts the push"
    starts = np.flatnonzero(np.diff(pushing.astype(int)) == 1) + 1
    ends = np.flatnonzero(np.diff(pushing.astype(int)) == -1) + 1
    assert len(starts) == len(ends) >= 1
    floor_n = result.log["truth_normal_force_n"].sum(axis=1)
    for s, e in zip(starts, ends):
        # the precondition: the lift-off was false, the floor carried the wheels through the push
        assert (floor_n[s:e] > 0.0).all(), f"a real flight at {s * dt_s:.3f} s"
        assert (e - s) * dt_s <= 0.06, f"the push at {s * dt_s:.3f} s lasted {(e - s) * dt_s:.3f} s"
        assert states[e] == EDGE_CODES["Landed"], f"the push at {s * dt_s:.3f} s went on to {states[e]}"
    assert not (states == EDGE_CODES["Tuck"]).any()
