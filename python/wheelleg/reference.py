"""A plain numpy reference of the controller's balance law, written from docs/conventions.md: the test
oracle of the Rust core and the baseline of `wheelleg bench`.

Per leg, from the motor readings and the IMU:

1. motor frames → leg frame: q = (reading − zero) / sign; φ1 = π − (stop + q_A), φ4 = stop + q_E;
2. five-bar forward kinematics: knees B, D; axle C where the shank circles meet (C below the hips);
   L0 and φ0 of the virtual leg from the midpoint of AE to C;
3. the Jacobian J = ∂(L0, φ0)/∂(φ1, φ4) by velocity kinematics of the closed loop;
4. θ = φ0 − φ − π/2 and θ̇ = φ̇0 − φ̇ (φ the seed pitch, nose up, from the IMU quaternion and gyro);
5. the gains K(L0) from the cubic schedule `wheelleg.GAIN_COEFFS` (L0 clamped to the design range);
6. u = −K e with e = [θ, θ̇, x − x_ref, (v − v_hip) − v_ref, φ − φ_ref, φ̇], u = (T, Tp);
7. F = kp (L0_ref − L0) + F_i − kd L̇0 + m_body g / 2 (leg-length PD, an integral term given, and
   the feed-forward of half the body);
8. (T1, T4) = Jᵀ (F, Tp).

It leaves out what is not kinematics + LQR + VMC: the state estimator (v and x come in as inputs),
the roll, yaw, anti-split and turning terms, the limits, the jump and the mode logic. So it equals
the controller where those are zero — a still, level robot with both legs alike. f64 throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wheelleg._native import GAIN_COEFFS, L0_MAX_M, L0_MIN_M, ROBOT
from wheelleg.sim.plant import MOTOR_SIGN, MOTOR_ZERO_RAD

#: Hip encoder zero: thigh angle below AE at the mechanical stop, rad (docs/conventions.md), as the core has it.
HIP_STOP_RAD = ROBOT["hip_stop_rad"]
#: Leg-length PD gains of the core's ControllerConfig (rust/core/src/controller/config.rs): N/m, N·s/m.
LEG_KP_N_M = 600.0
LEG_KD_N_S_M = 40.0
#: |sin(φ3 − φ2)| below this is a singular pose (the core's threshold).
SINGULAR_SIN = 1e-3


@dataclass(frozen=True)
class Geometry:
    """Link lengths of the five-bar (m), default: the robot's constants as the core has them."""

    l1: float = ROBOT["l1_m"]
    l2: float = ROBOT["l2_m"]
    l3: float = ROBOT["l3_m"]
    l4: float = ROBOT["l4_m"]
    l5: float = ROBOT["l5_m"]


@dataclass(frozen=True)
class Pose:
    """Forward kinematics of one leg: angles in rad, points (x, y) in the leg frame in m."""

    phi1: float
    phi4: float
    phi2: float
    phi3: float
    l0: float
    phi0: float
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray


def forward(phi1: float, phi4: float, g: Geometry = Geometry()) -> Pose:
    """Five-bar forward kinematics (seed eq. 2.2 branch). Raises ValueError when the knee circles do not meet."""
    b = np.array([g.l1 * math.cos(phi1), g.l1 * math.sin(phi1)])
    d = np.array([g.l5 + g.l4 * math.cos(phi4), g.l4 * math.sin(phi4)])
    bd = d - b
    a0, b0 = 2.0 * g.l2 * bd[0], 2.0 * g.l2 * bd[1]
    c0 = g.l2**2 + bd @ bd - g.l3**2
    disc = a0 * a0 + b0 * b0 - c0 * c0
    if disc < 0.0:
        raise ValueError(f"unreachable leg pose: phi1={phi1!r} rad, phi4={phi4!r} rad")
    phi2 = 2.0 * math.atan2(b0 + math.sqrt(disc), a0 + c0)
    c = b + g.l2 * np.array([math.cos(phi2), math.sin(phi2)])
    phi3 = math.atan2(c[1] - d[1], c[0] - d[0])
    m = np.array([0.5 * g.l5, 0.0])
    leg = c - m
    return Pose(phi1, phi4, phi2, phi3, float(math.hypot(*leg)), math.atan2(leg[1], leg[0]), b, c, d)


