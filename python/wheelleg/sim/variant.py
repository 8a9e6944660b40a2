"""Robot variants: the robot as built, not as drawn — applied to the compiled model at load.

A `RobotVariant` is a robot the controller was not designed for: the controller keeps
its nominal parameters, the physics gets these. `load_variant(scene, variant)` reads the
scene into a `mujoco.MjSpec`, edits it (masses, inertias, the payload body, the wheel
geometry and the start poses stay consistent because MuJoCo's compiler derives them),
compiles it, then sets the contact and joint parameters on the compiled `MjModel`
(friction, priority, frictionloss, damping) — all before the first step. No XML is copied.

Keys (a scenario's ``[robot]`` table, `Simulation(robot=...)`, a campaign's distributions;
base frame: x forward, z up, origin at the hip-line midpoint):

=====================  =========  ==================================================================
key                    default    meaning
=====================  =========  ==================================================================
body_mass_scale        1.0        base body's mass and inertia × (its mass distribution unchanged)
com_x_m, com_y_m,      0.0        shift of the base body's centre of mass, m
com_z_m
payload_kg             0.0        a box fixed on the top plate (its own body, collides with the world)
payload_x_m,           0.0        payload centre over the plate, from the plate centre, m (must lie
payload_y_m                       over the plate)
payload_height_m       0.0        gap between the plate top and the payload's bottom face, m
payload_size_m         [0.10,     payload box edges (x, y, z), m
                       0.08,
                       0.05]
link_mass_scale        1.0        leg links' mass and inertia × (thighs, shanks, wheel-motor housing)
floor_friction         the scene  sliding μ of every contact with the world (floor, platforms, slope,
                                  bumps): the world's geoms get contact priority
tyre_friction          floor      sliding μ of the tyres' contacts (priority above the world's)
hip_friction_nm        0.0        Coulomb friction of each hip joint (dof_frictionloss), N·m
hip_damping_nm_s       0.0        viscous damping of each hip joint added to the model's, N·m·s/rad
wheel_friction_nm      0.0        wheel bearing Coulomb friction (dof_frictionloss), N·m
wheel_radius_error_m   0.0        tyre radius − nominal (both wheels), m; the wheel's inertia scales
                                  with r², start poses that stand on the wheels are raised by it
imu_offset_m           [0, 0, 0]  the IMU's position off the hip-line midpoint (base frame), m: the
                                  model's `imu` site moves, so the accelerometer carries the lever
                                  arm's tangential (α × r) and centripetal (ω × (ω × r)) terms
=====================  =========  ==================================================================
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from wheelleg import model as wm
from wheelleg.robot_params import NO_VALUE, ParamError, Spec
from wheelleg.robot_params import check_value as check_key

#: Bodies whose mass link_mass_scale scales: the bodies of the hip and knee joints (thighs and
#: shanks; the wheel-motor housing rides on the rear shank).
LINK_JOINTS = tuple(f"{s}_{j}" for s in wm.SIDES for j in ("hip_a", "hip_e", "knee_b", "knee_d"))
HIP_JOINTS = tuple(f"{s}_{j}" for s in wm.SIDES for j in ("hip_a", "hip_e"))
WHEEL_JOINTS = tuple(f"{s}_wheel" for s in wm.SIDES)
#: The geom whose top face is the top plate (the payload sits on it).
PLATE_GEOM = "body"
PAYLOAD_BODY = "payload"
#: The site of the IMU's sensors (imu_quat, imu_gyro, imu_acc).
IMU_SITE = "imu"


#: What a RobotVariant's errors name as their source when no file holds the keys (a scenario's or
#: a campaign's loader names its file instead).
SOURCE = "RobotVariant"


class VariantError(ParamError):
    """A bad variant key or value; `key`, `value` and `msg` (what is valid) name them."""

    def __init__(self, key: str, msg: str, value: Any = None, path: str = SOURCE):
        super().__init__(path, key, NO_VALUE if value is None else value, msg)
        self.value, self.msg = value, msg


def _range(lo: float, hi: float, doc: str, optional: bool = False) -> Spec:
    return Spec(lo=lo, hi=hi, doc=doc, optional=optional)


#: Scalar keys: the sane range of each (a variant outside it is a typo, not a robot).
SCALAR_KEYS: dict[str, Spec] = {
    "body_mass_scale": _range(0.1, 10.0, "base body mass and inertia ×"),
    "com_x_m": _range(-0.1, 0.1, "base CoM shift x, m"),
    "com_y_m": _range(-0.1, 0.1, "base CoM shift y, m"),
    "com_z_m": _range(-0.1, 0.1, "base CoM shift z, m"),
    "payload_kg": _range(0.0, 20.0, "payload mass, kg"),
    "payload_x_m": _range(-1.0, 1.0, "payload centre x over the plate, m"),
    "payload_y_m": _range(-1.0, 1.0, "payload centre y over the plate, m"),
    "payload_height_m": _range(0.0, 1.0, "gap plate top → payload bottom, m"),
    "link_mass_scale": _range(0.1, 10.0, "leg link mass and inertia ×"),
    "floor_friction": _range(0.01, 5.0, "sliding μ of contacts with the world", optional=True),
    "tyre_friction": _range(0.01, 5.0, "sliding μ of the tyres' contacts", optional=True),
    "hip_friction_nm": _range(0.0, 12.0, "hip Coulomb friction, N·m"),
    "hip_damping_nm_s": _range(0.0, 10.0, "hip viscous damping, N·m·s/rad"),
    "wheel_friction_nm": _range(0.0, 6.0, "wheel bearing Coulomb friction, N·m"),
    "wheel_radius_error_m": _range(-0.01, 0.01, "tyre radius error, m"),
}
#: 3-vector keys: each component's sane range and the meaning.
VECTOR_KEYS: dict[str, Spec] = {
    "payload_size_m": Spec("floats", 1e-3, 1.0, length=3, doc="box edges x, y, z, m"),
    "imu_offset_m": Spec("floats", -0.2, 0.2, length=3, doc="IMU position off the hip-line midpoint x, y, z, m"),
}


@dataclass(frozen=True)
class RobotVariant:
    """One robot as built (keys: module docstring). Validated on construction (VariantError)."""

    body_mass_scale: float = 1.0
    com_x_m: float = 0.0
    com_y_m: float = 0.0
    com_z_m: float = 0.0
    payload_kg: float = 0.0
    payload_x_m: float = 0.0
    payload_y_m: float = 0.0
    payload_height_m: float = 0.0
    payload_size_m: tuple[float, float, float] = (0.10, 0.08, 0.05)
    link_mass_scale: float = 1.0
    floor_friction: float | None = None
    tyre_friction: float | None = None
    hip_friction_nm: float = 0.0
    hip_damping_nm_s: float = 0.0
    wheel_friction_nm: float = 0.0
    wheel_radius_error_m: float = 0.0
    imu_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for key in (*SCALAR_KEYS, *VECTOR_KEYS):
            object.__setattr__(self, key, check_value(key, getattr(self, key)))

    @classmethod
    def from_dict(cls, table: dict[str, Any]) -> RobotVariant:
        """From a ``[robot]`` table: every key checked (VariantError names the key and the value)."""
        for k, v in table.items():
            if k not in SCALAR_KEYS and k not in VECTOR_KEYS:
                raise VariantError(k, f"unknown robot key; allowed: {', '.join(sorted([*SCALAR_KEYS, *VECTOR_KEYS]))}", v)
        return cls(**table)

    def to_dict(self) -> dict[str, Any]:
        """The keys that differ from the nominal robot."""
        nominal = RobotVariant()
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if getattr(self, f.name) != getattr(nominal, f.name)}

    @property
    def nominal(self) -> bool:
        return self == RobotVariant()


def check_value(key: str, value: Any, path: str = SOURCE) -> Any:
    """A robot key's value, checked (floats as float, payload_size_m as a 3-tuple); VariantError
    (a ParamError: source, key, value and the valid range) if bad."""
    spec = SCALAR_KEYS.get(key) or VECTOR_KEYS.get(key)
    if spec is None:
        raise VariantError(key, f"unknown robot key; allowed: {', '.join(sorted([*SCALAR_KEYS, *VECTOR_KEYS]))}", value, path)
    try:
        return check_key(path, key, value, spec)
    except ParamError as e:
        raise VariantError(e.key, e.valid, e.value, path) from None


def as_variant(robot: RobotVariant | dict[str, Any] | None) -> RobotVariant | None:
    if robot is None or isinstance(robot, RobotVariant):
        return robot
    if isinstance(robot, dict):
        return RobotVariant.from_dict(robot)
    raise TypeError(f"robot must be a RobotVariant or a dict of its keys, got {type(robot).__name__}")


# -- applying it ------------------------------------------------------------------------------------
def load_variant(scene: str | Path, robot: RobotVariant | dict[str, Any] | None = None) -> mujoco.MjModel:
    """Compile `scene` (a shipped name or a path) as the robot `robot` (None or nominal: wm.load)."""
    variant = as_variant(robot)
    if variant is None or variant.nominal:
        return wm.load(scene)
    spec = mujoco.MjSpec.from_file(str(wm.model_path(scene)))
    _edit_masses(spec, variant)
    if variant.payload_kg > 0.0:
        _add_payload(spec, variant)
    if variant.wheel_radius_error_m != 0.0:
        _edit_wheels(spec, variant.wheel_radius_error_m)
    if any(variant.imu_offset_m):
        site = spec.site(IMU_SITE)
        site.pos = np.asarray(site.pos) + np.asarray(variant.imu_offset_m)
    model = spec.compile()
    _edit_contacts(model, variant)
    _edit_joints(model, variant)
    return model


def _edit_masses(spec: mujoco.MjSpec, v: RobotVariant) -> None:
    base = spec.body("base")
    base.mass = base.mass * v.body_mass_scale
    base.inertia = np.asarray(base.inertia) * v.body_mass_scale
    base.ipos = np.asarray(base.ipos) + np.array([v.com_x_m, v.com_y_m, v.com_z_m])
    if v.link_mass_scale != 1.0:
        for j in LINK_JOINTS:
            for g in spec.joint(j).parent.geoms:
                g.mass = g.mass * v.link_mass_scale


def _add_payload(spec: mujoco.MjSpec, v: RobotVariant) -> None:
    plate = spec.geom(PLATE_GEOM)
    half = np.asarray(plate.size)
    centre = np.asarray(plate.pos)
    for key, value, limit in (("payload_x_m", v.payload_x_m, half[0]), ("payload_y_m", v.payload_y_m, half[1])):
        if abs(value) > limit:
            raise VariantError(key, f"the payload's centre must lie over the top plate (|{key}| <= {limit:g} m)", value)
    sx, sy, sz = v.payload_size_m
    top = centre[2] + half[2]
    body = spec.body("base").add_body(
        name=PAYLOAD_BODY, pos=[centre[0] + v.payload_x_m, centre[1] + v.payload_y_m, top + v.payload_height_m + sz / 2]
    )
    # a body of its own without a joint: welded to the base; MuJoCo derives its inertia from the box
    body.add_geom(
        name=PAYLOAD_BODY, type=mujoco.mjtGeom.mjGEOM_BOX, size=[sx / 2, sy / 2, sz / 2], mass=v.payload_kg,
        contype=plate.contype, conaffinity=plate.conaffinity, friction=plate.friction, rgba=[0.85, 0.55, 0.1, 1.0],
    )  # fmt: skip


def _edit_wheels(spec: mujoco.MjSpec, dr_m: float) -> None:
    """Tyre radius + dr_m: collision and visual geoms, the wheel's inertia (∝ r²), and the start poses
    that stand on the wheels (raised by dr_m so they neither sink nor drop)."""
    standing_keys = _keys_on_wheels(spec)
    for side in wm.SIDES:
        wheel = spec.body(f"{side}_wheel")
        r0 = spec.geom(f"{side}_wheel").size[0]
        for g in wheel.geoms:
            size = np.asarray(g.size)
            size[0] += dr_m
            g.size = size
        wheel.inertia = np.asarray(wheel.inertia) * ((r0 + dr_m) / r0) ** 2
    for k in spec.keys:
        if k.name in standing_keys:
            q = np.asarray(k.qpos)
            q[2] += dr_m  # the free joint `root` comes first in qpos
            k.qpos = q


def _keys_on_wheels(spec: mujoco.MjSpec) -> set[str]:
    """Keyframes whose nearest robot geom to the world is a wheel."""
    m = spec.compile()
    d = mujoco.MjData(m)
    robot_root = m.body_rootid[m.body("base").id]
    robot = [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == robot_root and m.geom_contype[g] | m.geom_conaffinity[g]]
    world = [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == 0]
    wheels = {m.geom(f"{s}_wheel").id for s in wm.SIDES}
    fromto = np.zeros(6)
    out = set()
    for k in range(m.nkey):
        mujoco.mj_resetDataKeyframe(m, d, k)
        mujoco.mj_forward(m, d)
        nearest = min(robot, key=lambda g: min(mujoco.mj_geomDistance(m, d, g, w, 0.5, fromto) for w in world))
        if nearest in wheels:
            out.add(m.key(k).name)
    return out


def _edit_contacts(model: mujoco.MjModel, v: RobotVariant) -> None:
    world = model.body_rootid[model.geom_bodyid] == 0
    if v.floor_friction is not None:
        model.geom_friction[world, 0] = v.floor_friction
        model.geom_priority[world] = int(model.geom_priority.max()) + 1
    if v.tyre_friction is not None:
        for side in wm.SIDES:
            g = model.geom(f"{side}_wheel").id
            model.geom_friction[g, 0] = v.tyre_friction
            model.geom_priority[g] = int(model.geom_priority[world].max()) + 1


def _edit_joints(model: mujoco.MjModel, v: RobotVariant) -> None:
    for j in HIP_JOINTS:
        dof = model.joint(j).dofadr[0]
        model.dof_frictionloss[dof] = v.hip_friction_nm
        model.dof_damping[dof] += v.hip_damping_nm_s
    for j in WHEEL_JOINTS:
        model.dof_frictionloss[model.joint(j).dofadr[0]] = v.wheel_friction_nm
