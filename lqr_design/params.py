"""Robot parameters read from models/wheelleg.xml through mujoco (no second copy).

Bodies are classified by the joint that moves them (names from docs/conventions.md):
`{side}_hip_a/_hip_e/_knee_b/_knee_d` move the four leg links, `{side}_wheel` the
wheel, everything else rides on `base` (the body). The leg's centre of mass and
inertia depend on the five-bar's shape, so `leg_at(l0)` poses the MJCF leg
(hips from inverse kinematics, knees by closing the loop) and sums the link bodies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .errors import DesignError
from .model import PlantParams

SIDES = ("left", "right")
LEG_JOINTS = ("hip_a", "hip_e", "knee_b", "knee_d")


@dataclass(frozen=True)
class RobotConstants:
    five_bar_m: tuple[float, float, float, float, float]  # L1..L5
    wheel_radius_m: float
    half_track_m: float  # wheel-centre |y|
    body_mass_kg: float  # whole body, both halves
    leg_mass_kg: float  # one leg, four links
    wheel_mass_kg: float  # one wheel
    total_mass_kg: float
    gravity_m_s2: float
    body_inertia_kg_m2: float  # whole body about its CoM, pitch axis
    body_com_above_hip_m: float  # l
    body_com_ahead_of_hip_m: float  # must be ~0 for the upright equilibrium at φ = 0
    wheel_inertia_kg_m2: float  # one wheel about its axle
    wheel_armature_kg_m2: float
    hip_armature_kg_m2: float  # one hip joint
    hip_inertia_kg_m2: float  # one hip: its armature and the links it swings (see _hip_inertia)
    thigh_mass_kg: float  # one thigh body (a uniform rod, L1 or L4)
    shank_mass_kg: float  # one front shank body (a uniform rod; the rear one also carries the wheel motor)
    wheel_damping_nm_s: float
    hip_damping_nm_s: float
    thigh_stop_rad: float  # a at hip qpos 0
    thigh_max_rad: float  # a at the hip joint's upper limit
    l0_reach_m: tuple[float, float]  # symmetric leg at the stop and at the limit
    hip_stop_rad: float  # hip encoder zero: thigh angle below AE at the stop (the MJCF's numeric)
    standing_l0_m: float  # leg length of the `standing` key (the MJCF's numeric)
    hip_peak_torque_nm: float  # hip actuators' ctrlrange
    wheel_peak_torque_nm: float  # wheel actuators' ctrlrange
    wheel_no_load_speed_rad_s: float  # wheel motor's no-load speed (the MJCF's numeric)


@dataclass(frozen=True)
class LegShape:
    """Leg mass distribution at one symmetric pose (leg frame: x forward, y down)."""

    l0_m: float
    a_rad: float  # thigh angle below AE (both thighs)
    com_to_axle_m: float  # L
    com_to_hip_m: float  # L_M
    com_off_axis_m: float  # CoM distance from the virtual leg line (0 for a symmetric leg)
    inertia_kg_m2: float  # I_p about the leg CoM, pitch axis
    hip_armature_virtual_kg_m2: float  # J_h·(∂φ1/∂φ0² + ∂φ4/∂φ0²) at fixed L0
    qpos_leg: dict[str, float]  # joint name (side-less) -> qpos


def _id(model, kind, name):
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
        raise DesignError(f"model has no {kind.name.removeprefix('mjOBJ_').lower()} named {name!r}")
    return i


class MjcfRobot:
    """The MJCF robot, read-only: constants and the leg's shape-dependent parameters."""

    #: the last solved pose (thigh angle a, qpos), where the next Newton solve starts
    _last_pose: tuple[float, np.ndarray]

    def __init__(self, path: Path):
        path = Path(path)
        if not path.is_file():
            raise DesignError(f"model file not found: {path}")
        self.path = path
        self.xml_bytes = path.read_bytes()
        try:
            self.model = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as e:
            raise DesignError(f"cannot load {path}: {e}") from e
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.base = _id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
        self.jnt = {f"{s}_{j}": _id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{s}_{j}") for s in SIDES for j in LEG_JOINTS + ("wheel",)}
        self.qadr = {n: int(m.jnt_qposadr[j]) for n, j in self.jnt.items()}
        self.dadr = {n: int(m.jnt_dofadr[j]) for n, j in self.jnt.items()}
        self.leg_bodies = {s: [int(m.jnt_bodyid[self.jnt[f"{s}_{j}"]]) for j in LEG_JOINTS] for s in SIDES}
        self.wheel_body = {s: int(m.jnt_bodyid[self.jnt[f"{s}_wheel"]]) for s in SIDES}
        self.loops = {s: self._loop_sites(s) for s in SIDES}
        self._classify()
        self.constants = self._constants()
        from wheelleg import FiveBar  # the controller's own kinematics (Rust core)

        self.five_bar = FiveBar(*self.constants.five_bar_m)

    # --- body bookkeeping -------------------------------------------------------
    def _loop_sites(self, side):
        """(site on the front shank, site on the rear shank) of the side's connect."""
        m = self.model
        for e in range(m.neq):
            if m.eq_type[e] == mujoco.mjtEq.mjEQ_CONNECT and m.eq_objtype[e] == mujoco.mjtObj.mjOBJ_SITE:
                s1, s2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
                if {int(m.site_bodyid[s1]), int(m.site_bodyid[s2])} <= set(self.leg_bodies[side]):
                    return s1, s2
        raise DesignError(f"model has no site-to-site <connect> closing the {side} five-bar")

    def _classify(self):
        """Each body's class: 'body', ('leg', side) or ('wheel', side), by its moving joint."""
        m = self.model
        cls: dict[int, str | tuple[str, str]] = {}
        by_joint_body: dict[int, str | tuple[str, str]] = {b: ("leg", s) for s in SIDES for b in self.leg_bodies[s]}
        by_joint_body |= {b: ("wheel", s) for s, b in self.wheel_body.items()}
        for b in range(1, m.nbody):  # parents precede children
            if b in by_joint_body:
                cls[b] = by_joint_body[b]
            elif m.body_jntnum[b] == 0 and m.body_parentid[b] != 0:
                cls[b] = cls[int(m.body_parentid[b])]  # welded: rides on its parent
            elif b == self.base:
                cls[b] = "body"
            else:
                raise DesignError(f"body {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)!r} is neither body, leg nor wheel")
        self.body_class = cls

    def _bodies(self, c):
        return [b for b, k in self.body_class.items() if k == c]

    # --- poses ------------------------------------------------------------------
    def _kin(self, qpos):
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def _xz(self, v):
        return np.array([v[0], v[2]])

    def _leg_frame(self, side):
        """Hip pivot (L5/2, 0) and the axle C in world x-z (base at identity)."""
        d = self.data
        pa = d.xanchor[self.jnt[f"{side}_hip_a"]]
        pe = d.xanchor[self.jnt[f"{side}_hip_e"]]
        c = d.xanchor[self.jnt[f"{side}_wheel"]]
        return self._xz(0.5 * (pa + pe)), self._xz(pa), self._xz(pe), self._xz(c)

    def _close_loop(self, qpos, side):
        """Knee angles that close the five-bar (connect sites coincide), by Newton."""
        s1, s2 = self.loops[side]
        kb, kd = self.qadr[f"{side}_knee_b"], self.qadr[f"{side}_knee_d"]

        def resid(q):
            qpos[kb], qpos[kd] = q
            self._kin(qpos)
            return self._xz(self.data.site_xpos[s1] - self.data.site_xpos[s2])

        q = np.array([qpos[kb], qpos[kd]])
        for _ in range(30):
            r = resid(q)
            if np.abs(r).max() < 1e-12:
                break
            jac = np.empty((2, 2))
            for k in range(2):
                dq = np.zeros(2)
                dq[k] = 1e-7
                jac[:, k] = (resid(q + dq) - r) / 1e-7
            q = q - np.linalg.solve(jac, r)
        r = resid(q)
        if np.abs(r).max() > 1e-9:
            raise DesignError(f"cannot close the {side} five-bar (loop gap {np.abs(r).max():.2e} m)")
        return qpos

    def pose_qpos(self, a_rad: float) -> np.ndarray:
        """qpos with the base at the origin, level, both legs symmetric at thigh angle a.

        Newton on the knees only converges to the working branch from nearby, so the
        pose walks from the last solved one in steps of at most 0.05 rad."""
        a_last, qpos = self._last_pose
        steps = max(1, math.ceil(abs(a_rad - a_last) / 0.05))
        for a in np.linspace(a_last, a_rad, steps + 1)[1:]:
            for s in SIDES:
                # docs/conventions.md: hip qpos = a − thigh stop, same for A and E and both sides
                qpos[self.qadr[f"{s}_hip_a"]] = a - self._a0
                qpos[self.qadr[f"{s}_hip_e"]] = a - self._a0
                qpos = self._close_loop(qpos, s)
        self._last_pose = (float(a_rad), qpos.copy())
        return qpos.copy()

    # --- constants ---------------------------------------------------------------
    def _constants(self) -> RobotConstants:
        m, d = self.model, self.data
        qpos = m.qpos0.copy()
        qpos[0:7] = [0, 0, 0, 1, 0, 0, 0]
        self._kin(qpos)
        side = "left"
        pivot, pa, pe, _ = self._leg_frame(side)
        pb = self._xz(d.xanchor[self.jnt[f"{side}_knee_b"]])
        pd = self._xz(d.xanchor[self.jnt[f"{side}_knee_d"]])
        # Thigh angle below AE at hip qpos 0 (the mechanical stop), from the link geometry.
        self._a0 = math.atan2(-(pb[1] - pa[1]), -(pb[0] - pa[0]))
        a4 = math.atan2(-(pd[1] - pe[1]), pd[0] - pe[0])
        if abs(a4 - self._a0) > 1e-6:
            raise DesignError(f"rear and front thigh stops differ: {self._a0} vs {a4} rad")
        qpos = self._close_loop(qpos, side)
        self._close_loop(qpos, "right")
        self._last_pose = (self._a0, qpos.copy())  # the stop pose: loop closed, working branch
        self._kin(qpos)
        c_from_b = self._xz(d.site_xpos[self.loops[side][1]])
        l1, l4, l5 = np.linalg.norm(pb - pa), np.linalg.norm(pd - pe), np.linalg.norm(pe - pa)
        l2, l3 = np.linalg.norm(c_from_b - pb), np.linalg.norm(c_from_b - pd)

        body = self._bodies("body")
        mb = float(sum(m.body_mass[b] for b in body))
        com_b, i_b = self._composite(body)
        mleg = [float(sum(m.body_mass[b] for b in self._bodies(("leg", s)))) for s in SIDES]
        mwh = [float(sum(m.body_mass[b] for b in self._bodies(("wheel", s)))) for s in SIDES]
        if abs(mleg[0] - mleg[1]) > 1e-9 or abs(mwh[0] - mwh[1]) > 1e-9:
            raise DesignError(f"left and right legs differ: legs {mleg} kg, wheels {mwh} kg")
        wb = self.wheel_body[side]
        _, i_w = self._composite(self._bodies(("wheel", side)))
        hip = self.jnt[f"{side}_hip_a"]
        wj = self.jnt[f"{side}_wheel"]
        hip_range = m.jnt_range[hip] if m.jnt_limited[hip] else (0.0, math.pi / 2 - self._a0)
        radius = self._wheel_radius(wb)
        ys = [d.xpos[self.wheel_body[s]][1] for s in SIDES]
        self._five = (l1, l2, l3, l4, l5)
        from wheelleg import FiveBar

        fb = FiveBar(float(l1), float(l2), float(l3), float(l4), float(l5))
        a_lo, a_hi = self._a0 + hip_range[0], self._a0 + hip_range[1]
        reach = (float(fb.forward(math.pi - a_lo, a_lo).l0), float(fb.forward(math.pi - a_hi, a_hi).l0))
        return RobotConstants(
            five_bar_m=(float(l1), float(l2), float(l3), float(l4), float(l5)),
            wheel_radius_m=radius,
            half_track_m=float(0.5 * abs(ys[0] - ys[1])),
            body_mass_kg=mb,
            leg_mass_kg=mleg[0],
            wheel_mass_kg=mwh[0],
            total_mass_kg=float(mujoco.mj_getTotalmass(m)),
            gravity_m_s2=float(-m.opt.gravity[2]),
            body_inertia_kg_m2=float(i_b[1, 1]),
            body_com_above_hip_m=float(com_b[2] - d.xanchor[hip][2]),
            body_com_ahead_of_hip_m=float(com_b[0] - pivot[0]),
            wheel_inertia_kg_m2=float(i_w[1, 1]),
            wheel_armature_kg_m2=float(m.dof_armature[m.jnt_dofadr[wj]]),
            hip_armature_kg_m2=float(m.dof_armature[m.jnt_dofadr[hip]]),
            hip_inertia_kg_m2=self._hip_inertia(side, float(l1), float(m.dof_armature[m.jnt_dofadr[hip]])),
            thigh_mass_kg=float(m.body_mass[_id(m, mujoco.mjtObj.mjOBJ_BODY, f"{side}_thigh_a")]),
            shank_mass_kg=float(m.body_mass[_id(m, mujoco.mjtObj.mjOBJ_BODY, f"{side}_shank_d")]),
            wheel_damping_nm_s=float(m.dof_damping[m.jnt_dofadr[wj]]),
            hip_damping_nm_s=float(m.dof_damping[m.jnt_dofadr[hip]]),
            thigh_stop_rad=float(a_lo),
            thigh_max_rad=float(a_hi),
            l0_reach_m=reach,
            hip_stop_rad=self._numeric("thigh_stop_rad", float(a_lo), 1e-5),
            standing_l0_m=self._numeric("standing_l0_m", self._key_l0("standing", fb), 1e-6),
            hip_peak_torque_nm=self._peak_torque(("hip_a", "hip_e")),
            wheel_peak_torque_nm=self._peak_torque(("wheel",)),
            wheel_no_load_speed_rad_s=self._numeric_value("wheel_no_load_speed_rad_s"),
        )

    def _hip_inertia(self, side: str, l1_m: float, armature_kg_m2: float) -> float:
        """What one hip motor turns besides the leg's load (kg·m²): its rotor, the thigh
        (a rod about its hip end) and half the shank's mass at the knee. The support
        estimate takes a take-off's hip acceleration times this out (liftoff3, #17)."""
        m = self.model
        # the front shank's body: the rear one also carries the wheel motor at the axle,
        # which the estimate's wheel mass holds
        thigh = float(m.body_mass[_id(m, mujoco.mjtObj.mjOBJ_BODY, f"{side}_thigh_a")])
        shank = float(m.body_mass[_id(m, mujoco.mjtObj.mjOBJ_BODY, f"{side}_shank_d")])
        return armature_kg_m2 + (thigh / 3.0 + shank / 2.0) * l1_m**2

    def _numeric_value(self, name: str) -> float:
        """A <custom><numeric> constant with nothing in the model to check it against."""
        m = self.model
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, name)
        if i < 0 or m.numeric_size[i] < 1:
            raise DesignError(f"model has no <numeric name={name!r}> (regenerate it with models/generate.py)")
        return float(m.numeric_data[m.numeric_adr[i]])

    def _numeric(self, name: str, geometric: float, tol: float) -> float:
        """A <custom><numeric> constant, checked against what the model's geometry says."""
        v = self._numeric_value(name)
        if abs(v - geometric) > tol:
            raise DesignError(f"model numeric {name} = {v} disagrees with its geometry ({geometric})")
        return v

    def _key_l0(self, key: str, fb) -> float:
        """Left leg length at a keyframe, from its hip joints (docs/conventions.md)."""
        k = _id(self.model, mujoco.mjtObj.mjOBJ_KEY, key)
        q = self.model.key_qpos[k]
        qa, qe = q[self.qadr["left_hip_a"]], q[self.qadr["left_hip_e"]]
        return float(fb.forward(math.pi - (self._a0 + qa), self._a0 + qe).l0)

    def _peak_torque(self, joints: tuple[str, ...]) -> float:
        """Symmetric ctrlrange bound shared by the actuators of these joints on both sides, N·m."""
        m = self.model
        bounds = set()
        for s in SIDES:
            for j in joints:
                a = int(m.actuator(f"{s}_{j}").id)
                lo, hi = m.actuator_ctrlrange[a]
                if not m.actuator_ctrllimited[a] or lo != -hi:
                    raise DesignError(f"actuator {s}_{j} needs a symmetric ctrlrange, got [{lo}, {hi}]")
                bounds.add(float(hi))
        if len(bounds) != 1:
            raise DesignError(f"actuators of {joints} differ in ctrlrange: {sorted(bounds)}")
        return bounds.pop()

    def _wheel_radius(self, wb):
        m = self.model
        for g in range(m.ngeom):
            if m.geom_bodyid[g] == wb and m.geom_contype[g] | m.geom_conaffinity[g]:
                if int(m.geom_type[g]) in (int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
                    return float(m.geom_size[g][0])
        raise DesignError("wheel body has no colliding sphere or cylinder geom")

    def _composite(self, bodies):
        """CoM (world) and inertia about it (world axes) of rigid bodies at the current pose."""
        m, d = self.model, self.data
        mass = np.array([m.body_mass[b] for b in bodies])
        pos = np.array([d.xipos[b] for b in bodies])
        com = (mass[:, None] * pos).sum(0) / mass.sum()
        inertia = np.zeros((3, 3))
        for b, mi, p in zip(bodies, mass, pos):
            rot = d.ximat[b].reshape(3, 3)
            r = p - com
            inertia += rot @ np.diag(m.body_inertia[b]) @ rot.T + mi * (r @ r * np.eye(3) - np.outer(r, r))
        return com, inertia

    # --- shape-dependent leg ------------------------------------------------------
    def thigh_angle(self, l0_m: float) -> float:
        """Symmetric thigh angle a for leg length L0 (φ0 = π/2), via the Rust FiveBar."""
        lo, hi = self.constants.l0_reach_m
        if not lo - 1e-9 <= l0_m <= hi + 1e-9:
            raise DesignError(f"L0 = {l0_m:.4f} m is outside the reachable range [{lo:.4f}, {hi:.4f}] m")
        phi1, phi4 = self.five_bar.inverse(l0_m, math.pi / 2)
        return 0.5 * ((math.pi - phi1) + phi4)  # the two agree to f32 precision

    def leg_at(self, l0_m: float, side: str = "left") -> LegShape:
        a = self.thigh_angle(l0_m)
        qpos = self.pose_qpos(a)
        self._kin(qpos)
        pivot, _, _, c = self._leg_frame(side)
        v = c - pivot
        l0 = float(np.linalg.norm(v))
        u = v / l0
        if abs(l0 - l0_m) > 1e-6 or v[1] > -0.5 * l0:  # wrong length or C not below the hips
            raise DesignError(f"posing the MJCF leg at L0 = {l0_m:.4f} m gave L0 = {l0:.4f} m, C at {v} m")
        com, inertia = self._composite(self.leg_bodies[side])
        rc = self._xz(com) - pivot
        lm = float(rc @ u)
        off = float(abs(rc[0] * u[1] - rc[1] * u[0]))
        # Rotor inertia seen by the virtual leg angle at fixed L0: J⁻¹ column φ0.
        jac = np.asarray(self.five_bar.jacobian(math.pi - a, a), dtype=float)
        dphi = np.linalg.solve(jac, [0.0, 1.0])
        jh = self.constants.hip_armature_kg_m2 * float(dphi @ dphi)
        names = {n.removeprefix(f"{side}_"): float(qpos[self.qadr[n]]) for n in self.qadr if n.startswith(side)}
        return LegShape(l0, a, l0 - lm, lm, off, float(inertia[1, 1]), jh, names)

    def plant(self, l0_m: float, hip_rotor: bool = False) -> PlantParams:
        """One leg with half the body at leg length L0 (the LQR design model).

        hip_rotor adds the hip rotors reflected to the virtual leg angle; off by
        default (README: it bends the gains near full extension beyond a cubic)."""
        c = self.constants
        leg = self.leg_at(l0_m)
        return PlantParams(
            wheel_radius_m=c.wheel_radius_m,
            leg_com_to_axle_m=leg.com_to_axle_m,
            leg_com_to_hip_m=leg.com_to_hip_m,
            body_com_above_hip_m=c.body_com_above_hip_m,
            wheel_mass_kg=c.wheel_mass_kg,
            leg_mass_kg=c.leg_mass_kg,
            body_mass_kg=0.5 * c.body_mass_kg,
            wheel_inertia_kg_m2=c.wheel_inertia_kg_m2,
            leg_inertia_kg_m2=leg.inertia_kg_m2,
            body_inertia_kg_m2=0.5 * c.body_inertia_kg_m2,
            gravity_m_s2=c.gravity_m_s2,
            wheel_armature_kg_m2=c.wheel_armature_kg_m2,
            hip_armature_kg_m2=leg.hip_armature_virtual_kg_m2 if hip_rotor else 0.0,
        )
