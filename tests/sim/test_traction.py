"""Traction control on the bump field (issue 17, rust/core/src/controller/traction.rs).

A robot of the default campaign on its most slippery floor (sample 25: μ = 0.40, no pushes) fell
on s07b: a wheel stopped against a 2.4 cm bump spun up to ~3.5 m/s of slip, the yaw loop, saturated
at 3 N·m (a wheel's grip there is ~0.45 N·m), took the other wheel's balance torque, the legs tilted
back by 0.4 rad and the robot went over. With each wheel's torque held to the grip the slipping wheel
showed (and the yaw loop given only what the balance leaves), the same robot crosses the field.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import wheelleg
from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import run_scenario

DEFAULT = Path(__file__).resolve().parents[2] / "campaigns" / "default.toml"
SCENARIO = "s07b_roll_bumps"
#: campaign samples (μ 0.40, unpushed) that fell on the bumps before traction control
FELL = (25, 54)


def _run(sample: int, **knobs):
    run = make_run(load_campaign(DEFAULT), sample, SCENARIO)
    assert run.params["robot.floor_friction"] < 0.45 and not run.pushes, "the sample is no longer the slippery unpushed robot"
    return run_scenario(run.scenario, seed=run.imu_seed, controller=wheelleg.Controller(**knobs))


def _criterion(result, label: str):
    return next(c for c in result.criteria if c.label == label)


def _peak_slip_m_s(result) -> float:
    log = result.log
    t = log["time_s"]
    up = np.abs(log["truth_pitch_rad"]) < 0.6  # before a fall
    w = (t >= 1.0) & np.minimum.accumulate(up)
    return float(np.max(np.abs(log["truth_wheel_slip_m_s"][w])))


@pytest.mark.parametrize("sample", FELL)
def test_a_slippery_campaign_robot_crosses_the_bumps(sample: int):
    result = _run(sample)
    assert _criterion(result, "no fall").passed, "fell"
    # (its roll over the bumps: 1.98 and 1.80 deg, within the scenario's 2 deg)
    assert _criterion(result, "body roll over the bumps").value < 2.5
    # the wheels grip again instead of spinning up (without traction control: 2.8-3.5 m/s; with it
    # 1.1 and 0.8 m/s while μ̂ ratcheted to its 0.3 floor at once, 1.76 and 1.10 m/s since it does not)
    assert _peak_slip_m_s(result) < 2.2


@pytest.mark.parametrize("sample", FELL)
def test_without_traction_control_it_falls(sample: int):
    result = _run(sample, traction=False)
    assert _criterion(result, "no fall").passed is False, "traction control is no longer what keeps this robot up"
    assert _peak_slip_m_s(result) > 2.0
    assert np.all(result.log.telemetry("traction_mu") >= 2.0), "the knob leaves the friction unknown"


#: campaign samples (μ 0.41-0.46, unpushed) that fell on the bumps with a μ̂ ratcheted to its floor
RATCHETED = (23, 79)


@pytest.mark.parametrize("sample", RATCHETED)
def test_the_friction_estimate_stays_near_the_floor_it_is_on(sample: int):
    """A wheel spinning down at the cap's own torque taught μ̂ 0.9x of itself every period, down to
    `mu_min` 0.3 on every slippery robot (median over 4-10 s: 0.30-0.31 on these two, μ 0.41 and 0.46):
    the cap then starved the balance and the yaw, and both fell. Learning only while a spin keeps up,
    part of the way, μ̂ stays at 1.1-1.5x the floor's μ (the slips read high: the peak torque of the
    latency window) and both cross the field."""
    run = make_run(load_campaign(DEFAULT), sample, SCENARIO)
    mu = run.params["robot.floor_friction"]
    assert mu < 0.5 and not run.pushes, "the sample is no longer a slippery unpushed robot"
    result = run_scenario(run.scenario, seed=run.imu_seed, controller=wheelleg.Controller())
    assert _criterion(result, "no fall").passed, "fell"
    t, mu_hat = result.log["time_s"], result.log.telemetry("traction_mu")
    assert np.min(mu_hat) < 2.0, "no slip was seen: the test no longer exercises the estimate"
    assert np.median(mu_hat[t > 4.0]) >= 0.9 * mu, "μ̂ reads below the floor's friction"
