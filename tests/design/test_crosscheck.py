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


def test_the_delayed_loop_matches_mujoco(design):
    """dlqr (#17): a wheel-only LQR designed on the hand model at 2 ms of latency, closed on the hand
    model and on MuJoCo's linearization with the same delay line, at 2 and 6 ms: both stable, and
    the least damped fast mode (the one the latency moves) agrees."""
    from lqr_design.crosscheck import delayed_cross_check

    checks = delayed_cross_check(design, [0.11, 0.18, 0.27])
    for c in checks:
        print(f"L0 {c.l0_m:.3f} m, {1e3 * c.latency_s:.0f} ms: MuJoCo {c.mujoco_rate_rad_s:.2f}, CasADi "
              f"{c.hand_rate_rad_s:.2f} rad/s ({100 * c.rel_error:.1f}%); max |z| {c.mujoco_radius:.5f} vs {c.hand_radius:.5f}")  # fmt: skip
        assert c.mujoco_radius < 1.0 and c.hand_radius < 1.0
        assert c.mujoco_radius == pytest.approx(c.hand_radius, abs=2e-5)  # the slow travel mode
        # measured: 4-7 % at 2 ms; 16-27 % at 6 ms, where the flexible five-bar (hip PD, soft loop
        # constraints) and the rigid-leg hand model part most
        assert c.rel_error < (0.1 if c.latency_s < 0.003 else 0.35)
