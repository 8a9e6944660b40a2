"""Metrics on synthetic Logs with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import synthetic_log

from wheelleg.sim.metrics import METRICS, MetricError

T = np.arange(0, 10.0 + 1e-9, 0.002)
N = len(T)


def m(name, log, t0=0.0, t1=10.0, **params):
    return METRICS[name](log, t0, t1, **params)


def test_pitch_figures_of_a_sine():
    phi = np.radians(2.0) * np.sin(2 * np.pi * 1.0 * T)
    log = synthetic_log(T, truth_phi_rad=phi)
    assert m("max_abs_pitch_deg", log) == pytest.approx(2.0, abs=1e-3)
    assert m("rms_pitch_deg", log) == pytest.approx(2.0 / math.sqrt(2), rel=1e-3)
    # a window over the first quarter period only sees the rise
    assert m("max_abs_pitch_deg", log, 0.0, 0.1) == pytest.approx(2.0 * math.sin(2 * np.pi * 0.1), abs=1e-3)


def test_overshoot_and_settle_time_of_a_damped_response():
    # φ from +30 deg, decaying oscillation; the first trough is where d/dt(e^(−σt) cos ωd t) = 0
    wn, zeta = 8.0, 0.3
    wd = wn * math.sqrt(1 - zeta**2)
    phi = np.radians(30.0) * np.exp(-zeta * wn * T) * np.cos(wd * T)
    log = synthetic_log(T, truth_phi_rad=phi)
    sigma = zeta * wn
    t_min = (math.pi - math.atan(sigma / wd)) / wd
    trough = 30.0 * math.exp(-sigma * t_min) * math.cos(wd * t_min)
    assert m("pitch_overshoot_deg", log) == pytest.approx(-trough, rel=1e-4)
    settle = m("settle_time_s", log, band_deg=2.0, rate_band_deg_s=1e9)
    # the envelope falls below 2 deg at ln(15)/(ζ ωn); the last band crossing is before that
    assert 0.5 < settle <= math.log(15.0) / (zeta * wn) + 0.01
    assert m("recovered", log) == 1.0
    # a window ending while still out of the band: never settles
    assert m("settle_time_s", log, 0.0, 0.05) == math.inf
    assert m("recovered", log, 0.0, 0.05) == 0.0


def test_fell_by_contact_or_angle():
    contact = np.zeros(N)
    contact[T > 5.0] = 1.0
    log = synthetic_log(T, truth_body_ground_contact=contact)
    assert m("fell", log) == 1.0 and m("fell", log, 0.0, 4.9) == 0.0
    roll = np.where(T > 3.0, np.radians(70.0), 0.0)
    assert m("fell", synthetic_log(T, truth_roll_rad=roll)) == 1.0
    assert m("recovered", log) == 0.0


def test_position_figures():
    pos = np.zeros((N, 3))
    # out 0.3 m along +x by t = 3, back to 0.1 m by t = 10
    pos[:, 0] = np.interp(T, [0, 3, 10], [0.0, 0.3, 0.1])
    pos[:, 1] = np.interp(T, [0, 3, 10], [0.0, 0.4, 0.0])
    log = synthetic_log(T, truth_pos_m=pos, truth_forward_vel_m_s=np.full(N, 0.1))
    assert m("drift_m", log) == pytest.approx(0.5)
    assert m("displacement_m", log) == pytest.approx(0.1)
    assert m("stop_distance_m", log) == pytest.approx(0.3)  # along the heading (yaw 0), moving forward
    back = synthetic_log(T, truth_pos_m=-pos, truth_forward_vel_m_s=np.full(N, -0.1))
    assert m("stop_distance_m", back) == pytest.approx(0.3)  # reversing: distance along −x


def test_speed_error():
    log = synthetic_log(T, truth_forward_vel_m_s=np.full(N, 1.35), cmd_speed_m_s=np.full(N, 1.5))
    assert m("speed_error_frac", log) == pytest.approx(0.1)
    assert m("mean_forward_speed_m_s", log) == pytest.approx(1.35)
    with pytest.raises(MetricError, match="commanded speed is zero"):
        m("speed_error_frac", synthetic_log(T))


def test_yaw_figures_unwrap_across_pi():
    yaw_true = np.clip(T - 1.0, 0.0, None) * 2.0  # 2 rad/s from t = 1 s
    wrapped = (yaw_true + np.pi) % (2 * np.pi) - np.pi
    log = synthetic_log(T, truth_yaw_rad=wrapped)
    assert m("yaw_reach_time_s", log, 1.0, 10.0, angle_deg=90.0) == pytest.approx(math.pi / 4, abs=0.003)
    assert m("yaw_change_deg", log, 1.0, 3.0) == pytest.approx(math.degrees(4.0), abs=0.3)
    assert m("yaw_reach_time_s", log, 0.0, 1.0) == math.inf


def test_tracking_errors():
    cmd = np.where(T > 2.0, np.radians(10.0), 0.0)
    log = synthetic_log(T, truth_phi_rad=cmd + np.radians(0.4), cmd_pitch_rad=cmd, cmd_roll_rad=cmd, truth_roll_rad=cmd * 0.9)
    assert m("pitch_tracking_err_deg", log) == pytest.approx(0.4, abs=1e-9)
    assert m("roll_tracking_err_deg", log) == pytest.approx(1.0, abs=1e-9)


def test_estimator_figures():
    truth = np.sin(T)
    est = truth + np.where(np.arange(N) % 2 == 0, 0.05, -0.05)
    slip = np.where((T > 4) & (T < 4.5), 1.0, 0.0)
    log = synthetic_log(T, truth_forward_vel_m_s=truth, tel_v_est_m_s=est.astype(np.float32), tel_slip=slip)
    assert m("vel_est_rms_err_m_s", log) == pytest.approx(0.05, rel=1e-4)
    assert m("slip_flagged", log) == 1.0 and m("slip_flagged", log, 5.0, 10.0) == 0.0
    with pytest.raises(MetricError, match="no telemetry 'v_hat'"):
        m("vel_est_rms_err_m_s", log, telemetry="v_hat")


def test_health_figures():
    gap = np.zeros((N, 2))
    gap[100, 1] = 3e-5
    force = np.full((N, 2), 22.0)
    force[200, 0] = 0.0
    log = synthetic_log(T, truth_loop_gap_m=gap, truth_normal_force_n=force, truth_wheel_slip_m_s=np.full((N, 2), -0.2))
    assert m("max_loop_gap_m", log) == 3e-5
    assert m("min_normal_force_n", log) == 0.0
    assert m("max_abs_wheel_slip_m_s", log) == pytest.approx(0.2)


def test_empty_window_and_unknown_parameter_are_errors():
    log = synthetic_log(T)
    with pytest.raises(MetricError, match="no samples"):
        m("max_abs_pitch_deg", log, 20.0, 30.0)
    with pytest.raises(MetricError, match="no parameter 'band'"):
        m("settle_time_s", log, band=1.0)


def test_attitude_estimate_error_against_the_truth():
    # the estimate pitched 0.5 deg nose down and rolled 2 deg over [1, 2] s; level elsewhere
    t = np.arange(0.0, 3.0, 0.002)
    on = (t >= 1.0) & (t < 2.0)
    roll, pitch = np.where(on, math.radians(2.0), 0.0), np.where(on, math.radians(0.5), 0.0)
    cr, sr, cp, sp = np.cos(roll / 2), np.sin(roll / 2), np.cos(pitch / 2), np.sin(pitch / 2)
    quat = np.stack([cr * cp, sr * cp, cr * sp, -sr * sp], axis=1)  # q_y(pitch) ⊗ q_x(roll)
    log = synthetic_log(t, sensor_imu_quat_wxyz=quat, truth_pitch_rad=np.full(len(t), math.radians(0.2)))
    err = METRICS["max_attitude_err_deg"]
    assert err(log, 0.0, 0.9) == pytest.approx(0.2, abs=1e-9)  # pitch truth 0.2 deg, estimate level
    assert err(log, 0.0, 3.0) == pytest.approx(2.0, abs=1e-9)  # the roll
    only_pitch = synthetic_log(t, sensor_imu_quat_wxyz=np.stack([cp, 0 * cp, sp, 0 * cp], axis=1))
    assert err(only_pitch, 0.0, 3.0) == pytest.approx(0.5, abs=1e-9)


def test_registry_units_and_kinds():
    assert METRICS["fell"].boolean and METRICS["slip_flagged"].boolean and METRICS["recovered"].boolean
    assert not METRICS["drift_m"].boolean
    assert METRICS["settle_time_s"].params == {"band_deg": 2.0, "rate_band_deg_s": 20.0}
    for name, met in METRICS.items():
        assert met.doc, name
        # the longest matching suffix names the unit (_m_s and _rad_s before _s)
        suffix_unit = {"_deg": "deg", "_m": "m", "_s": "s", "_m_s": "m/s", "_rad_s": "rad/s", "_n": "N", "_nm": "N·m", "_frac": "1"}
        matches = [sfx for sfx in suffix_unit if name.endswith(sfx)]
        if matches and not met.boolean:
            assert met.unit == suffix_unit[max(matches, key=len)], name


def test_mode_reach_time():
    mode = np.where(T < 0.8, 1.0, 2.0).astype(np.float32)
    log = synthetic_log(T, tel_mode=mode)
    assert m("mode_reach_time_s", log) == pytest.approx(0.8, abs=0.002)
    assert m("mode_reach_time_s", log, mode="Fallen") == math.inf
    with pytest.raises(MetricError, match="unknown mode"):
        m("mode_reach_time_s", log, mode="Dancing")


def test_standup_end_time_counts_a_give_up_and_a_stand_but_not_a_stand_up_still_driving():
    stood = synthetic_log(T, tel_mode=np.where(T < 0.6, 1.0, 2.0).astype(np.float32))
    gave_up = synthetic_log(T, tel_mode=np.where(T < 0.7, 1.0, 3.0).astype(np.float32))
    driving = synthetic_log(T, tel_mode=np.ones_like(T, dtype=np.float32))
    assert m("standup_end_time_s", stood) == pytest.approx(0.6, abs=0.002)
    assert m("standup_end_time_s", gave_up) == pytest.approx(0.7, abs=0.002)
    assert m("standup_end_time_s", driving) == math.inf


def _contact_log(truth_left: np.ndarray, grounded_left: np.ndarray, support_left: np.ndarray | None = None):
    """Left wheel as given, right wheel loaded and detected on the ground throughout."""
    truth = np.stack([truth_left, np.full(N, 20.0)], axis=1)
    support = np.stack([truth_left if support_left is None else support_left, np.full(N, 20.0)], axis=1)
    return synthetic_log(
        T,
        truth_normal_force_n=truth,
        tel_grounded_l=grounded_left.astype(float),
        tel_grounded_r=np.ones(N),
        tel_support_n_l=support[:, 0],
        tel_support_n_r=support[:, 1],
    )


def test_liftoff_latency_and_false_positives():
    truth = np.where((T >= 2.0) & (T < 2.5), 0.0, 20.0)  # the wheel is in the air 2.0..2.5 s
    late = ~((T >= 2.012) & (T < 2.51))  # the detector says "air" 12 ms after the lift-off
    log = _contact_log(truth, late)
    assert m("liftoff_latency_s", log) == pytest.approx(0.012, abs=1e-9)
    assert m("false_liftoffs", log) == 0.0
    # a detector that never notices: inf; no lift-off in the window at all: inf too
    assert m("liftoff_latency_s", _contact_log(truth, np.ones(N, bool))) == math.inf
    assert m("liftoff_latency_s", log, 3.0, 10.0) == math.inf
    # "air" declared at 5 s while MuJoCo has the wheel loaded with 20 N: one false positive
    wrong = late & ~((T >= 5.0) & (T < 5.1))
    assert m("false_liftoffs", _contact_log(truth, wrong)) == 1.0


def test_a_liftoff_declared_in_a_skip_between_two_flights_is_no_false_positive():
    # The wheel is in the air 2.0-2.5 s but back on the ground for 8 ms at 2.2 s (a skip); the lift-off
    # declared in that moment is no false positive with skip_s = 0.02, and one by default. Declared on a
    # wheel loaded since long, 10 ms before it leaves (a threshold too high), it is false either way.
    skipping = np.where((T >= 2.0) & (T < 2.5) & ~((T >= 2.2 - 1e-9) & (T < 2.208)), 0.0, 20.0)
    in_the_skip = ~((T >= 2.204 - 1e-9) & (T < 2.51)) & ~((T >= 2.0) & (T < 2.1))
    assert m("false_liftoffs", _contact_log(skipping, in_the_skip), skip_s=0.02) == 0.0
    assert m("false_liftoffs", _contact_log(skipping, in_the_skip)) == 1.0
    assert m("false_liftoffs", _contact_log(skipping, in_the_skip), skip_s=0.006) == 1.0  # 8 ms is no skip here
    truth = np.where((T >= 2.0) & (T < 2.5), 0.0, 20.0)
    early = ~((T >= 2.0 - 0.010 - 1e-9) & (T < 2.51))
    assert m("false_liftoffs", _contact_log(truth, early), skip_s=0.02) == 1.0


def test_liftoff_latency_counts_control_periods():
    # Detected 10 periods (20 ms) after a lift-off at 2 s: the difference of the two float time
    # stamps is 0.020000000000000018 s, which a criterion of <= 0.02 s failed (s12, s13); the
    # metric counts the periods, so it reads the 20 ms it is, and 11 periods still read more.
    truth = np.where((T >= 2.0) & (T < 2.5), 0.0, 20.0)
    assert T[1010] - T[1000] > 0.02  # the float artefact the metric must not carry
    at_bound = ~((T >= 2.0 + 10 * 0.002 - 1e-9) & (T < 2.51))
    assert m("liftoff_latency_s", _contact_log(truth, at_bound)) <= 0.02
    beyond = ~((T >= 2.0 + 11 * 0.002 - 1e-9) & (T < 2.51))
    assert m("liftoff_latency_s", _contact_log(truth, beyond)) == pytest.approx(0.022, abs=1e-12)


def test_support_error_is_relative_to_the_static_wheel_load():
    import wheelleg

    load = 0.5 * wheelleg.ROBOT["total_mass_kg"] * wheelleg.ROBOT["gravity_m_s2"]
    truth = np.full(N, load)
    log = _contact_log(truth, np.ones(N, bool), support_left=truth + 0.1 * load)
    # left wheel 10 % off, right wheel exact: RMS over both legs is 10 %/sqrt(2)
    assert m("support_rms_err_frac", log) == pytest.approx(0.1 / math.sqrt(2), rel=1e-6)


def test_can_load_is_the_measured_load_at_the_windows_end():
    # the plant's load since reset: bus time over time covered (here rising to 0.64 on CAN2)
    load = np.column_stack([np.full(N, 0.4), np.linspace(0.5, 0.64, N)])
    log = synthetic_log(T, plant_can_load=load)
    assert m("can_load_frac", log) == pytest.approx(0.64)
    assert m("can_load_frac", log, 0.0, 5.0) == pytest.approx(0.57, abs=1e-3)
    assert m("can_load_frac", log, bus=1) == pytest.approx(0.4)
    with pytest.raises(MetricError, match="bus must be 1 or 2"):
        m("can_load_frac", log, bus=3)
    # no bus timing in the plant: its columns are NaN
    with pytest.raises(MetricError, match="can_timing"):
        m("can_load_frac", synthetic_log(T, plant_can_load=np.full((N, 2), np.nan)))
