"""The seed's one-leg + half-body model, eqs. (1.1)-(1.9), symbolically in CasADi.

Errata fixed (DESIGN.md §3): (1.8) uses l·cosφ, (1.9) uses P_M·l·sinφ.
Added to the seed: the wheel and hip motor rotor inertias (MJCF armature); the
wheel rotor alone is about three times the wheel's own inertia.
State s = [θ, θ̇, x, ẋ, φ, φ̇], input u = [T, Tp] (docs/conventions.md).
The eight Newton-Euler equations are linear in the unknowns
[ẍ, θ̈, φ̈, N, P, N_M, P_M, N_f]; solving them eliminates the internal forces and
gives ṡ = f(s, u, p). A, B are CasADi jacobians of f at the upright equilibrium.
"""

from __future__ import annotations

from dataclasses import astuple, dataclass, fields

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class PlantParams:
    """One leg carrying half the body, at one leg length."""

    wheel_radius_m: float  # R
    leg_com_to_axle_m: float  # L: leg CoM to wheel axle, along the leg
    leg_com_to_hip_m: float  # L_M: leg CoM to the hip pivot (L5/2, 0); L + L_M = L0
    body_com_above_hip_m: float  # l: body CoM to the hip pivot (above it when positive)
    wheel_mass_kg: float  # m_w: one wheel
    leg_mass_kg: float  # m_p: one leg, four links
    body_mass_kg: float  # M: half the body
    wheel_inertia_kg_m2: float  # I_w: one wheel about its axle
    leg_inertia_kg_m2: float  # I_p: one leg about its CoM, pitch axis
    body_inertia_kg_m2: float  # I_M: half the body about its CoM, pitch axis
    gravity_m_s2: float  # g
    wheel_armature_kg_m2: float = 0.0  # J_w: wheel-motor rotor inertia on the wheel joint (MJCF armature)
    hip_armature_kg_m2: float = 0.0  # J_h: both hip rotors reflected to the virtual leg angle at this L0

    def vector(self) -> np.ndarray:
        return np.array(astuple(self), dtype=float)

    @property
    def l0_m(self) -> float:
        return self.leg_com_to_axle_m + self.leg_com_to_hip_m


def _build() -> ca.Function:
    names = [f.name for f in fields(PlantParams)]
    p = ca.SX.sym("p", len(names))
    R, L, LM, l, mw, mp, M, Iw, Ip, IM, g, Jw, Jh = (p[i] for i in range(len(names)))  # noqa: E741 -- the seed's symbols

    q = ca.SX.sym("q", 3)  # x, θ, φ
    dq = ca.SX.sym("dq", 3)
    ddq = ca.SX.sym("ddq", 3)
    x, th, ph = q[0], q[1], q[2]
    ddx, ddth, ddph = ddq[0], ddq[1], ddq[2]
    T, Tp = ca.SX.sym("T"), ca.SX.sym("Tp")
    N, P, NM, PM, Nf = (ca.SX.sym(n) for n in ("N", "P", "N_M", "P_M", "N_f"))

    def d2(expr: ca.SX) -> ca.SX:
        """Second time derivative of a position expression in q."""
        vel = ca.jtimes(expr, q, dq)
        return ca.jtimes(vel, q, dq) + ca.jtimes(vel, dq, ddq)

    # Motor rotors are not in the seed: each is an inertia on its joint's relative
    # coordinate (MuJoCo armature), so the torque passed on is the motor torque less
    # what spins the rotor. Wheel joint rate ẋ/R − θ̇; virtual hip rate θ̇ + φ̇.
    Tw = T - Jw * (ddx / R - ddth)
    Tpw = Tp - Jh * (ddth + ddph)
    eqs = ca.vertcat(
        mw * ddx - (Nf - N),  # (1.1) wheel, horizontal
        Iw * ddx / R - (Tw - Nf * R),  # (1.2) wheel, rotation
        (N - NM) - mp * d2(x + L * ca.sin(th)),  # (1.4) leg, horizontal
        (P - PM - mp * g) - mp * d2(L * ca.cos(th)),  # (1.5) leg, vertical
        Ip * ddth  # (1.6) leg, rotation about its CoM
        - ((P * L + PM * LM) * ca.sin(th) - (N * L + NM * LM) * ca.cos(th) - Tw + Tpw),
        NM - M * d2(x + (L + LM) * ca.sin(th) - l * ca.sin(ph)),  # (1.7) body, horizontal
        (PM - M * g) - M * d2((L + LM) * ca.cos(th) + l * ca.cos(ph)),  # (1.8) erratum fixed
        IM * ddph - (Tpw + NM * l * ca.cos(ph) + PM * l * ca.sin(ph)),  # (1.9) erratum fixed
    )
    unknowns = ca.vertcat(ddq, N, P, NM, PM, Nf)
    coef = ca.jacobian(eqs, unknowns)  # eqs are affine in the unknowns
    rest = ca.substitute(eqs, unknowns, ca.DM.zeros(unknowns.shape[0]))
    sol = ca.solve(coef, -rest)

    s = ca.vertcat(th, dq[1], x, dq[0], ph, dq[2])
    u = ca.vertcat(T, Tp)
    sdot = ca.vertcat(dq[1], sol[1], dq[0], sol[0], dq[2], sol[2])
    # s is a permutation of (q, dq), so jacobians with respect to s are well defined.
    a = ca.jacobian(sdot, s)
    b = ca.jacobian(sdot, u)
    forces = sol[3:]
    return ca.Function("plant", [s, u, p], [sdot, a, b, forces], ["s", "u", "p"], ["sdot", "A", "B", "forces"])


_PLANT = _build()
_AB_MAP: dict[int, ca.Function] = {}


def dynamics(s: np.ndarray, u: np.ndarray, params: PlantParams) -> np.ndarray:
    """ṡ = f(s, u) of the nonlinear model (rad, m, s units as in the state)."""
    return np.asarray(_PLANT(s, u, params.vector())[0]).ravel()


def support_forces(s: np.ndarray, u: np.ndarray, params: PlantParams) -> np.ndarray:
    """Internal forces [N, P, N_M, P_M, N_f] in newtons at state s, input u."""
    return np.asarray(_PLANT(s, u, params.vector())[3]).ravel()


def linearize(params: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """A (6x6), B (6x2) at the upright equilibrium s = 0, u = 0."""
    out = _PLANT(np.zeros(6), np.zeros(2), params.vector())
    return np.asarray(out[1]), np.asarray(out[2])


def linearize_many(params: list[PlantParams]) -> tuple[np.ndarray, np.ndarray]:
    """A (n,6,6), B (n,6,2) for a batch of parameter sets, in one CasADi map call."""
    n = len(params)
    if n not in _AB_MAP:
        pm = ca.MX.sym("p", len(fields(PlantParams)))
        out = _PLANT(ca.DM.zeros(6), ca.DM.zeros(2), pm)
        _AB_MAP[n] = ca.Function("ab", [pm], [out[1], out[2]]).map(n)
    a, b = _AB_MAP[n](np.stack([p.vector() for p in params], axis=1))
    # map() concatenates the outputs side by side: [A_1 A_2 ...]
    a = np.asarray(a).reshape(6, n, 6).transpose(1, 0, 2)
    b = np.asarray(b).reshape(6, n, 2).transpose(1, 0, 2)
    return a, b
