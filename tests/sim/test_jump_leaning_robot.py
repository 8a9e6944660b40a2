"""The jump on a robot whose centre of mass is not over its hips (issue 17: a campaign robot, 2 cm of
CoM offset). Such a robot balances with its legs leaning; before the thrust pushed vertically
(jump::JumpConfig::thrust) it pushed along the leaning legs and left the ground at 0.26 m/s,
spinning, and landed 15 deg nose-up."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

THRUST, RETRACT = 2, 3  # JumpState::code() of Thrust and Retract (rust/core/src/controller/jump.rs)


def _leaning_run(tmp_path: Path):
    f = tmp_path / "leaning.toml"
    f.write_text(
        'description = "one robot, CoM 2 cm ahead of the hips"\nscenarios = ["s13_jump_in_place"]\nsamples = 1\nseed = 1\n'
        '[robot]\ncom_x_m = { dist = "choice", values = [0.02] }\n'
    )
    run = make_run(load_campaign(f), 0, "s13_jump_in_place")
    return run_scenario(run.scenario, seed=run.imu_seed)


def test_a_leaning_robot_takes_off_vertically_and_lands_flatter(tmp_path: Path):
    result = _leaning_run(tmp_path)
    log = result.log
    state = log.telemetry("jump_state")
    ends = np.flatnonzero((state[:-1] == THRUST) & (state[1:] == RETRACT)) + 1
    assert len(ends) == 5, f"{len(ends)} thrusts"
    speed = np.abs(log["truth_forward_vel_m_s"][ends])
    # pushed along the leaning legs: 0.17-0.26 m/s; vertically: ~0.05 m/s
    assert np.max(speed) < 0.12, f"take-off speeds {np.round(speed, 3)} m/s"
    pitch = next(f for f in result.criteria if f.label == "landings: |pitch| peak")
    # along the legs 15.1 deg; vertically 11.1 deg (the nominal robot: ~2 deg)
    assert pitch.value < 13.5, f"landing |pitch| peak {pitch.value:.1f} deg"
    assert not math.isnan(pitch.value)


DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen


def test_a_robot_loaded_to_one_side_extends_both_legs_together():
    """Campaign robot 8 (CoM 1.8 cm and a 0.18 kg payload 8 cm to one side, no pushes) loads one wheel
    more: with both legs thrusting at the hips' limit the lighter-loaded leg ran ahead (1.8 cm at the
    stroke's end), rolled the body 3.4 deg and threw the robot sideways at 0.28 m/s, 0.15 m per jump
    that no wheel can roll back (0.76 m after five). The leg ahead now gives up its thrust
    (jump::JumpConfig::thrust_sync): the legs stay within 6 mm, and the robot strays 0.45 m at most."""
    run = make_run(load_campaign(DEFAULT_CAMPAIGN), 8, "s13_jump_in_place")
    assert not run.pushes, "robot 8 runs without pushes"
    log = run_scenario(run.scenario, seed=run.imu_seed).log
    thrust = log.telemetry("jump_state") == THRUST
    apart = log.telemetry("l0_m_l") - log.telemetry("l0_m_r")
    # sidedrift (#17): the crouch is rolled (jump_roll.rs), so the legs keep the difference the thrust began with
    starts = np.flatnonzero(thrust[1:] & ~thrust[:-1]) + 1
    began = apart[starts[np.searchsorted(starts, np.flatnonzero(thrust), side="right") - 1]]
    lead = np.abs(apart[thrust] - began)
    # both legs at the limit alike: 18 mm apart at the stroke's end; synchronised: 5-6 mm
    assert np.max(lead) < 0.01, f"legs {np.max(lead) * 1000:.1f} mm apart in the thrust"
    xy = log["truth_pos_m"][:, :2]
    moved = float(np.max(np.linalg.norm(xy - xy[0], axis=1)))
    # before: 0.76 m (mostly sideways), now 0.45 m
    assert moved < 0.6, f"moved {moved:.2f} m over the five jumps"
