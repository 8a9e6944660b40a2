"""wheelleg.Ahrs (the core's Mahony filter, as the firmware runs it) on SIL IMU data.

One noisy run (seed 0: the plant adds BMI088-class gyro/accelerometer noise and a
per-seed bias) through stand, drive, turn and two pushes; the logged gyro and
accelerometer go through the filter offline and its roll and pitch are compared
with MuJoCo's truth. Measured (seed 0, 19 s, defaults kp 1/s, ki 0.2/s²,
2° rejection): roll RMS 0.096°, max 0.16°; pitch RMS 0.22°, max 0.59°; yaw drift
+0.072 °/s (the plant's z gyro bias is 1.28 mrad/s = 0.073 °/s; no magnetometer).
Seeds 1–3: RMS up to 0.36° (roll) / 0.37° (pitch), max up to 0.51° / 1.01°; most of
the roll RMS is the constant tilt of the accelerometer bias (0.03 m/s² std ≈ 0.18°),
which only a calibration removes.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

import wheelleg
from wheelleg.sim import Log, Simulation

WARMUP_S = 1.0


def _euler_zyx(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch (about +y, nose down positive), yaw of (n, 4) wxyz quaternions, as the log's truth."""
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _scenario(seed: int) -> Log:
    sim = Simulation(plant="ideal", seed=seed, attitude="imu")  # noise on; the raw gyro and accelerometer (no in-loop filter)
    sim.reset("standing")
    logs = []
    sim.set_command(enable=True)
    logs.append(sim.run(3.0))  # stand
    sim.set_command(ramp_s=1.0, speed_m_s=1.0)
    logs.append(sim.run(4.0))  # drive
    sim.set_command(ramp_s=0.5, yaw_rate_rad_s=1.5)
    logs.append(sim.run(3.0))  # turn while driving: 1.5 m/s² centripetal
    sim.set_command(ramp_s=0.5, speed_m_s=0.0, yaw_rate_rad_s=0.0)
    logs.append(sim.run(3.0))  # stop
    sim.apply_impulse([4.0, 0.0, 0.0], duration_s=0.05)
    logs.append(sim.run(3.0))  # push
    sim.apply_impulse([0.0, 3.0, 0.0], duration_s=0.05)
    logs.append(sim.run(3.0))  # sideways push
    return Log.concat(logs)


def _filter(run: Log) -> np.ndarray:
    return wheelleg.Ahrs().update_many(run["sensor_imu_gyro_rad_s"], run["sensor_imu_accel_m_s2"], 1.0 / 500.0)


def _errors_deg(run: Log, estimate: np.ndarray) -> tuple[float, float, float, float]:
    """Roll RMS, roll max, pitch RMS, pitch max of the estimate vs the truth after the warm-up (deg)."""
    roll, pitch, _ = _euler_zyx(estimate)
    m = run.time_s >= WARMUP_S
    err_roll = np.degrees(roll - run["truth_roll_rad"])[m]
    err_pitch = np.degrees(pitch - run["truth_pitch_rad"])[m]
    return (
        float(np.sqrt(np.mean(err_roll**2))),
        float(np.abs(err_roll).max()),
        float(np.sqrt(np.mean(err_pitch**2))),
        float(np.abs(err_pitch).max()),
    )


@pytest.fixture(scope="module")
def run() -> Log:
    return _scenario(0)


@pytest.fixture(scope="module")
def estimate(run: Log) -> np.ndarray:
    return _filter(run)


def test_the_run_exercises_the_filter(run: Log) -> None:
    acc = run["sensor_imu_accel_m_s2"]
    assert np.abs(acc[:, 1]).max() > 1.2  # the turn's centripetal acceleration
    assert np.abs(run["sensor_imu_gyro_rad_s"][:, 2]).max() > 1.4  # the turn
    assert np.degrees(np.abs(run["truth_roll_rad"]).max()) > 1.0  # the pushes
    assert run["truth_forward_vel_m_s"].max() > 0.9  # the drive


