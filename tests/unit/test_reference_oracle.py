"""The numpy reference (wheelleg.reference) as an oracle of the Rust controller's kinematics + LQR + VMC.

Where the terms the reference leaves out are zero (both legs alike, no roll, yaw or turn), the
controller's telemetry must equal the reference's figures within float32 tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import wheelleg
from wheelleg import reference as ref
from wheelleg.sim import Simulation
from wheelleg.sim.plant import MOTOR_SIGN, MOTOR_ZERO_RAD

T_TERMS = ("t_theta", "t_dtheta", "t_x", "t_dx", "t_phi", "t_dphi")
TP_TERMS = tuple("tp_" + n[2:] for n in T_TERMS)
K_T = tuple("k_" + n for n in T_TERMS)
K_TP = tuple("k_" + n for n in TP_TERMS)
RTOL, ATOL = 2e-5, 2e-5  # f32 core against f64 reference


def _inputs(tel: dict) -> ref.Inputs:
    """The estimator's state and the references, read from the controller's telemetry."""
    return ref.Inputs(
        x_err_m=tel["x_m"] - tel["x_ref_m"],
        v_est_m_s=tel["v_est_m_s"],
        v_ref_m_s=tel["v_ref_m_s"] - tel["travel_bias_m_s"],  # the speed loop's integral is part of it
        pitch_ref_rad=tel["pitch_ref_rad"],
        l0_ref_m=(tel["l0_ref_m_l"], tel["l0_ref_m_r"]),
        f_integral_n=(tel["f_i_l"], tel["f_i_r"]),
        lean_m=tel["balance_lean_m"],
    )


def _check_lqr(r: ref.LegResult, tel: dict, s: str) -> None:
    np.testing.assert_allclose(r.theta_rad, tel["theta_rad" + s], rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(r.l0_m, tel["l0_m" + s], rtol=RTOL, atol=1e-6)
    np.testing.assert_allclose(r.k[0], [tel[n + s] for n in K_T], rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(r.k[1], [tel[n + s] for n in K_TP], rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(r.terms[0], [tel[n + s] for n in T_TERMS], rtol=1e-4, atol=ATOL)
    np.testing.assert_allclose(r.terms[1], [tel[n + s] for n in TP_TERMS], rtol=1e-4, atol=ATOL)


@pytest.mark.parametrize(
    ("qa", "qe", "pitch_rad", "rate_rad_s"), [(0.55, 0.45, 0.04, 0.1), (0.30, 0.42, -0.03, -0.2), (0.9, 0.9, 0.0, 0.0)]
)
def test_first_balance_step_equals_the_reference(qa, qe, pitch_rad, rate_rad_s):
    # both legs alike in the leg frame (mirrored by the motor frames): the anti-split term is zero
    q = np.array([qa, qe, qa, qe, 0.0, 0.0])
    w = np.array([0.3, -0.2, 0.3, -0.2, 0.0, 0.0])
    angle, vel = MOTOR_SIGN * q + MOTOR_ZERO_RAD, MOTOR_SIGN * w
    # seed pitch φ (nose up) is a rotation of −φ about +y; no roll, no yaw rate
    quat = np.array([math.cos(-pitch_rad / 2), 0.0, math.sin(-pitch_rad / 2), 0.0])
    gyro = np.array([0.0, -rate_rad_s, 0.0])
    accel = 9.81 * np.array([math.sin(pitch_rad), 0.0, math.cos(pitch_rad)])
    frame = wheelleg.SensorFrame(
        hip_angle_rad=list(angle[:4]), hip_velocity_rad_s=list(vel[:4]), hip_torque_nm=[0.0] * 4,
        wheel_angle_rad=[0.0, 0.0], wheel_velocity_rad_s=[0.0, 0.0], wheel_torque_nm=[0.0, 0.0],
        imu_quat_wxyz=list(quat), imu_gyro_rad_s=list(gyro), imu_accel_m_s2=list(accel), fresh=[True] * 7,
    )  # fmt: skip
    ctrl = wheelleg.Controller()
    torques, t = ctrl.step(frame, wheelleg.Command(enable=True), 0.002)
    # the enable edge: the balance law runs from this step; a robot near its set point, still, with its
    # legs within the hand-over's reach of vertical (StandUpConfig::done_leg_theta_rad) is done at once
    assert ctrl.mode == "Balance"
    tel = dict(zip(wheelleg.TELEMETRY_NAMES, t.astype(float)))
    assert tel["tp_split_nm_l"] == 0.0 and tel["t_yaw_nm"] == 0.0 and tel["roll_dl_m"] == 0.0 and tel["turn_df_n"] == 0.0
    legs = ref.step(angle, vel, quat, gyro, _inputs(tel))
    for r, s in zip(legs, ("_l", "_r")):
        _check_lqr(r, tel, s)
        assert abs(r.terms[0, 0]) > 0.05 or qa == qe  # the θ term is exercised where the leg is swung
        np.testing.assert_allclose(r.t_wheel_nm, tel["t_wheel_nm" + s], rtol=1e-4, atol=ATOL)
        np.testing.assert_allclose(r.tp_nm, tel["tp_nm" + s], rtol=1e-4, atol=ATOL)
        np.testing.assert_allclose([r.f_p, r.f_d, r.f_ff], [tel["f_p" + s], tel["f_d" + s], tel["f_ff" + s]], rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(r.f_n, tel["f_n" + s], rtol=1e-5, atol=1e-4)
        np.testing.assert_allclose([r.t1_nm, r.t4_nm], [tel["t1_nm" + s], tel["t4_nm" + s]], rtol=1e-4, atol=ATOL)
    # and those reach the motors: left hip A carries −T1 (docs/conventions.md)
    np.testing.assert_allclose(torques[0], -legs[0].t1_nm, rtol=1e-4, atol=ATOL)
    np.testing.assert_allclose(torques[1], legs[0].t4_nm, rtol=1e-4, atol=ATOL)


def test_balancing_robot_lqr_terms_equal_the_reference():
    """Standing still in the simulation (no noise): every LQR term of both legs, row by row."""
    sim = Simulation("scene.xml", noise=False)
    sim.reset("standing")
    sim.set_command(enable=True)
    log = sim.run(1.5)
    assert sim.controller.mode == "Balance"
    names = log.telemetry_names
    for k in (600, 700, 749):
        tel = {n: float(log.telemetry(n)[k]) for n in names}
        legs = ref.step(
            log["sensor_motor_angle_rad"][k], log["sensor_motor_velocity_rad_s"][k],
            log["sensor_imu_quat_wxyz"][k], log["sensor_imu_gyro_rad_s"][k], _inputs(tel),
        )  # fmt: skip
        for r, s in zip(legs, ("_l", "_r")):
            _check_lqr(r, tel, s)


def test_reference_kinematics_equal_the_core():
    leg = wheelleg.FiveBar()
    for phi1, phi4 in [(math.pi - 0.6, 0.5), (math.pi - 1.2, 1.0), (2.0, 0.3)]:
        p, n = ref.forward(phi1, phi4), leg.forward(phi1, phi4)
        np.testing.assert_allclose([p.l0, p.phi0, p.phi2, p.phi3], [n.l0, n.phi0, n.phi2, n.phi3], atol=2e-6)
        np.testing.assert_allclose(ref.jacobian(p), leg.jacobian(phi1, phi4), atol=2e-6)
    k, clamped = ref.gains(0.05)
    np.testing.assert_allclose(k, wheelleg.lqr_gain(0.05), rtol=1e-5)
    assert clamped
    with pytest.raises(ValueError, match="unreachable"):
        ref.forward(math.pi, 0.0, ref.Geometry(l2=0.05, l3=0.05))  # shanks too short to meet
