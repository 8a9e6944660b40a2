"""Cross-check the hand-derived model against the full MuJoCo model.

Both robots stand upright at leg length L0 with the legs held stiff by a hip PD
(kp, kd on every hip joint, folded into the linearization) and the wheels free.
MuJoCo: `mjd_transitionFD` of the whole robot (both legs, free base, soft contact,
loop constraints) at its rest state (found by settling under the same PD and a
balancing wheel loop); discrete poles z -> s = ln(z)/dt.
Hand model: the CasADi one-leg + half-body model with the same PD mapped onto the
virtual leg angle, Tp = −kp·|∂φ/∂φ0|²·(θ + φ) − kd·|∂φ/∂φ0|²·(θ̇ + φ̇).
Both legs moving together have the same pitch mode as one leg with half the body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import mujoco
import numpy as np

from .errors import DesignError
from .model import linearize
from .params import SIDES, MjcfRobot

HIP_KP_NM_RAD = 200.0  # stiff against the ~10 rad/s pitch mode, stable at the 1 ms step
HIP_KD_NM_S_RAD = 2.0


@dataclass(frozen=True)
class CrossCheck:
    l0_m: float
    mujoco_pole_rad_s: float  # unstable pitch pole of the full MuJoCo model
    hand_pole_rad_s: float  # same, CasADi model with the same hip PD
    rigid_pole_rad_s: float  # CasADi model with the leg welded to the body (PD gain -> ∞)
    equilibrium_qacc: float  # max |qacc| at the linearization point, rad/s² or m/s²

    @property
    def rel_error(self) -> float:
        return abs(self.mujoco_pole_rad_s - self.hand_pole_rad_s) / abs(self.hand_pole_rad_s)


def _with_floor(robot: MjcfRobot) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_string(robot.xml_bytes.decode())
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1], name="crosscheck_floor")
    return spec.compile()


def _hip_dofs(robot: MjcfRobot):
    return [robot.dadr[f"{s}_{j}"] for s in SIDES for j in ("hip_a", "hip_e")]


def _hip_actuators(model: mujoco.MjModel, robot: MjcfRobot):
    out = []
    for s in SIDES:
        for j in ("hip_a", "hip_e"):
            act = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{s}_{j}")
            if act < 0 or model.actuator_trnid[act, 0] != robot.jnt[f"{s}_{j}"]:
                raise DesignError(f"no motor named {s}_{j} on joint {s}_{j}")
            out.append(act)
    return out


def _hand_pd_model(robot: MjcfRobot, l0_m: float, kp: float, kd: float):
    """A − B·K_pd (hip PD on the virtual angle, wheel damping) and B of the hand model."""
    c = robot.constants
    a, b = linearize(robot.plant(l0_m, hip_rotor=True))  # the MuJoCo hips have armature too
    a_rad = robot.thigh_angle(l0_m)
    jac = np.asarray(robot.five_bar.jacobian(math.pi - a_rad, a_rad), dtype=float)
    dphi = np.linalg.solve(jac, [0.0, 1.0])
    g = float(dphi @ dphi)  # both hip joints' PD seen at the virtual angle
    bw = c.wheel_damping_nm_s  # MJCF wheel damping on the rate relative to the leg, ẋ/R − θ̇
    k = np.zeros((2, 6))
    k[0, 3], k[0, 1] = bw / c.wheel_radius_m, -bw
    k[1, 0] = k[1, 4] = kp * g
    k[1, 1] = k[1, 5] = kd * g
    return a - b @ k, b


def _settle(model, data, robot, l0_m, q_hip_star, hips, acts, wheel_acts, seconds=3.0):
    """Run MuJoCo to rest: hip PD holds the legs, a wheel-only LQR (hand model) balances."""
    a, b = _hand_pd_model(robot, l0_m, HIP_KP_NM_RAD, HIP_KD_NM_S_RAD)
    k, _, _ = control.lqr(a, b[:, :1], np.diag([1.0, 0.1, 10.0, 1.0, 10.0, 0.1]), np.eye(1))
    for _ in range(int(seconds / model.opt.timestep)):
        qw, qy = data.qpos[3], data.qpos[5]
        phi = -2.0 * math.atan2(qy, qw)  # seed pitch, nose up positive
        phid = -data.qvel[4]
        s = np.array([-phi, -phid, data.qpos[0], data.qvel[0], phi, phid])  # legs locked: θ = −φ
        data.ctrl[wheel_acts] = -(k @ s)[0]
        data.ctrl[acts] = -HIP_KP_NM_RAD * (data.qpos[q_hip_star[0]] - q_hip_star[1]) - HIP_KD_NM_S_RAD * data.qvel[hips]
        mujoco.mj_step(model, data)


def _mujoco_linearization(robot: MjcfRobot, l0_m: float):
    """(A − B·K_pd, B, model, data at rest, max |qacc|): `mjd_transitionFD` of the whole robot at
    its rest state with the hip PD folded in (discrete, one MuJoCo timestep)."""
    model = _with_floor(robot)
    data = mujoco.MjData(model)
    c = robot.constants
    q0 = robot.pose_qpos(robot.thigh_angle(l0_m))
    q0[2] = l0_m + c.wheel_radius_m  # base height with the wheel on the floor
    hips = _hip_dofs(robot)
    hip_q = np.array([robot.qadr[f"{s}_{j}"] for s in SIDES for j in ("hip_a", "hip_e")])
    acts = _hip_actuators(model, robot)
    wheel_acts = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{s}_wheel") for s in SIDES]
    data.qpos[:] = q0
    mujoco.mj_forward(model, data)
    # A static solve fights the soft contact and loop constraints; letting the robot
    # settle under the same hip PD and a balancing wheel loop finds the rest state.
    _settle(model, data, robot, l0_m, (hip_q, q0[hip_q]), hips, acts, wheel_acts)
    data.qvel[:] = 0.0
    data.ctrl[wheel_acts] = 0.0
    data.ctrl[acts] = -HIP_KP_NM_RAD * (data.qpos[hip_q] - q0[hip_q])
    mujoco.mj_forward(model, data)
    qacc = float(np.abs(data.qacc).max())

    nv, nu = model.nv, model.nu
    a = np.zeros((2 * nv, 2 * nv))
    b = np.zeros((2 * nv, nu))
    mujoco.mjd_transitionFD(model, data, 1e-6, True, a, b, None, None)
    k = np.zeros((nu, 2 * nv))  # ctrl = ctrl* − kp·Δq_hip − kd·q̇_hip
    for act, dof in zip(acts, hips):
        k[act, dof] = HIP_KP_NM_RAD
        k[act, nv + dof] = HIP_KD_NM_S_RAD
    return a - b @ k, b, model, data, qacc, wheel_acts


def mujoco_pitch_pole(robot: MjcfRobot, l0_m: float) -> tuple[float, float]:
    """(unstable pitch pole in rad/s, max |qacc| at the equilibrium used)."""
    a, _, model, _, qacc, _ = _mujoco_linearization(robot, l0_m)
    z = np.linalg.eigvals(a)
    s = np.log(z.astype(complex)) / model.opt.timestep
    real = s[(np.abs(s.imag) < 1e-6) & (s.real > 0.5) & (s.real < 100.0)].real
    if real.size == 0:
        raise DesignError(f"MuJoCo model at L0 = {l0_m} m shows no unstable pitch pole")
    return float(real.max()), qacc


def hand_pitch_pole(robot: MjcfRobot, l0_m: float, kp: float | None = HIP_KP_NM_RAD, kd: float = HIP_KD_NM_S_RAD) -> float:
    """Unstable pole of the CasADi model with the hip PD on the virtual angle.

    kp None welds the leg to the body (θ = −φ): the limit kp -> ∞, taken at 1e7 N·m/rad."""
    a, _ = _hand_pd_model(robot, l0_m, 1e7, 1e3) if kp is None else _hand_pd_model(robot, l0_m, kp, kd)
    poles = np.linalg.eigvals(a)
    real = poles[(np.abs(poles.imag) < 1e-6) & (poles.real > 0.5) & (poles.real < 100.0)].real
    return float(real.max())


def cross_check(robot: MjcfRobot, l0s_m) -> list[CrossCheck]:
    out = []
    for l0 in l0s_m:
        mj, qacc = mujoco_pitch_pole(robot, float(l0))
        out.append(CrossCheck(float(l0), mj, hand_pitch_pole(robot, float(l0)), hand_pitch_pole(robot, float(l0), None), qacc))
    return out


# ---- the cross-check with the delay (dlqr, #17) ----

#: Latencies of the delayed cross-check (s): whole MuJoCo timesteps (the plant's latency resolution),
#: about the design latency and the end of the checked range.
DELAYED_LATENCIES_S = (0.002, 0.006)
#: A closed-loop mode faster than this (rad/s) is one of the balance's, not the slow travel modes.
FAST_RAD_S = 5.0
#: The wheel-only LQR of the delayed cross-check: stiff on pitch, so that 6 ms of latency shows.
DELAYED_Q = (10.0, 0.1, 10.0, 1.0, 1000.0, 0.1)


@dataclass(frozen=True)
class DelayedCrossCheck:
    l0_m: float
    latency_s: float
    mujoco_rate_rad_s: float  # Re s of the least damped fast mode (the one the delay moves), rad/s
    hand_rate_rad_s: float
    mujoco_radius: float  # largest |z| among the matched modes
    hand_radius: float

    @property
    def rel_error(self) -> float:
        return abs(self.mujoco_rate_rad_s - self.hand_rate_rad_s) / abs(self.hand_rate_rad_s)


def _lqr_state_map(model, data, robot: MjcfRobot) -> np.ndarray:
    """(6, 2·nv): [θ, θ̇, x, ẋ, φ, φ̇] of the hand model from MuJoCo's tangent state (dq, dv), by
    finite differences of the mean leg angle, the mean axle x and the body pitch."""
    nv = model.nv
    q0 = data.qpos.copy()
    work = mujoco.MjData(model)

    def pose(qpos):
        work.qpos[:] = qpos
        mujoco.mj_kinematics(model, work)
        qw, qy = qpos[3], qpos[5]
        phi = -2.0 * math.atan2(qy, qw)  # seed pitch, nose up positive
        th, x = 0.0, 0.0
        for side in SIDES:
            hip = 0.5 * (work.xanchor[robot.jnt[f"{side}_hip_a"]] + work.xanchor[robot.jnt[f"{side}_hip_e"]])
            axle = work.xanchor[robot.jnt[f"{side}_wheel"]]
            th += 0.5 * math.atan2(hip[0] - axle[0], hip[2] - axle[2])
            x += 0.5 * axle[0]
        return np.array([th, x, phi])

    eps = 1e-6
    jac = np.zeros((3, nv))
    for i in range(nv):
        dq = np.zeros(nv)
        dq[i] = eps
        qp, qm = q0.copy(), q0.copy()
        mujoco.mj_integratePos(model, qp, dq, 1.0)
        mujoco.mj_integratePos(model, qm, -dq, 1.0)
        jac[:, i] = (pose(qp) - pose(qm)) / (2 * eps)
    c = np.zeros((6, 2 * nv))
    for row, (k, vel) in enumerate([(0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1)]):
        c[row, vel * nv : (vel + 1) * nv] = jac[k]
    return c


def _matched_modes(z_full: np.ndarray, z_hand: np.ndarray) -> np.ndarray:
    """The eigenvalues of the full model nearest to each of the hand model's (one each)."""
    left = list(z_full)
    out = []
    for zh in z_hand:
        i = int(np.argmin([abs(zf - zh) for zf in left]))
        out.append(left.pop(i))
    return np.array(out)


