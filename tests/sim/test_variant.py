"""Robot variants (wheelleg.sim.variant): each key changes the compiled model as it says, bad keys are named."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from wheelleg import model as wm
from wheelleg.sim import ScenarioError, load_scenario
from wheelleg.sim.simulation import Simulation
from wheelleg.sim.variant import HIP_JOINTS, LINK_JOINTS, WHEEL_JOINTS, RobotVariant, VariantError, load_variant


@pytest.fixture(scope="module")
def nominal() -> mujoco.MjModel:
    return wm.load("scene.xml")


def _base(m: mujoco.MjModel) -> int:
    return int(m.body("base").id)


def _robot_mass_kg(m: mujoco.MjModel) -> float:
    return float(m.body_subtreemass[_base(m)])


def _subtree_com_base_m(m: mujoco.MjModel) -> np.ndarray:
    """The robot's centre of mass in the base frame at the standing key."""
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("standing").id)
    mujoco.mj_forward(m, d)
    b = _base(m)
    return d.xmat[b].reshape(3, 3).T @ (d.subtree_com[b] - d.xpos[b])


def test_nominal_variant_is_the_shipped_model(nominal):
    m = load_variant("scene.xml", RobotVariant())
    assert m.nbody == nominal.nbody
    np.testing.assert_array_equal(m.body_mass, nominal.body_mass)
    np.testing.assert_array_equal(m.body_inertia, nominal.body_inertia)


def test_body_mass_scale_scales_mass_and_inertia_of_the_base(nominal):
    m = load_variant("scene.xml", {"body_mass_scale": 1.15})
    b = _base(m)
    assert m.body_mass[b] == pytest.approx(1.15 * nominal.body_mass[b])
    np.testing.assert_allclose(m.body_inertia[b], 1.15 * nominal.body_inertia[b])
    assert _robot_mass_kg(m) == pytest.approx(_robot_mass_kg(nominal) + 0.15 * nominal.body_mass[b])


def test_com_offset_moves_the_base_centre_of_mass(nominal):
    m = load_variant("scene.xml", {"com_x_m": 0.02, "com_y_m": -0.01, "com_z_m": 0.03})
    b = _base(m)
    np.testing.assert_allclose(m.body_ipos[b], nominal.body_ipos[b] + [0.02, -0.01, 0.03], atol=1e-12)
    # the whole robot's CoM moves by the base's share of the shift
    share = nominal.body_mass[b] / _robot_mass_kg(nominal)
    shift = _subtree_com_base_m(m) - _subtree_com_base_m(nominal)
    np.testing.assert_allclose(shift, share * np.array([0.02, -0.01, 0.03]), atol=1e-9)


def test_payload_is_a_box_on_the_top_plate(nominal):
    size = (0.1, 0.08, 0.04)
    m = load_variant("scene.xml", {"payload_kg": 0.8, "payload_x_m": 0.05, "payload_y_m": -0.02, "payload_size_m": list(size)})
    p = m.body("payload")
    assert p.mass[0] == pytest.approx(0.8)
    assert int(m.body_parentid[p.id]) == _base(m)
    assert _robot_mass_kg(m) == pytest.approx(_robot_mass_kg(nominal) + 0.8)
    plate = nominal.geom("body")
    plate_top_m = plate.pos[2] + plate.size[2]
    np.testing.assert_allclose(p.pos, [plate.pos[0] + 0.05, plate.pos[1] - 0.02, plate_top_m + size[2] / 2])
    # a solid box's inertia about its centre
    sx, sy, sz = size
    np.testing.assert_allclose(sorted(p.inertia), sorted(0.8 / 12 * np.array([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2])), rtol=1e-6)
    # it collides with the world like the body does
    g = m.geom("payload")
    assert (g.contype[0], g.conaffinity[0]) == (plate.contype[0], plate.conaffinity[0])


def test_payload_off_the_plate_is_refused():
    with pytest.raises(VariantError, match="payload_x_m.*over the top plate"):
        load_variant("scene.xml", {"payload_kg": 0.5, "payload_x_m": 0.5})


