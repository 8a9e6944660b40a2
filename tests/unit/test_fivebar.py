"""Five-bar kinematics through the bindings, against an independent numpy
implementation of the seed's equations (2.1)-(2.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wheelleg

L1, L2, L3, L4, L5 = 0.11, 0.18, 0.18, 0.11, 0.09


def seed_forward(phi1: np.ndarray, phi4: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Seed eq. 2.2: phi2 = 2 atan((B0 + sqrt(A0^2 + B0^2 - C0^2)) / (A0 + C0)), in float64."""
    bx, by = L1 * np.cos(phi1), L1 * np.sin(phi1)
    dx, dy = L5 + L4 * np.cos(phi4), L4 * np.sin(phi4)
    a0 = 2 * L2 * (dx - bx)
    b0 = 2 * L2 * (dy - by)
    c0 = L2**2 + (dx - bx) ** 2 + (dy - by) ** 2 - L3**2
    phi2 = 2 * np.arctan2(b0 + np.sqrt(a0**2 + b0**2 - c0**2), a0 + c0)
    cx, cy = bx + L2 * np.cos(phi2), by + L2 * np.sin(phi2)
    return np.hypot(cx - L5 / 2, cy), np.arctan2(cy, cx - L5 / 2)


@pytest.fixture(scope="module")
def leg() -> wheelleg.FiveBar:
    return wheelleg.FiveBar()


@pytest.fixture(scope="module")
def poses() -> tuple[np.ndarray, np.ndarray]:
    """1000 random hip-angle pairs over the robot's joint range (thigh 0.10472..1.45 rad below AE)."""
    rng = np.random.default_rng(7)
    a1 = rng.uniform(0.10472, 1.45, 1000)
    a4 = rng.uniform(0.10472, 1.45, 1000)
    return math.pi - a1, a4


def test_defaults_are_the_robots(leg: wheelleg.FiveBar) -> None:
    """FiveBar() is the generated robot's leg (ROBOT, read from the MJCF that params.toml made)."""
    lengths = (leg.l1, leg.l2, leg.l3, leg.l4, leg.l5)
    assert lengths == tuple(wheelleg.ROBOT[f"l{i}_m"] for i in range(1, 6))
    assert lengths == pytest.approx((L1, L2, L3, L4, L5), abs=1e-6)  # the MJCF's 1 µm rounding
    assert wheelleg.FiveBar(l5=0.1).l5 == pytest.approx(0.1)


def test_forward_matches_seed_equations(leg: wheelleg.FiveBar, poses: tuple[np.ndarray, np.ndarray]) -> None:
    phi1, phi4 = poses
    l0_ref, phi0_ref = seed_forward(phi1, phi4)
    out = leg.forward_many(phi1, phi4)
    assert out["ok"].all()
    np.testing.assert_allclose(out["l0"], l0_ref, atol=2e-6)
    np.testing.assert_allclose(out["phi0"], phi0_ref, atol=2e-5)
    # The scalar form agrees with the vectorised one.
    p = leg.forward(float(phi1[0]), float(phi4[0]))
    assert p.l0 == pytest.approx(out["l0"][0], abs=1e-7)
    assert p.c == pytest.approx((out["cx"][0], out["cy"][0]), abs=1e-7)
    # C closes both loops: |BC| = L2 and |DC| = L3.
    assert math.dist(p.b, p.c) == pytest.approx(L2, abs=1e-6)
    assert math.dist(p.d, p.c) == pytest.approx(L3, abs=1e-6)


def test_symmetric_leg_is_vertical(leg: wheelleg.FiveBar) -> None:
    p = leg.forward(math.pi - 0.6, 0.6)
    assert p.phi0 == pytest.approx(math.pi / 2, abs=1e-6)
    assert p.c[0] == pytest.approx(L5 / 2, abs=1e-6)
    assert p.l0 == pytest.approx(0.18027, abs=1e-5)