def jacobian(p: Pose, g: Geometry = Geometry()) -> np.ndarray:
    """J = ∂(L0, φ0)/∂(φ1, φ4) (2 × 2; row 0 m/rad, row 1 rad/rad).

    The loop B + l2 u(φ2) = D + l3 u(φ3) differentiated, dotted with u(φ3), gives
    φ̇2 = (Ḋ − Ḃ)·u(φ3) / (l2 sin(φ3 − φ2)); then Ċ = Ḃ + l2 φ̇2 n(φ2).
    """
    s = math.sin(p.phi3 - p.phi2)
    if abs(s) < SINGULAR_SIN:
        raise ValueError(f"singular leg pose: sin(phi3 - phi2) = {s:.2e}")
    u3 = np.array([math.cos(p.phi3), math.sin(p.phi3)])
    n2 = np.array([-math.sin(p.phi2), math.cos(p.phi2)])
    r = p.c - np.array([0.5 * g.l5, 0.0])
    jac = np.zeros((2, 2))
    for col, (db, dd) in enumerate(
        (
            (g.l1 * np.array([-math.sin(p.phi1), math.cos(p.phi1)]), np.zeros(2)),
            (np.zeros(2), g.l4 * np.array([-math.sin(p.phi4), math.cos(p.phi4)])),
        )
    ):
        dphi2 = (dd - db) @ u3 / (g.l2 * s)
        dc = db + g.l2 * dphi2 * n2
        jac[0, col] = r @ dc / p.l0
        jac[1, col] = (r[0] * dc[1] - r[1] * dc[0]) / p.l0**2
    return jac


def gains(l0_m: float) -> tuple[np.ndarray, bool]:
    """K(L0) (2 × 6) from GAIN_COEFFS, L0 clamped to [L0_MIN_M, L0_MAX_M]; and whether it was clamped."""
    l0 = min(max(l0_m, L0_MIN_M), L0_MAX_M)
    powers = l0 ** np.arange(GAIN_COEFFS.shape[2])
    return GAIN_COEFFS @ powers, l0 != l0_m


def seed_pitch(quat_wxyz: np.ndarray, gyro_rad_s: np.ndarray) -> tuple[float, float]:
    """Seed pitch φ (rad, nose up) and its rate (rad/s) from the IMU quaternion and body rates (Z-Y-X Euler)."""
    w, x, y, z = np.asarray(quat_wxyz, dtype=float) / np.linalg.norm(quat_wxyz)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch_y = math.asin(min(1.0, max(-1.0, 2.0 * (w * y - z * x))))
    wx, wy, wz = np.asarray(gyro_rad_s, dtype=float)
    pitch_y_rate = wy * math.cos(roll) - wz * math.sin(roll)
    return -pitch_y, -pitch_y_rate


def leg_joints(motor_angle_rad: np.ndarray, motor_velocity_rad_s: np.ndarray, leg: int) -> tuple[float, float, float, float]:
    """(φ1, φ4, φ̇1, φ̇4) of leg 0 (left) or 1 (right) from motor-frame readings (order L-A, L-E, R-A, R-E, ...)."""
    a, e = 2 * leg, 2 * leg + 1
    qa = (motor_angle_rad[a] - MOTOR_ZERO_RAD[a]) / MOTOR_SIGN[a]
    qe = (motor_angle_rad[e] - MOTOR_ZERO_RAD[e]) / MOTOR_SIGN[e]
    wa = motor_velocity_rad_s[a] / MOTOR_SIGN[a]
    we = motor_velocity_rad_s[e] / MOTOR_SIGN[e]
    return math.pi - (HIP_STOP_RAD + qa), HIP_STOP_RAD + qe, -wa, we