def delayed_cross_check(design, l0s_m, latencies_s=DELAYED_LATENCIES_S) -> list[DelayedCrossCheck]:
    """The delay on both models: a wheel-only LQR designed on the hand model (hip PD as in
    `cross_check`) sampled at MuJoCo's timestep with the first latency (lqr_design/delay.py), then
    closed at each latency on the hand model and on MuJoCo's `mjd_transitionFD` with the same
    delay line: the least damped fast mode (the one the latency moves) agrees."""
    from .delay import DelayedPlant, augment, discretize

    robot = design.robot
    out = []
    for l0 in l0s_m:
        a_mj, b_mj, model, data, _, wheel_acts = _mujoco_linearization(robot, float(l0))
        h = model.opt.timestep
        c = _lqr_state_map(model, data, robot)
        bw = b_mj[:, wheel_acts].sum(axis=1, keepdims=True)  # both wheels the same torque T
        a_h, b_h = _hand_pd_model(robot, float(l0), HIP_KP_NM_RAD, HIP_KD_NM_S_RAD)
        # one design, at the first latency; closed at every latency on both models
        design_plant = discretize(a_h, b_h[:, :1], h, [latencies_s[0]])
        aa, ba = augment(design_plant, design_plant.history)
        qa = np.zeros(aa.shape)
        qa[:6, :6] = np.diag(DELAYED_Q) * h
        k, _, _ = control.dlqr(aa, ba, qa, np.eye(1) * h)
        for tau in latencies_s:
            hand = discretize(a_h, b_h[:, :1], h, [tau])
            hist = max(hand.history, design_plant.history)
            ah, bh = augment(hand, hist)
            kh = np.zeros((1, ah.shape[0]))
            kh[:, : k.shape[1]] = k
            z_hand = np.linalg.eigvals(ah - bh @ kh)
            # MuJoCo with the same delay line: z = [full state; u_{k−1}; …], u = −K [C·x; history]
            am, bm = augment(DelayedPlant(a_mj, {int(round(tau / h)): bw}), hist)
            km = np.zeros((1, am.shape[0]))
            km[:, : c.shape[1]] = k[:, :6] @ c
            km[:, c.shape[1] : c.shape[1] + k.shape[1] - 6] = k[:, 6:]
            z_mj = np.linalg.eigvals(am - bm @ km)
            keep = np.abs(z_hand) > 0.5  # the delay-line poles near the origin say nothing of the model
            zh = z_hand[keep]
            zm = _matched_modes(z_mj, zh)
            # Where the delay shows: the least damped of the fast modes (|s| > FAST_RAD_S, not the
            # slow travel modes), on each model (the full model's modes matched to the hand's).
            sh = np.log(zh.astype(complex)) / h
            fast = np.flatnonzero(np.abs(sh) > FAST_RAD_S)
            sm = np.log(zm[fast].astype(complex)) / h
            out.append(DelayedCrossCheck(float(l0), float(tau), float(sm.real.max()), float(sh[fast].real.max()),
                                         float(np.abs(zm).max()), float(np.abs(zh).max())))  # fmt: skip
    return out
