"""The speed reference through a slip (issue 17, rust/core/src/controller/estimator.rs SlipFollow).

Default-campaign robot 37 on the bump field (s07b, 0.5 m/s, payload 0.77 kg): the bumps set the
slip flag every 0.1-0.5 s, and the speed reference, set to the estimate at every slip, never got
back to the command before the next one reset it to the speed the bumps had pushed the body to: it
ratcheted to 2.0 m/s and the body reached 1.93-2.05 m/s. Now only a slip after the reference has
sat at the command follows the estimate (a push still moves the robot, s08a); the ones that recur
only bring it nearer the command: the body's peak is 0.96 m/s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import wheelleg
from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

DEFAULT = Path(__file__).resolve().parents[2] / "campaigns" / "default.toml"


def test_the_bumps_do_not_ratchet_the_speed_reference():
    run = make_run(load_campaign(DEFAULT), 37, "s07b_roll_bumps")
    assert run.params["robot.payload_kg"] > 0.7, "the sample is no longer the loaded robot"
    result = run_scenario(run.scenario, seed=run.imu_seed, controller=wheelleg.Controller())
    log = result.log
    w = log["time_s"] >= 1.5
    v_ref = float(np.max(log["tel_v_ref_m_s"][w]))
    v = float(np.max(log["truth_forward_vel_m_s"][w]))
    assert v_ref < 1.2, f"speed reference ratcheted to {v_ref:.2f} m/s (command 0.5)"
    assert v < 1.2, f"body reached {v:.2f} m/s (command 0.5)"
