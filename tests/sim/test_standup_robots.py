"""The stand-up on campaign robots whose load sits behind the axle (issue 17: s01 on the default campaign).

Before the stand-up followed the measured body (rust/core/src/controller/standup.rs) both robots here
stayed down: with the CoM 2 cm behind the axle the pitch reference, walked on a clock, ran ahead of a body
that had not moved and the law's pitch term swung the legs forward (never balanced, never in Balance);
with 0.55 kg on the rear of the top plate the robot rose in 0.68 s but balances with its legs off
vertical, which the old hand-over test (|theta| < 0.05 rad) waited for until 2.21 s (the default
campaign's robot 34, legs 9 deg off, never: the stand-up timed out at 4 s and the torque went off).
Now: balanced in 0.48 / 0.71 s, Balance at 0.66 / 0.49 s.

A robot rising from its rear bumper rolls back (the wheels swing the legs under the body); a heavy,
rear-loaded one at up to 1.7 m/s, and with the set point at upright the lean that brakes that travel put
the body 2-3 deg past upright (s01's pitch overshoot, 46 of the default campaign's 200 robots). The
stand-up now holds the set point toward the side it came from in proportion to the speed
(standup.rs `Rise::update_hold`): the robot below (CoM 2 cm behind and 0.4 kg on the rear of the top
plate) overshot 2.3 deg without it, 0.003 deg with it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheelleg import model as wm
from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario
from wheelleg.sim.rise_bound import lying_lean

BALANCE = 2  # Mode::Balance.code() (rust/core/src/controller/mode.rs)

ROBOTS = {
    "CoM 2 cm behind the axle": 'com_x_m = { dist = "choice", values = [-0.02] }\n',
    "0.55 kg on the rear of the top plate": (
        'payload_kg = { dist = "choice", values = [0.55] }\npayload_x_m = { dist = "choice", values = [-0.11] }\n'
    ),
}


def _stand_up(tmp_path: Path, robot_keys: str):
    f = tmp_path / "robot.toml"
    f.write_text(
        'description = "one robot with its load behind the axle"\nscenarios = ["s01_stand_up"]\nsamples = 1\n'
        f"seed = 1\n[robot]\n{robot_keys}"
    )
    run = make_run(load_campaign(f), 0, "s01_stand_up")
    return run_scenario(run.scenario, seed=run.imu_seed)


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_a_robot_with_its_load_behind_the_axle_stands_up_and_hands_over(tmp_path: Path, robot: str):
    result = _stand_up(tmp_path, ROBOTS[robot])
    by_label = {c.label: c for c in result.criteria}
    settle = by_label["balanced within 1.5 s"]
    assert settle.passed, f"{robot}: balanced after {settle.value_text()}"
    assert by_label["standing from 1.5 s on"].passed, f"{robot}: down again after 1.5 s"
    mode = result.log.telemetry("mode")
    reached = np.flatnonzero(mode == BALANCE)
    assert len(reached) > 0, f"{robot}: the stand-up never handed over to Balance"
    t_balance = float(result.log.time_s[reached[0]])
    # the hand-over within the stand-up's own 1.5 s (the old test: 2.21 s for the payload, never for the CoM)
    assert t_balance < 1.5, f"{robot}: Balance only at {t_balance:.2f} s"
    assert np.all(mode[reached[0] :] == BALANCE), f"{robot}: left Balance after the hand-over"


def test_a_rear_loaded_robot_brakes_its_roll_back_without_leaning_past_upright(tmp_path: Path):
    keys = (
        'com_x_m = { dist = "choice", values = [-0.02] }\npayload_kg = { dist = "choice", values = [0.4] }\n'
        'payload_x_m = { dist = "choice", values = [-0.11] }\n'
    )
    result = _stand_up(tmp_path, keys)
    by_label = {c.label: c for c in result.criteria}
    overshoot = by_label["pitch overshoot"]
    assert overshoot.passed, f"past upright by {overshoot.value_text()} (s01 allows 1 deg)"
    assert by_label["balanced within 1.5 s"].passed, f"balanced after {by_label['balanced within 1.5 s'].value_text()}"
    assert by_label["standing from 1.5 s on"].passed, "down again after 1.5 s"


def _s01_criteria(sample: int) -> dict:
    """The criteria of the default campaign's robot `sample` standing up (s01), by label."""
    campaign = load_campaign(Path(__file__).parents[2] / "campaigns" / "default.toml")
    run = make_run(campaign, sample, "s01_stand_up")
    return {c.label: c for c in run_scenario(run.scenario, seed=run.imu_seed).criteria}


# The default campaign's robots 32, 47 and 78 (rear payloads of 0.3-0.5 kg, μ 0.8-1.1): with the legs'
# reference extended at the balance rate (0.4 m/s) through the rise, the legs pushed the body up as it
# turned upright, the hips rose at 1.2 m/s, the legs hit their extension stop and the wheels left the floor
# for ~0.15 s while the body turned on at -185 deg/s: 6.7 / 3.8 / 6.2 deg past upright. The rise now extends
# them at `StandUpConfig::rise_leg_rate_m_s` (0.25 m/s): 0 deg on all three (other robots still hop: 29, 48,
# 55, 88 of 0-127; at 0.1 m/s the legs lag so far that 40 robots overshoot, so this is a bound, not a cure).
@pytest.mark.parametrize("sample", [32, 47, 78])
def test_a_campaign_robot_that_hopped_on_the_rise_stays_on_its_wheels(sample: int):
    by_label = _s01_criteria(sample)
    overshoot = by_label["pitch overshoot"]
    assert overshoot.passed, f"robot {sample}: past upright by {overshoot.value_text()} (s01 allows 1 deg)"
    assert by_label["standing from 1.5 s on"].passed, f"robot {sample}: down again after 1.5 s"