@dataclass(frozen=True)
class Inputs:
    """What the oracle takes besides the sensors: the estimator's and references' state, SI units."""

    x_err_m: float = 0.0
    v_est_m_s: float = 0.0
    v_ref_m_s: float = 0.0
    pitch_ref_rad: float = 0.0
    l0_ref_m: tuple[float, float] = (0.18, 0.18)
    f_integral_n: tuple[float, float] = (0.0, 0.0)
    #: the lean the θ term holds, as the wheels' offset from the hips (m, controller/balance_lean.rs)
    lean_m: float = 0.0


@dataclass
class LegResult:
    """One leg's figures, named like the controller's telemetry (without the _l/_r suffix)."""

    l0_m: float
    phi0_rad: float
    theta_rad: float
    dtheta_rad_s: float
    dl0_m_s: float
    k: np.ndarray  # (2, 6): rows T, Tp
    k_clamped: bool
    terms: np.ndarray  # (2, 6): −K_ij e_j
    t_wheel_nm: float
    tp_nm: float
    f_p: float
    f_d: float
    f_ff: float
    f_n: float
    t1_nm: float
    t4_nm: float
    jacobian: np.ndarray = field(repr=False)


def step_leg(
    leg: int,
    motor_angle_rad: np.ndarray,
    motor_velocity_rad_s: np.ndarray,
    imu_quat_wxyz: np.ndarray,
    imu_gyro_rad_s: np.ndarray,
    inputs: Inputs = Inputs(),
    g: Geometry = Geometry(),
) -> LegResult:
    """Kinematics + LQR + VMC of one leg (0 left, 1 right) for one set of readings."""
    phi1, phi4, dphi1, dphi4 = leg_joints(np.asarray(motor_angle_rad), np.asarray(motor_velocity_rad_s), leg)
    pose = forward(phi1, phi4, g)
    jac = jacobian(pose, g)
    dl0, dphi0 = jac @ np.array([dphi1, dphi4])
    pitch, pitch_rate = seed_pitch(imu_quat_wxyz, imu_gyro_rad_s)
    theta = pose.phi0 - pitch - 0.5 * math.pi
    dtheta = dphi0 - pitch_rate
    hip_rel = dl0 * math.sin(theta) + pose.l0 * dtheta * math.cos(theta)
    lean = math.asin(min(max(inputs.lean_m / pose.l0, -0.6), 0.6))
    e = np.array(
        [
            theta - lean,
            dtheta,
            inputs.x_err_m,
            (inputs.v_est_m_s - hip_rel) - inputs.v_ref_m_s,
            pitch - inputs.pitch_ref_rad,
            pitch_rate,
        ]
    )
    k, clamped = gains(pose.l0)
    terms = -k * e
    t, tp = terms.sum(axis=1)
    f_p = LEG_KP_N_M * (inputs.l0_ref_m[leg] - pose.l0)
    f_d = -LEG_KD_N_S_M * dl0
    f_ff = 0.5 * ROBOT["body_mass_kg"] * ROBOT["gravity_m_s2"]
    f = f_p + inputs.f_integral_n[leg] + f_d + f_ff
    t1, t4 = jac.T @ np.array([f, tp])
    return LegResult(
        pose.l0, pose.phi0, theta, dtheta, float(dl0), k, clamped, terms, float(t), float(tp),
        f_p, float(f_d), f_ff, float(f), float(t1), float(t4), jac,
    )  # fmt: skip


def step(
    motor_angle_rad: np.ndarray,
    motor_velocity_rad_s: np.ndarray,
    imu_quat_wxyz: np.ndarray,
    imu_gyro_rad_s: np.ndarray,
    inputs: Inputs = Inputs(),
) -> tuple[LegResult, LegResult]:
    """Both legs (left, right): the numpy counterpart of one balance step of the core."""
    return tuple(step_leg(leg, motor_angle_rad, motor_velocity_rad_s, imu_quat_wxyz, imu_gyro_rad_s, inputs) for leg in (0, 1))  # type: ignore[return-value]
