"""The factory calibration (issue 17): hip zeros on the stops and the IMU mounting on a level stand,
run by the core's routines through the plant (wheelleg.sim.calibration), and what it does for a run."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import wheelleg
from wheelleg.sim import ScenarioError, load_scenario, run_scenario
from wheelleg.sim.calibration import FACTORY_SEED, CalibrationFailed, calibrate
from wheelleg.sim.plant import MOTOR_ZERO_RAD
from wheelleg.sim.plant_model import PlantModel

#: a campaign-sized robot: hip zeros and IMU mounting up to 2° off
OFFSETS_RAD = (0.02, -0.03, 0.01, 0.034)
MISALIGNMENT_RAD = (0.03, -0.025, 0.01)


def _plant() -> PlantModel:
    return dataclasses.replace(PlantModel.typical(), hip_encoder_offset_rad=OFFSETS_RAD, imu_misalignment_rad=MISALIGNMENT_RAD)


def _tilt_rad(rotvec) -> np.ndarray:
    """The body's z axis seen through rotation `rotvec` (the tilt part of a mounting)."""
    r = np.asarray(rotvec, dtype=float)
    a = np.linalg.norm(r)
    k = r / a
    z = np.array([0.0, 0.0, 1.0])
    return z * math.cos(a) + np.cross(k, z) * math.sin(a) + k * np.dot(k, z) * (1 - math.cos(a))


def test_the_calibration_recovers_the_robots_offsets_to_its_residuals():
    """The routines never see the plant's offsets; what they find differs from them by the backlash
    and stop compliance (hips, < 0.3°) and the accelerometer's bias at that power-up (IMU, < 0.5°;
    its yaw from the second pose)."""
    cal = calibrate(None, _plant(), seed=FACTORY_SEED)
    found = np.array(cal.hip_zero_rad) - MOTOR_ZERO_RAD[:4]
    err = found - np.array(OFFSETS_RAD)
    print("hip zero residuals, deg:", np.degrees(err).round(3))
    assert np.all(np.abs(err) < math.radians(0.3)), np.degrees(err)
    # the board's z axis in the body frame, truth vs found: the tilt is what gravity can show
    angle = math.acos(np.clip(np.dot(_tilt_rad(MISALIGNMENT_RAD), _tilt_rad(cal.imu_rotvec_rad)), -1, 1))
    print(f"IMU tilt residual {math.degrees(angle):.3f} deg, accelerometer spread {cal.accel_std_m_s2:.3f} m/s²")
    assert math.degrees(angle) < 0.5
    # the whole rotation, yaw included (the second pose, lying on a bumper): what is left is the
    # yaw pose's bias and walk residual, not the 0.57° of the board's yaw
    whole = Rotation.from_rotvec(cal.imu_rotvec_rad).inv() * Rotation.from_rotvec(MISALIGNMENT_RAD)
    yaw = whole.as_rotvec()[2]
    print(f"IMU rotation residual {math.degrees(whole.magnitude()):.3f} deg, yaw {math.degrees(yaw):+.3f} deg")
    assert math.degrees(whole.magnitude()) < 0.5 and abs(yaw) < 0.2 * MISALIGNMENT_RAD[2]
    stored = wheelleg._native.decode_config_record(cal.record)
    assert stored["hips_calibrated"] and stored["imu_calibrated"]
    assert np.allclose(stored["hip_zero_rad"], cal.hip_zero_rad) and np.allclose(stored["imu_rotvec_rad"], cal.imu_rotvec_rad)


def test_the_record_reaches_the_controller_and_a_bad_one_is_refused():
    cal = calibrate(None, _plant())
    c = wheelleg.Controller()
    c.apply_config_record(cal.record)
    assert np.allclose(c.hip_zero_rad, cal.hip_zero_rad)
    torn = cal.record[:20] + b"\xff" * (len(cal.record) - 20)
    with pytest.raises(ValueError, match="config record rejected: Crc"):
        c.apply_config_record(torn)


def test_a_robot_that_needs_calibration_fails_without_it():
    """2° of IMU mounting: uncalibrated the controller levels the IMU, and the body stands ~2° off
    (s02's |pitch| ≤ 1° fails); calibrated it passes."""
    base = load_scenario("s02_balance_rest")
    sc = dataclasses.replace(base, duration_s=6.0, plant_model=_plant())
    results = {c: run_scenario(dataclasses.replace(sc, calibration=c), seed=0) for c in ("none", "factory")}
    pitch = {c: next(f for f in r.criteria if f.label == "|pitch|") for c, r in results.items()}
    print({c: p.value_text() for c, p in pitch.items()})
    assert not pitch["none"].passed and pitch["factory"].passed
    assert pitch["factory"].value < 0.5 * pitch["none"].value


def test_the_calibration_key_is_validated(tmp_path: Path):
    text = load_scenario("s02_balance_rest").path.read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text('calibration = "workshop"\n' + text)
    with pytest.raises(ScenarioError, match=r"bad.toml: calibration: must be one of factory, none \(got 'workshop'\)"):
        load_scenario(bad)
    good = tmp_path / "good.toml"
    good.write_text('calibration = "none"\n' + text)
    assert load_scenario(good).calibration == "none"
    assert load_scenario("s02_balance_rest").calibration == "factory"


