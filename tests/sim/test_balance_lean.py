"""The lean a robot balances at, found from the pose right after enable (controller/balance_lean.rs, issue 17).

Each case is one default-campaign run, exactly as `wheelleg run SCENARIO --campaign
tests/sim/campaign_robots_default.toml --sample K` runs it (robot, latency, IMU seed; not pushed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen


def _forward_m(log, t_s: float) -> float:
    """The base's travel along its start heading from t = 0 to `t_s` (m)."""
    t, p, yaw0 = log["time_s"], log["truth_pos_m"], float(log["truth_yaw_rad"][0])
    i = int(np.searchsorted(t, t_s))
    d = p[i, :2] - p[0, :2]
    return float(d[0] * np.cos(yaw0) + d[1] * np.sin(yaw0))


# robot 90: 0.62 kg of payload at the plate's rear edge (-0.126 m) and its CoM 1.5 cm back: it balances with its
# legs leaning 11°. Before the lean was learnt (the LQR held it with a position error of 0.30 m) it rolled 0.216 m
# back in the first second and 0.62 m over s13's five jumps (drift 0.69 m, bound 0.25 m); now 0.04 m and
# 0.01 m (drift 0.12 m, the rest sideways).
def test_an_offset_robot_finds_its_lean_without_rolling_far():
    """From the keyframe (legs vertical) the robot accelerates to hold its pose; the acceleration and the legs'
    angle read the lean within ~0.1 s (balance_lean::static_offset_m), so the wheels go under the centre of mass
    after a few centimetres instead of the roll a position error needs to grow to the lean's torque."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 90, "s13_jump_in_place")
    assert not run.pushes
    result = run_scenario(run.scenario, seed=run.imu_seed)
    log = result.log
    first_s = abs(_forward_m(log, 1.0))
    assert first_s < 0.1, f"rolled {first_s:.3f} m along its heading in the first second (0.216 m without the lean)"
    end = abs(_forward_m(log, float(log["time_s"][-1])))
    assert end < 0.1, f"{end:.3f} m along its heading after five jumps (0.62 m without the lean)"
    lean_m = log.telemetry("balance_lean_m")
    assert 0.02 < float(lean_m[-1]) < 0.05, f"lean {lean_m[-1]:.4f} m (it balances at ~0.034 m)"
