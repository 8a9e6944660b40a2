"""Parameters come from the MJCF and equal the seed's table."""

import math

import numpy as np
import pytest


def test_masses_equal_seed(robot):
    c = robot.constants
    assert c.body_mass_kg == pytest.approx(2.839, abs=1e-9)
    assert c.leg_mass_kg == pytest.approx(0.715, abs=1e-9)
    assert c.wheel_mass_kg == pytest.approx(0.183, abs=1e-9)
    assert c.total_mass_kg == pytest.approx(4.635, abs=1e-9)
    assert c.body_mass_kg + 2 * c.leg_mass_kg + 2 * c.wheel_mass_kg == pytest.approx(c.total_mass_kg, abs=1e-9)


def test_geometry_equals_seed(robot):
    c = robot.constants
    np.testing.assert_allclose(c.five_bar_m, [0.11, 0.18, 0.18, 0.11, 0.09], atol=1e-6)
    assert c.wheel_radius_m == pytest.approx(0.05)
    assert c.half_track_m == pytest.approx(0.1577, abs=1e-9)
    assert c.gravity_m_s2 == pytest.approx(9.81)
    assert c.thigh_stop_rad == pytest.approx(0.10472, abs=1e-5)
    assert c.thigh_max_rad == pytest.approx(1.45, abs=1e-5)
    # docs/conventions.md: symmetric leg 0.1040 m at the stop, 0.2795 m at a = 1.45 rad
    assert c.l0_reach_m[0] == pytest.approx(0.1040, abs=1e-4)
    assert c.l0_reach_m[1] == pytest.approx(0.2795, abs=1e-4)
    assert c.body_com_ahead_of_hip_m == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("l0", [0.11, 0.18, 0.27])
def test_leg_shape_is_posed_from_links(robot, l0):
    leg = robot.leg_at(l0)
    assert leg.l0_m == pytest.approx(l0, abs=1e-6)
    assert leg.com_to_axle_m + leg.com_to_hip_m == pytest.approx(leg.l0_m, abs=1e-12)
    assert leg.com_off_axis_m < 1e-9  # symmetric links: CoM on the virtual leg
    # The wheel motor at C pulls the CoM toward the axle: not the fixed L = L0/2.
    assert 0.2 < leg.com_to_axle_m / leg.l0_m < 0.32
    assert 0.003 < leg.inertia_kg_m2 < 0.008


def test_leg_com_hand_sum_at_standing(robot):
    """At L0 = 0.18 m: CoM of the four links and the motor from the link geometry by hand."""
    leg = robot.leg_at(0.18)
    a = leg.a_rad
    l1, l2, _, _, l5 = robot.constants.five_bar_m
    # leg frame: x forward, y down; A = (0, 0), E = (l5, 0)
    b = np.array([-l1 * math.cos(a), l1 * math.sin(a)])
    d = np.array([l5 + l1 * math.cos(a), l1 * math.sin(a)])
    c = np.array([l5 / 2, 0.18])
    parts = [(0.07, b / 2), (0.07, (np.array([l5, 0]) + d) / 2), (0.105, (b + c) / 2), (0.105, (d + c) / 2), (0.365, c)]
    com = sum(m * p for m, p in parts) / sum(m for m, _ in parts)
    assert leg.com_to_hip_m == pytest.approx(com[1], abs=1e-6)


def test_pose_matches_standing_keyframe(robot):
    import mujoco

    q = robot.pose_qpos(robot.thigh_angle(0.18))
    key = robot.model.key("standing").qpos
    np.testing.assert_allclose(q[7:], key[7:], atol=1e-5)
    del mujoco


def test_generated_robot_constants_are_the_parameter_files(robot):
    """hip stop, standing leg length, motor peaks and the wheel's inertias reach ROBOT (gains.rs) from params.toml."""
    from wheelleg import ROBOT
    from wheelleg import model as wm

    p, c = wm.params(), robot.constants
    assert c.hip_stop_rad == p["geometry"]["thigh_stop_rad"]
    assert c.standing_l0_m == p["keyframe"]["standing_l0_m"]
    assert c.hip_peak_torque_nm == p["motor"]["hip"]["peak_torque_nm"]
    assert c.wheel_peak_torque_nm == p["motor"]["wheel"]["peak_torque_nm"]
    assert c.wheel_no_load_speed_rad_s == pytest.approx(p["motor"]["wheel"]["no_load_speed_rad_s"], rel=1e-8)
    assert c.wheel_armature_kg_m2 == pytest.approx(p["motor"]["wheel"]["armature_kgm2"], rel=1e-8)
    # flightodo (#17): the wheel's spin inertia is about its axle: between a ring's m r² and a third of it
    r, m = p["geometry"]["wheel_radius_m"], p["wheel"]["mass_kg"]
    assert 0.3 * m * r**2 < c.wheel_inertia_kg_m2 < m * r**2
    # liftoff3 (#17): the hip's rotor, thigh and half a shank, from the parameter file
    leg, l1 = p["leg"], c.five_bar_m[0]
    hip_inertia = p["motor"]["hip"]["armature_kgm2"] + (leg["thigh_mass_kg"] / 3 + leg["shank_mass_kg"] / 2) * l1**2
    assert c.hip_inertia_kg_m2 == pytest.approx(hip_inertia, rel=1e-6)
    # the links' masses of the five-bar's statics (controller/leg_weight.rs)
    assert (c.thigh_mass_kg, c.shank_mass_kg) == pytest.approx((leg["thigh_mass_kg"], leg["shank_mass_kg"]), rel=1e-8)
    for key, value in (
        ("hip_stop_rad", c.hip_stop_rad),
        ("standing_l0_m", c.standing_l0_m),
        ("hip_torque_max_nm", c.hip_peak_torque_nm),
        ("wheel_torque_max_nm", c.wheel_peak_torque_nm),
        ("wheel_no_load_speed_rad_s", c.wheel_no_load_speed_rad_s),
        ("wheel_inertia_kgm2", c.wheel_inertia_kg_m2),  # flightodo (#17)
        ("wheel_armature_kgm2", c.wheel_armature_kg_m2),
        ("hip_inertia_kgm2", c.hip_inertia_kg_m2),
        ("thigh_mass_kg", c.thigh_mass_kg),
        ("shank_mass_kg", c.shank_mass_kg),
    ):
        assert ROBOT[key] == pytest.approx(value, rel=1e-7), key