# The default campaign's robots 55, 88 and 163 (rear payloads of 0.35-0.77 kg, μ 1.0-1.1): with the wheels of
# legs still out bounded to 1.5 N·m the legs came under the body late (|θ| < 0.35 rad only after 0.16 s, the
# LQR asking 9 N·m all the while), and the bound's end released the whole of it at once: the robot ran back at
# 1.5 m/s, the leg torque saturated braking it and the body turned through upright at -185 deg/s, 2.3 / 5.9 /
# 4.2 deg past it. At `StandUpConfig::rise_lying_wheel_max_nm` (now 3 N·m) the wheels bring the legs under the
# body by 0.2 s, when the LQR's own torque has fallen below the bound: 0.05 deg (robot 88).
@pytest.mark.parametrize("sample", [55, 88, 163])
def test_a_heavy_rear_loaded_campaign_robot_rises_without_turning_past_upright(sample: int):
    by_label = _s01_criteria(sample)
    overshoot = by_label["pitch overshoot"]
    assert overshoot.passed, f"robot {sample}: past upright by {overshoot.value_text()} (s01 allows 1 deg)"
    assert by_label["balanced within 1.5 s"].passed, f"robot {sample}: balanced after {by_label['balanced within 1.5 s'].value_text()}"
    assert by_label["standing from 1.5 s on"].passed, f"robot {sample}: down again after 1.5 s"


def _lying_lean(hip_rad: float, hip_e_rad: float) -> tuple[float, float]:
    """The nominal robot on its rear bumper with both legs' hips held (rad off the stop): (d/h, the wheels'
    share of the weight), the package's statics (wheelleg.sim.rise_bound)."""
    lean = lying_lean(wm.load("scene.xml"), hip_rad, hip_e_rad)
    return lean.d_over_h, lean.wheel_weight_share


def test_no_pose_on_the_rear_bumper_needs_less_floor_friction_than_lying():
    """README, Limits: lifting the rear bumper, the wheels' friction (at most μN, h below the centre of mass) must
    turn the robot against their normal force's moment N·d, so a rise needs μ ≥ d/h; the default campaign's
    robots that never stand are exactly those with μ < d/h − 0.02 of the lying pose (16 of 200). The hips cannot
    lower d/h with the bumper down: they can only lift the body's front, which turns it further nose-up about
    the bumper and moves the centre of mass back toward it."""
    lying, share = _lying_lean(0.0, 0.0)
    assert 0.40 < lying < 0.48, f"the nominal robot lying: d/h {lying:.3f} (README: 0.44)"
    assert 0.6 < share < 0.9, f"the wheels carry {share:.2f} of the weight lying"
    for hips in [(0.0, 0.4), (0.4, 0.0), (0.4, 0.4), (0.8, 0.8)]:
        lean, _ = _lying_lean(*hips)
        assert lean > lying, f"hips {hips} rad off the stop: d/h {lean:.3f} <= lying {lying:.3f}"


def test_the_hand_over_waits_for_the_roll_back_to_be_braked():
    """The default campaign's robot 29 (μ 0.49, 0.01 above its rise bound; hips at 0.87 strength) rose rolling
    back at 1.1 m/s and met the hand-over's tests at -0.68 m/s with the set point still held 4.1 deg toward
    the side it came from (`Rise::update_hold`); `Balance` has no hold, so the braking lean went at once and
    the body crossed upright by 1.06 deg. The hand-over now waits for the hold to fall below
    `StandUpConfig::done_hold_rad` (the robot under 0.2 m/s): 0 deg, balanced at 0.66 s (0.86 s before)."""
    by_label = _s01_criteria(29)
    overshoot = by_label["pitch overshoot"]
    assert overshoot.passed, f"robot 29: past upright by {overshoot.value_text()} (s01 allows 1 deg)"
    assert by_label["standing from 1.5 s on"].passed, "robot 29: down again after 1.5 s"


# The default campaign's robots 16, 112, 56 (balanced only at 1.70 / 1.58 / 1.51 s) and 96 (1.27 deg past
# upright): the balance lean (rust/core/src/controller/balance_lean.rs) settled from the hand-over on, while
# the robot was still driving its rise's travel back to the stand-up's hold point (0.2-0.4 m/s): robot 16
# (0.96 m rolled back) had its hold point follow it at 4/s, the law's error (clamped at 0.4 m) swept to 0 in
# ~0.25 s and the pitch rate reached 24 deg/s at 1.68 s; robot 96 took up its -20 mm lean in 0.2 s at 0.4 m/s.
# The settling is for a robot enabled standing (at its hold point, its roll not yet begun): after a rise from
# lying there is none, and at rest the position error that holds the lean is moved onto it without a torque
# step (`BalanceLean::after_rise`, the rest's transfer): 0.67 / 0.63 / 0.94 s, 0.42 deg.
@pytest.mark.parametrize("sample", [16, 112, 56, 96])
def test_a_robot_that_rolled_back_on_its_rise_settles_its_lean_only_once_back_at_rest(sample: int):
    by_label = _s01_criteria(sample)
    settle = by_label["balanced within 1.5 s"]
    assert settle.passed, f"robot {sample}: balanced after {settle.value_text()}"
    overshoot = by_label["pitch overshoot"]
    assert overshoot.passed, f"robot {sample}: past upright by {overshoot.value_text()} (s01 allows 1 deg)"
    assert by_label["standing from 1.5 s on"].passed, f"robot {sample}: down again after 1.5 s"
