"""A, B of the CasADi Newton-Euler model against an independent sympy Lagrangian."""

import numpy as np
import pytest
import sympy as sp

from lqr_design.model import dynamics, linearize


def lagrangian_ab(p):
    """Energy method: A, B from the mass matrix and potential Hessian at upright."""
    t = sp.symbols("t")
    x, th, ph = (sp.Function(n)(t) for n in ("x", "th", "ph"))
    R, L, LM, l, mw, mp, M, Iw, Ip, IM, g, Jw, Jh = sp.symbols("R L L_M l m_w m_p M I_w I_p I_M g J_w J_h")  # noqa: E741 -- the seed's symbols
    T, Tp = sp.symbols("T T_p")
    q = [x, th, ph]
    dq = [sp.diff(v, t) for v in q]
    leg = sp.Matrix([x + L * sp.sin(th), L * sp.cos(th)])
    body = sp.Matrix([x + (L + LM) * sp.sin(th) - l * sp.sin(ph), (L + LM) * sp.cos(th) + l * sp.cos(ph)])
    vleg, vbody = leg.diff(t), body.diff(t)
    ke = (
        sp.Rational(1, 2) * mw * dq[0] ** 2
        + sp.Rational(1, 2) * Iw * (dq[0] / R) ** 2
        + sp.Rational(1, 2) * Jw * (dq[0] / R - dq[1]) ** 2  # wheel rotor, relative to the leg
        + sp.Rational(1, 2) * mp * vleg.dot(vleg)
        + sp.Rational(1, 2) * Ip * dq[1] ** 2
        + sp.Rational(1, 2) * M * vbody.dot(vbody)
        + sp.Rational(1, 2) * IM * dq[2] ** 2
        + sp.Rational(1, 2) * Jh * (dq[1] + dq[2]) ** 2  # hip rotors, relative to the body
    )
    pe = mp * g * leg[1] + M * g * body[1]
    # Virtual work: T between wheel (angle x/R) and leg (θ about +y); Tp between leg and
    # body (relative angle θ + φ, since φ is nose up = about −y).
    gen = [T / R, -T + Tp, Tp]
    qs, dqs = sp.symbols("q0:3"), sp.symbols("dq0:3")
    sub = {dq[i]: dqs[i] for i in range(3)} | {q[i]: qs[i] for i in range(3)}
    ke_s, pe_s = ke.subs(sub), pe.subs(sub)
    mass = sp.hessian(ke_s, dqs)
    stiff = sp.hessian(pe_s, qs)
    bq = sp.Matrix([[sp.diff(gi, u) for u in (T, Tp)] for gi in gen])
    vals = dict(zip((R, L, LM, l, mw, mp, M, Iw, Ip, IM, g, Jw, Jh), p.vector()))
    zero = {s: 0 for s in qs + dqs}
    m0 = np.array(mass.subs(zero).subs(vals), dtype=float)
    k0 = np.array(stiff.subs(zero).subs(vals), dtype=float)
    b0 = np.array(bq.subs(vals), dtype=float)
    acc_q, acc_u = -np.linalg.solve(m0, k0), np.linalg.solve(m0, b0)
    order = [1, 0, 2]  # state [θ, θ̇, x, ẋ, φ, φ̇] vs q = [x, θ, φ]
    a = np.zeros((6, 6))
    b = np.zeros((6, 2))
    for r, qi in enumerate(order):
        a[2 * r, 2 * r + 1] = 1.0
        for c, qj in enumerate(order):
            a[2 * r + 1, 2 * c] = acc_q[qi, qj]
        b[2 * r + 1] = acc_u[qi]
    return a, b


@pytest.mark.parametrize("hip_rotor", [False, True])
def test_ab_match_lagrangian(robot, hip_rotor):
    p = robot.plant(0.18, hip_rotor=hip_rotor)
    a, b = linearize(p)
    a_ref, b_ref = lagrangian_ab(p)
    np.testing.assert_allclose(a, a_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b, b_ref, rtol=1e-9, atol=1e-9)
    # Numbers at 0.18 m, so a regression in either derivation shows as a value.
    assert a[1, 0] > 0 and a[5, 4] > 0  # leg and body fall over without control
    assert b[3, 0] > 0  # positive wheel torque accelerates the robot forward


def test_upright_is_equilibrium_and_errata(robot):
    p = robot.plant(0.18)
    assert np.abs(dynamics(np.zeros(6), np.zeros(2), p)).max() < 1e-12
    # (1.9) erratum: body pitch with θ = 0 must feel P_M·l·sinφ (gravity), not sinθ = 0.
    s = np.array([0, 0, 0, 0, 0.01, 0])
    assert dynamics(s, np.zeros(2), p)[5] > 0.0