def test_jacobian_matches_finite_differences(leg: wheelleg.FiveBar, poses: tuple[np.ndarray, np.ndarray]) -> None:
    phi1, phi4 = poses
    h = 1e-6
    j = leg.jacobian_many(phi1, phi4)
    d1 = (np.stack(seed_forward(phi1 + h, phi4)) - np.stack(seed_forward(phi1 - h, phi4))) / (2 * h)
    d4 = (np.stack(seed_forward(phi1, phi4 + h)) - np.stack(seed_forward(phi1, phi4 - h))) / (2 * h)
    fd = np.stack([d1.T, d4.T], axis=2)  # (N, 2 rows, 2 cols)
    scale = np.abs(fd).max(axis=2, keepdims=True)
    rel = np.abs(j - fd) / scale
    assert rel.max() <= 1e-3, f"worst relative Jacobian error {rel.max():.2e}"
    np.testing.assert_allclose(leg.jacobian(float(phi1[3]), float(phi4[3])), j[3], rtol=1e-6)


def test_virtual_power_and_inverse_vmc(leg: wheelleg.FiveBar, poses: tuple[np.ndarray, np.ndarray]) -> None:
    rng = np.random.default_rng(1)
    for phi1, phi4 in zip(*(p[:200] for p in poses)):
        f, tp = rng.uniform(-150, 150), rng.uniform(-10, 10)
        w1, w4 = rng.uniform(-20, 20, 2)
        t1, t4 = leg.joint_torques(phi1, phi4, f, tp)
        dl0, dphi0 = leg.leg_velocity(phi1, phi4, w1, w4)
        assert t1 * w1 + t4 * w4 == pytest.approx(f * dl0 + tp * dphi0, rel=1e-4, abs=1e-3)
        f2, tp2 = leg.virtual_forces(phi1, phi4, t1, t4)
        assert (f2, tp2) == pytest.approx((f, tp), rel=1e-3, abs=1e-3)


def test_inverse_undoes_forward(leg: wheelleg.FiveBar, poses: tuple[np.ndarray, np.ndarray]) -> None:
    phi1, phi4 = poses
    out = leg.forward_many(phi1, phi4)
    q1, q4 = leg.inverse_many(out["l0"], out["phi0"])
    assert np.abs(q1 - phi1).max() <= 1e-4
    assert np.abs(q4 - phi4).max() <= 1e-4
    assert leg.inverse(0.18027, math.pi / 2) == pytest.approx((math.pi - 0.6, 0.6), abs=1e-4)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda g: g.forward(float("nan"), 0.5), "phi1_rad must be finite"),
        (lambda g: g.forward(2.5, float("inf")), "phi4_rad must be finite"),
        (lambda g: g.inverse(0.5, math.pi / 2), "out of workspace: l0 = 0.5"),
        (lambda g: g.joint_torques(2.5, 0.6, float("nan"), 0.0), "force_n must be finite"),
        (lambda g: g.virtual_forces(2.5, 0.6, 0.0, float("-inf")), "t4_nm must be finite"),
        (lambda g: wheelleg.FiveBar(l2=-0.18), "l2_m = -0.18 is outside"),
        (lambda g: wheelleg.FiveBar(l5=0.5).forward(math.pi, 0.0), "unreachable leg pose"),
        (lambda g: g.forward_many(np.array([2.5, np.nan]), np.array([0.6, 0.6])), "at index 1: phi1_rad"),
        (lambda g: g.forward_many(np.zeros(3), np.zeros(2)), "phi1 has 3 elements but phi4 has 2"),
    ],
)
def test_bad_input_raises_value_error_naming_it(leg: wheelleg.FiveBar, call, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call(leg)


def test_non_strict_many_marks_bad_poses(leg: wheelleg.FiveBar) -> None:
    out = leg.forward_many(np.array([2.5, np.nan, 2.6]), np.array([0.6, 0.6, np.inf]), strict=False)
    assert out["ok"].tolist() == [True, False, False]
    assert np.isfinite(out["l0"][0]) and np.isnan(out["l0"][1:]).all()
