"""The hand-derived model and MuJoCo describe the same robot: unstable pitch pole."""

import pytest

from lqr_design.crosscheck import cross_check


def test_pitch_pole_matches_mujoco(robot):
    checks = cross_check(robot, [0.11, 0.18, 0.27])
    for c in checks:
        print(f"L0 {c.l0_m:.3f} m: MuJoCo {c.mujoco_pole_rad_s:.4f}, CasADi {c.hand_pole_rad_s:.4f} rad/s ({100 * c.rel_error:.3f}%)")
        assert c.equilibrium_qacc < 1e-3
        assert c.rel_error < 0.05
        assert c.rel_error < 0.005  # measured ≤ 0.08 %
        assert c.hand_pole_rad_s == pytest.approx(c.rigid_pole_rad_s, rel=1e-3)
    assert 8.0 < min(c.mujoco_pole_rad_s for c in checks) < max(c.mujoco_pole_rad_s for c in checks) < 10.0