def test_roll_and_pitch_match_the_truth(run: Log, estimate: np.ndarray) -> None:
    assert np.all(np.isfinite(estimate))
    assert np.allclose(np.linalg.norm(estimate, axis=1), 1.0, atol=1e-5)
    rms_roll, max_roll, rms_pitch, max_pitch = _errors_deg(run, estimate)
    print(f"roll RMS {rms_roll:.3f}° max {max_roll:.3f}°, pitch RMS {rms_pitch:.3f}° max {max_pitch:.3f}°")
    assert rms_roll < 0.5 and rms_pitch < 0.5
    assert max_roll < 2.0 and max_pitch < 2.0
    # Tighter than the requirement, so that a regression shows: seed 0 measures
    # roll 0.096°/0.16°, pitch 0.22°/0.59° (RMS/max).
    assert rms_roll < 0.15 and rms_pitch < 0.3
    assert max_roll < 0.3 and max_pitch < 0.8


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_other_noise_seeds_meet_the_requirement(seed: int) -> None:
    run = _scenario(seed)
    rms_roll, max_roll, rms_pitch, max_pitch = _errors_deg(run, _filter(run))
    print(f"seed {seed}: roll RMS {rms_roll:.3f}° max {max_roll:.3f}°, pitch RMS {rms_pitch:.3f}° max {max_pitch:.3f}°")
    assert rms_roll < 0.5 and rms_pitch < 0.5
    assert max_roll < 2.0 and max_pitch < 2.0


def test_yaw_drifts_with_the_gyro_bias(run: Log, estimate: np.ndarray) -> None:
    _, _, yaw = _euler_zyx(estimate)
    err = np.degrees(np.unwrap(yaw) - np.unwrap(run["truth_yaw_rad"]))
    m = run.time_s >= WARMUP_S
    drift_deg_s = float(np.polyfit(run.time_s[m], err[m], 1)[0])
    bias_z_deg_s = math.degrees(float(np.mean(run["sensor_imu_gyro_rad_s"][:, 2] - run["truth_ang_vel_rad_s"][:, 2])))
    print(f"yaw drift {drift_deg_s:+.4f} °/s (plant z gyro bias {bias_z_deg_s:+.4f} °/s)")
    # Not observable without a magnetometer: the drift is the z bias.
    assert abs(drift_deg_s - bias_z_deg_s) < 0.01
    assert abs(drift_deg_s) < 0.15


def test_constructor_defaults_are_the_core_defaults() -> None:
    params = inspect.signature(wheelleg.Ahrs).parameters
    core = wheelleg.Ahrs.default_config()
    assert set(core) == set(params) - {"quat_wxyz", "settled"}
    for name, value in core.items():
        assert params[name].default == pytest.approx(value, rel=1e-6), name
    assert wheelleg.Ahrs().config == pytest.approx(core)


def test_update_many_is_update_in_a_loop_and_garbage_is_ignored() -> None:
    rng = np.random.default_rng(1)
    gyro = rng.normal(0.0, 0.5, (800, 3))
    accel = rng.normal([0.0, 0.0, 9.81], 0.5, (800, 3))
    gyro[50] = [np.nan, 0.0, 0.0]
    accel[60] = [np.inf, 0.0, 0.0]
    gyro[70] = [1e30, -1e30, 1e30]
    many = wheelleg.Ahrs().update_many(gyro, accel, 0.002)
    one = wheelleg.Ahrs()
    loop = np.array([one.update(list(g), list(a), 0.002) for g, a in zip(gyro, accel)])
    np.testing.assert_allclose(many, loop, rtol=0, atol=0)
    assert np.all(np.isfinite(many))
    assert np.allclose(np.linalg.norm(many, axis=1), 1.0, atol=1e-5)
    assert one.initialised and not one.warming_up
    with pytest.raises(ValueError, match="kp_per_s"):
        wheelleg.Ahrs(kp_per_s=float("nan"))
    with pytest.raises(ValueError, match="gyro_rad_s"):
        one.update([0.0, 0.0], [0.0, 0.0, 9.81], 0.002)
