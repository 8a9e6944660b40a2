"""The MJCF legs are the seed's five-bar: MuJoCo kinematics vs wheelleg.FiveBar and an independent reference."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import wheelleg
from wheelleg import model as wm

TOL_M = 1e-4  # 0.1 mm, issue 3


def reference_five_bar(phi1: float, phi4: float, l1=0.11, l2=0.18, l3=0.18, l4=0.11, l5=0.09):
    """Independent numpy five-bar (circle intersection, C below the hips): (C_x, C_y, L0, φ0)."""
    b = np.array([l1 * math.cos(phi1), l1 * math.sin(phi1)])
    d = np.array([l5 + l4 * math.cos(phi4), l4 * math.sin(phi4)])
    bd = d - b
    dist = np.linalg.norm(bd)
    along = (l2**2 - l3**2 + dist**2) / (2 * dist)
    h = math.sqrt(l2**2 - along**2)
    mid = b + along * bd / dist
    perp = np.array([-bd[1], bd[0]]) / dist
    c = max(mid + h * perp, mid - h * perp, key=lambda p: p[1])  # y down: the lower branch
    v = c - np.array([l5 / 2, 0.0])
    return c[0], c[1], float(np.hypot(*v)), float(math.atan2(v[1], v[0]))


def hip_grid(robot, n: int):
    lo, hi = robot.model.jnt_range[robot.model.joint("left_hip_a").id]
    qs = np.linspace(lo, hi, n)
    return list(itertools.product(qs, qs))


def test_axle_matches_five_bar(sim):
    r, d = sim.robot, sim.data
    fb = wheelleg.FiveBar()
    r.reset(d, "standing")
    worst_c = worst_l0 = worst_phi0 = 0.0
    pairs = hip_grid(r, 11)  # 121 pairs over the whole joint box
    assert len(pairs) >= 100
    for side in wm.SIDES:
        r.reset(d, "standing")
        for qa, qe in pairs:
            r.set_hips(d, side, qa, qe)
            phi1, phi4 = r.hip_angles_rad(d, side)
            pose = fb.forward(phi1, phi4)
            c = r.axle_in_leg_frame_m(d, side)
            v = c - np.array([fb.l5 / 2, 0.0])
            worst_c = max(worst_c, float(np.linalg.norm(c - np.array(pose.c))))
            worst_l0 = max(worst_l0, abs(float(np.hypot(*v)) - pose.l0))
            worst_phi0 = max(worst_phi0, abs(float(np.arctan2(v[1], v[0])) - pose.phi0))
    print(
        f"\nFiveBar agreement over {len(pairs)} pairs per side: |dC| {worst_c * 1e3:.2e} mm, "
        f"|dL0| {worst_l0 * 1e3:.2e} mm, |dphi0| {worst_phi0:.2e} rad"
    )
    assert worst_c < TOL_M
    assert worst_l0 < TOL_M
    assert worst_phi0 < 1e-3


def test_wheelleg_five_bar_matches_reference():
    fb = wheelleg.FiveBar()
    for phi1, phi4 in [(np.pi - 0.3, 0.3), (np.pi - 1.2, 0.4), (np.pi - 0.2, 1.3), (np.pi - 1.45, 1.45)]:
        cx, cy, l0, phi0 = reference_five_bar(phi1, phi4)
        p = fb.forward(phi1, phi4)
        assert abs(p.c[0] - cx) < 1e-6 and abs(p.c[1] - cy) < 1e-6
        assert abs(p.l0 - l0) < 1e-6 and abs(p.phi0 - phi0) < 1e-5


def test_reachable_range_and_singularity_margin(sim):
    """Within the joint ranges the leg never reaches a singular pose (A-B-C, E-D-C or B-C-D collinear)."""
    r = sim.robot
    lo, hi = r.model.jnt_range[r.model.joint("left_hip_a").id]
    assert lo == 0.0
    assert hi == pytest.approx(wm.params()["geometry"]["thigh_max_rad"] - wm.HIP_STOP_RAD, abs=1e-9)
    fb = wheelleg.FiveBar()
    l0s, margins = [], []
    for qa, qe in itertools.product(np.linspace(lo, hi, 60), repeat=2):
        p = fb.forward(np.pi - (wm.HIP_STOP_RAD + qa), wm.HIP_STOP_RAD + qe)
        l0s.append(p.l0)
        margins.append(min(abs(np.sin(p.phi2 - p.phi1)), abs(np.sin(p.phi3 - p.phi4)), abs(np.sin(p.phi2 - p.phi3))))
    sym = [fb.forward(np.pi - (wm.HIP_STOP_RAD + q), wm.HIP_STOP_RAD + q).l0 for q in (lo, hi)]
    print(
        f"\nL0 over the joint box: {min(l0s):.4f}..{max(l0s):.4f} m; symmetric {sym[0]:.4f}..{sym[1]:.4f} m; "
        f"min |sin| of the singular angles {min(margins):.3f}"
    )
    assert sym[0] == pytest.approx(0.1040, abs=1e-4)
    assert sym[1] == pytest.approx(0.2795, abs=1e-4)
    assert max(l0s) < 0.2865 - 0.005
    assert min(margins) > 0.1


def test_standing_key(sim):
    r, d = sim.robot, sim.data
    r.reset(d, "standing")
    fb = wheelleg.FiveBar()
    for side in wm.SIDES:
        pose = fb.forward(*r.hip_angles_rad(d, side))
        assert pose.l0 == pytest.approx(0.18, abs=1e-6)
        assert r.loop_gap_m(d, side) < 1e-6
        assert d.body(f"{side}_wheel").xpos[2] == pytest.approx(0.05, abs=1e-6)  # on the floor
    np.testing.assert_allclose(d.qpos[3:7], [1, 0, 0, 0], atol=1e-12)  # body level
    # robot CoM above the axles
    assert d.subtree_com[0][0] == pytest.approx(d.body("left_wheel").xpos[0], abs=1e-6)