def test_a_campaign_calibrates_each_robot_once_with_its_own_seed(tmp_path: Path):
    from wheelleg.campaign import load_campaign, make_run
    from wheelleg.campaign.spec import CampaignError

    text = (Path(__file__).resolve().parents[2] / "campaigns" / "default.toml").read_text()
    f = tmp_path / "c.toml"
    f.write_text(text.replace("seed = 20261215", 'seed = 20261215\ncalibration = "none"'))
    c = load_campaign(f)
    assert make_run(c, 0, "s02_balance_rest").scenario.calibration == "none"
    f.write_text(text.replace("seed = 20261215", 'seed = 20261215\ncalibration = "never"'))
    with pytest.raises(CampaignError, match=r"calibration: must be one of factory, none \(got 'never'\)"):
        load_campaign(f)
    c = load_campaign(Path(__file__).resolve().parents[2] / "campaigns" / "default.toml")
    runs = [make_run(c, k, s) for k in (0, 1) for s in ("s02_balance_rest", "s13_jump_in_place")]
    assert all(r.scenario.calibration == "factory" for r in runs)
    seeds = [r.scenario.calibration_seed for r in runs]
    assert seeds[0] == seeds[1] and seeds[2] == seeds[3] and seeds[0] != seeds[2]
    assert seeds[0] not in (r.imu_seed for r in runs)


def test_a_board_mounted_far_off_is_refused():
    """8.6° of IMU tilt is not a mounting error the level routine accepts (it bounds 5.7°): the
    factory calibration stops with the core's reason instead of storing it."""
    plant = dataclasses.replace(PlantModel.typical(), imu_misalignment_rad=(0.0, 0.15, 0.0))
    with pytest.raises(CalibrationFailed, match=r"level calibration: NotLevel\(0\.1[45]\d*\)"):
        calibrate(None, plant)


def test_the_second_pose_keeps_a_pitched_body_s_roll_estimate_level():
    """A board turned 2° about the vertical reads a pitched body's pitch θ partly as roll (ε·θ):
    lying pitched 38° (as after a fall, s13 robot 153), the tilt-only mounting leaves 1.8° of roll
    error (ε·θ = 1.3° and the run's accelerometer bias against the calibration's); with the second
    pose's yaw 0.28° (the bias alone)."""
    from wheelleg.sim import calibration as calib
    from wheelleg.sim.metrics import _roll_pitch_of
    from wheelleg.sim.simulation import Simulation

    plant = dataclasses.replace(PlantModel.typical(), imu_misalignment_rad=(0.01, -0.01, 0.035))
    cal = calibrate(None, plant)
    tilt_only = (cal.imu_rotvec_rad[0], cal.imu_rotvec_rad[1], 0.0)
    err = {}
    for name, rotvec in (("with yaw", cal.imu_rotvec_rad), ("tilt only", tilt_only)):
        bench = calib._Bench("hips", start_s=math.inf)  # limp: the robot lies as it fell
        sim = Simulation("scene.xml", controller=bench, plant=plant, calibration=calib._record(cal.hip_zero_rad, rotvec, 500.0))
        sim.reset("lying")
        log = sim.run(4.0)
        late = log["time_s"] >= 3.0
        roll, _ = _roll_pitch_of(log["sensor_imu_quat_wxyz"][late])
        err[name] = math.degrees(float(np.max(np.abs(roll - log["truth_roll_rad"][late]))))
    print({k: f"{v:.3f} deg" for k, v in err.items()})
    assert err["tilt only"] > 1.0 and err["with yaw"] < 0.5


def test_the_turntable_finds_the_gyros_scale():
    """the gyro's scale about z, which no pose at rest shows, from one whole turn on the
    turntable: what is left is the bias the still average leaves and its walk over the turn (< 5e-4,
    0.1° on s15's 229°; the typical gyro's 0.4 % left that turn 0.9° short)."""
    for e in (0.004, -0.01):
        cal = calibrate(None, dataclasses.replace(PlantModel.typical(), gyro_scale_error=e))
        print(f"gyro scale error {e:+.4f}: found {cal.gyro_scale_error:+.5f}")
        assert abs(cal.gyro_scale_error - e) < 5e-4
        stored = wheelleg._native.decode_config_record(cal.record)
        assert stored["gyro_scale_error"] == pytest.approx(cal.gyro_scale_error)
    # a record written before the turntable holds no scale: the gyro is not corrected
    old = wheelleg._native.encode_config_record(hip_zero_rad=[0.0] * 4, hips_calibrated=True, imu_rotvec_rad=[0.0] * 3, imu_calibrated=True)
    assert wheelleg._native.decode_config_record(old)["gyro_scale_error"] is None


def test_without_the_gyros_scale_the_jump_turn_falls_short(monkeypatch: pytest.MonkeyPatch):
    """s15 (1 rad/s for 4 s through a jump, within 0.8° of 229.2°) on the typical plant at
    seed 0: the factory record's gyro scale passes it (0.54°), the same record without it fails (1.45°)."""
    from wheelleg.sim import calibration as calib
    from wheelleg.sim import scenario as scen

    sc = load_scenario("s15_jump_turning")
    cal = scen.scenario_calibration(sc)
    assert cal is not None
    no_scale = dataclasses.replace(cal, record=calib._record(cal.hip_zero_rad, cal.imu_rotvec_rad, sc.control_hz))
    err = {}
    for name, c in (("with scale", cal), ("without", no_scale)):
        monkeypatch.setattr(scen, "scenario_calibration", lambda *_a, c=c, **_k: c)
        r = run_scenario(sc, seed=0)
        err[name] = next(f for f in r.criteria if f.check.metric == "yaw_error_deg")
    print({k: f.value_text() for k, f in err.items()})
    assert err["with scale"].passed and not err["without"].passed