def test_link_mass_scale_scales_the_leg_links_only(nominal):
    m = load_variant("scene.xml", {"link_mass_scale": 1.2})
    links = {int(nominal.joint(j).bodyid[0]) for j in LINK_JOINTS}
    for b in range(nominal.nbody):
        factor = 1.2 if b in links else 1.0
        assert m.body_mass[b] == pytest.approx(factor * nominal.body_mass[b]), nominal.body(b).name


def test_floor_and_tyre_friction_govern_their_contacts(nominal):
    m = load_variant("scene.xml", {"floor_friction": 0.4, "tyre_friction": 0.7})
    floor, wheel, bumper = m.geom("floor").id, m.geom("left_wheel").id, m.geom("bumper_rear").id
    assert m.geom_friction[floor, 0] == pytest.approx(0.4)
    assert m.geom_friction[wheel, 0] == pytest.approx(0.7)
    # MuJoCo takes the friction of the higher-priority geom (else the larger one): the tyre's rules its
    # contact with the floor, the floor's rules the bumpers'
    assert m.geom_priority[wheel] > m.geom_priority[floor] > m.geom_priority[bumper]
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("standing").id)
    for _ in range(50):
        mujoco.mj_step(m, d)
    mus = {frozenset(c.geom): c.friction[0] for c in d.contact}
    assert mus[frozenset((floor, wheel))] == pytest.approx(0.7)


def test_low_floor_friction_alone_reaches_the_tyres():
    m = load_variant("scene.xml", {"floor_friction": 0.4})
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("standing").id)
    for _ in range(50):
        mujoco.mj_step(m, d)
    wheel = m.geom("left_wheel").id
    assert [c.friction[0] for c in d.contact if wheel in c.geom] == pytest.approx([0.4])


def test_hip_and_wheel_joint_friction_and_damping(nominal):
    m = load_variant("scene.xml", {"hip_friction_nm": 0.2, "hip_damping_nm_s": 0.05, "wheel_friction_nm": 0.03})
    for j in HIP_JOINTS:
        dof = m.joint(j).dofadr[0]
        assert m.dof_frictionloss[dof] == pytest.approx(0.2)
        assert m.dof_damping[dof] == pytest.approx(nominal.dof_damping[dof] + 0.05)
    for j in WHEEL_JOINTS:
        assert m.dof_frictionloss[m.joint(j).dofadr[0]] == pytest.approx(0.03)
    knee = m.joint("left_knee_b").dofadr[0]
    assert m.dof_frictionloss[knee] == nominal.dof_frictionloss[knee]


def test_hip_friction_holds_a_leg_against_a_small_torque():
    """Coulomb friction is a break-away: a hip torque below it does not move the leg (robot floating
    without gravity, so only that torque acts)."""
    for friction, moves in ((0.0, True), (0.5, False)):
        m = load_variant("scene.xml", {"hip_friction_nm": friction})
        m.opt.gravity[:] = 0.0
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, m.key("standing").id)
        d.qpos[m.joint("root").qposadr[0] + 2] += 1.0  # in the air
        hip = m.joint("left_hip_a").dofadr[0]
        q0 = d.qpos[m.joint("left_hip_a").qposadr[0]]
        for _ in range(200):
            d.qfrc_applied[hip] = 0.3
            mujoco.mj_step(m, d)
        moved = abs(d.qpos[m.joint("left_hip_a").qposadr[0]] - q0) > 0.1  # rad (frictionless: ~0.85)
        assert moved == moves, friction


def test_wheel_radius_error_changes_tyre_inertia_and_standing_height(nominal):
    m = load_variant("scene.xml", {"wheel_radius_error_m": -0.002})
    r0 = nominal.geom("left_wheel").size[0]
    for side in wm.SIDES:
        assert m.geom(f"{side}_wheel").size[0] == pytest.approx(r0 - 0.002)
        assert m.geom(f"{side}_wheel_visual").size[0] == pytest.approx(nominal.geom(f"{side}_wheel_visual").size[0] - 0.002)
        b = m.body(f"{side}_wheel").id
        np.testing.assert_allclose(m.body_inertia[b], nominal.body_inertia[b] * ((r0 - 0.002) / r0) ** 2)
    # standing on the wheels: the base starts 2 mm lower; lying on the bumpers: unchanged
    assert m.key("standing").qpos[2] == pytest.approx(nominal.key("standing").qpos[2] - 0.002)
    assert m.key("lying").qpos[2] == pytest.approx(nominal.key("lying").qpos[2])


@pytest.mark.parametrize(
    ("table", "key", "value"),
    [
        ({"body_mass_scale": -1.0}, "body_mass_scale", "-1.0"),
        ({"payload_kg": "heavy"}, "payload_kg", "'heavy'"),
        ({"hip_friction_nm": True}, "hip_friction_nm", "True"),
        ({"payload_size_m": [0.1, 0.1]}, "payload_size_m", r"\[0.1, 0.1\]"),
        ({"wheel_radius_error_m": 0.5}, "wheel_radius_error_m", "0.5"),
        ({"mass_scale": 1.0}, "mass_scale", "1.0"),
    ],
)
def test_bad_robot_keys_are_named(table, key, value):
    with pytest.raises(VariantError, match=rf"RobotVariant: {key} = {value}: "):
        RobotVariant.from_dict(table)


def test_scenario_robot_table_errors_name_file_key_and_value(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(
        'description = "x"\nscene = "scene.xml"\nduration_s = 1.0\n'
        "[robot]\nfloor_friction = -0.3\n"
        '[[criterion]]\nmetric = "fell"\nop = "=="\nthreshold = false\n'
    )
    with pytest.raises(ScenarioError, match=rf"{path}: robot.floor_friction: must be a number in \[0.01, 5\] .*\(got -0.3\)"):
        load_scenario(path)


def test_scenario_plant_table(tmp_path):
    base = 'description = "x"\nscene = "scene.xml"\nduration_s = 1.0\n[[criterion]]\nmetric = "fell"\nop = "=="\nthreshold = false\n'
    good = tmp_path / "good.toml"
    good.write_text(base + "[plant]\nlatency_periods = 3\nenvelope = false\n[robot]\npayload_kg = 0.4\n")
    sc = load_scenario(good)
    assert (sc.latency_periods, sc.envelope, sc.quantise) == (3, False, True)
    assert sc.robot == RobotVariant(payload_kg=0.4)
    for extra, match in (
        ("[plant]\nlatency_ms = 3\n", r"plant.latency_ms: unknown plant key.*\(got 3\)"),
        ("[plant]\nlatency_periods = 1.5\n", r"plant.latency_periods: must be a whole number >= 0 \(got 1.5\)"),
        ("[plant]\ncontrol_hz = 300.0\n", r"plant.control_hz: the control period must be a whole multiple"),
        ("[plant]\nnoise = true\n", r"plant.noise: set both at the top level and in \[plant\]"),
    ):
        bad = tmp_path / "bad.toml"
        bad.write_text(("noise = false\n" if "noise" in extra else "") + base + extra)
        with pytest.raises(ScenarioError, match=rf"{bad}: {match}"):
            load_scenario(bad)


def test_simulation_applies_the_variant_and_the_robot_feels_it():
    """A 0.8 kg payload: the same scenario, a measurably different robot — the hips carry the extra weight
    (the controller, on its nominal model, holds the leg length by feedback)."""
    hip_nm = []
    for robot in (None, {"payload_kg": 0.8}):
        sim = Simulation(robot=robot)
        assert (sim.variant is None) == (robot is None)
        sim.set_command(enable=True)
        log = sim.run(3.0)
        assert not np.any(log["truth_body_ground_contact"])
        hip_nm.append(float(np.mean(np.abs(log["torque_cmd_nm"][-500:, :4]))))
    # weight 4.6 -> 5.4 kg: the hip torque grows with it
    assert hip_nm[1] > 1.1 * hip_nm[0], hip_nm


def test_the_log_names_the_variant_and_pictures_use_it(tmp_path):
    from wheelleg import video
    from wheelleg.sim import run_scenario

    path = tmp_path / "v.toml"
    path.write_text(
        'description = "x"\nscene = "scene.xml"\nduration_s = 0.2\n[robot]\npayload_kg = 0.4\npayload_size_m = [0.05, 0.05, 0.05]\n'
        '[[criterion]]\nmetric = "fell"\nop = "=="\nthreshold = false\n'
    )
    log = run_scenario(path).log
    saved = type(log).load(log.save(tmp_path / "run.npz"))
    model = video._model(saved, None)
    assert model.body("payload").mass[0] == pytest.approx(0.4)
    assert model.geom("payload").size[0] == pytest.approx(0.025)
