"""The wheelleg MJCF model: where it lives, how to load it, and named access to it.

Everything that indexes MuJoCo arrays goes through `Robot`, so no module needs
to know the joint order. Frames, signs and names: docs/conventions.md.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from wheelleg.robot_params import ParamError, load_params

#: The robot's MJCF file in a models folder (the package's, or a robot folder: wheelleg.robot_dir).
ROBOT_MODEL = "wheelleg.xml"
SIDES = ("left", "right")
#: Hip joints and the wheel joint of each side: the six motor joints.
MOTOR_JOINTS = tuple(f"{s}_{j}" for s in SIDES for j in ("hip_a", "hip_e", "wheel"))
#: Passive knee joints (closed by the loop constraint).
KNEE_JOINTS = tuple(f"{s}_{j}" for s in SIDES for j in ("knee_b", "knee_d"))
#: Actuators carry the names of the joints they drive (N·m at the joint).
ACTUATORS = MOTOR_JOINTS
#: Scene files shipped in the models folder.
SCENES = (
    "scene.xml",
    "scene_step.xml",
    "scene_platform_010.xml",
    "scene_platform_015.xml",
    "scene_platform_030.xml",
    "scene_platform_050.xml",
    "scene_platform_100.xml",
    "scene_slope.xml",
    "scene_bumps.xml",
    "scene_wall.xml",
)


def models_dir() -> Path:
    """Folder holding wheelleg.xml: the package's `models/` first, else the repo's top-level one."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "models", here.parents[1] / "models"):
        if (candidate / ROBOT_MODEL).is_file():
            return candidate
    raise FileNotFoundError(f"wheelleg models not found: looked for wheelleg.xml in {here / 'models'} and {here.parents[1] / 'models'}")


def model_path(name: str | Path = "scene.xml") -> Path:
    """Path of a model file: a bare name is looked up in `models_dir()`, a path is taken as is.

    Raises FileNotFoundError naming the path when it does not exist.
    """
    p = Path(name)
    if not p.is_absolute() and p.parent == Path("."):
        p = models_dir() / p
    if not p.is_file():
        raise FileNotFoundError(f"wheelleg model file does not exist: {p}")
    return p


def load(name: str | Path = "scene.xml") -> mujoco.MjModel:
    """Compile a model: a shipped scene by name (default: the robot on a flat floor) or a user path."""
    return mujoco.MjModel.from_xml_path(str(model_path(name)))


@lru_cache(maxsize=1)
def params() -> dict:
    """The parameter table the MJCF was generated from (models/params.toml), SI units, validated
    (a bad value raises wheelleg.robot_params.ParamError naming the file and the key)."""
    return load_params(models_dir() / "params.toml")


try:
    #: Hip encoder zero: thigh angle below the AE line at the mechanical stop, rad (params.toml).
    HIP_STOP_RAD: float = float(params()["geometry"]["thigh_stop_rad"])
except ParamError as e:
    # the installed parameter file is bad: one line (exit 2, bad input), not a traceback from deep inside an import
    print(f"wheelleg: error: {e} (the installed robot parameter file; fix it and reinstall)", file=sys.stderr)
    raise SystemExit(2) from None


@dataclass(frozen=True)
class BasePose:
    """Base body pose in the world: position (m), quaternion (w, x, y, z), linear (m/s) and angular (rad/s, body frame) velocity."""

    pos_m: np.ndarray
    quat: np.ndarray
    lin_vel_m_s: np.ndarray
    ang_vel_rad_s: np.ndarray


class Robot:
    """Named accessors for one compiled wheelleg model (ids resolved once)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        # the free joint `root` is absent when a test fixes the base to the world
        names = MOTOR_JOINTS + KNEE_JOINTS + (("root",) if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root") >= 0 else ())
        self._qadr = {n: int(model.joint(n).qposadr[0]) for n in names}
        self._dadr = {n: int(model.joint(n).dofadr[0]) for n in names}
        self._act = {n: int(model.actuator(n).id) for n in ACTUATORS}
        self._sensor = {model.sensor(i).name: (int(model.sensor_adr[i]), int(model.sensor_dim[i])) for i in range(model.nsensor)}
        self._wheel_geom = {s: int(model.geom(f"{s}_wheel").id) for s in SIDES}
        self._site = {n: int(model.site(n).id) for n in ("imu",) + tuple(f"{s}_{k}" for s in SIDES for k in ("a", "e", "c_b", "c_d"))}
        self._base = int(model.body("base").id)

    # -- joints, actuators, sensors -------------------------------------------------
    def qpos_adr(self, joint: str) -> int:
        """Index of a joint's (first) position coordinate in qpos."""
        return self._qadr[joint]

    def dof_adr(self, joint: str) -> int:
        """Index of a joint's (first) degree of freedom in qvel/qfrc."""
        return self._dadr[joint]

    def actuator_id(self, name: str) -> int:
        return self._act[name]

    def joint_pos_rad(self, data: mujoco.MjData, joint: str) -> float:
        return float(data.qpos[self._qadr[joint]])

    def joint_vel_rad_s(self, data: mujoco.MjData, joint: str) -> float:
        return float(data.qvel[self._dadr[joint]])

    def set_ctrl(self, data: mujoco.MjData, actuator: str, torque_nm: float) -> None:
        data.ctrl[self._act[actuator]] = torque_nm

    def sensor(self, data: mujoco.MjData, name: str) -> np.ndarray:
        """Sensor reading by name (imu_quat, imu_gyro rad/s, imu_acc m/s², {joint}_pos rad, {joint}_vel rad/s)."""
        adr, dim = self._sensor[name]
        return data.sensordata[adr : adr + dim].copy()

    def site_id(self, name: str) -> int:
        return self._site[name]

    # -- keyframes and poses --------------------------------------------------------
    def reset(self, data: mujoco.MjData, key: str = "standing") -> None:
        """Reset to a keyframe (`standing`, `lying`, or a scene's own key) and run forward."""
        mujoco.mj_resetDataKeyframe(self.model, data, int(self.model.key(key).id))
        mujoco.mj_forward(self.model, data)

    def set_hips(self, data: mujoco.MjData, side: str, q_hip_a_rad: float, q_hip_e_rad: float, steps: int = 20) -> None:
        """Move one leg's hips to the given qpos and close its loop by solving the knees (Newton on the axle sites).

        Walks there in `steps` increments so Newton stays on the assembled branch.
        Raises ValueError if the loop cannot be closed to 1e-9 m.
        """
        m = self.model
        ia, ie = self._qadr[f"{side}_hip_a"], self._qadr[f"{side}_hip_e"]
        kb, kd = self._qadr[f"{side}_knee_b"], self._qadr[f"{side}_knee_d"]
        db, dd = self._dadr[f"{side}_knee_b"], self._dadr[f"{side}_knee_d"]
        sb, sd = self._site[f"{side}_c_b"], self._site[f"{side}_c_d"]
        qa0, qe0 = data.qpos[ia], data.qpos[ie]
        jb, jd = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        for k in range(1, steps + 1):
            t = k / steps
            data.qpos[ia] = qa0 + t * (q_hip_a_rad - qa0)
            data.qpos[ie] = qe0 + t * (q_hip_e_rad - qe0)
            for _ in range(30):
                mujoco.mj_kinematics(m, data)
                mujoco.mj_comPos(m, data)
                r = data.site_xpos[sd] - data.site_xpos[sb]
                if np.linalg.norm(r) < 1e-12:
                    break
                mujoco.mj_jacSite(m, data, jb, None, sb)
                mujoco.mj_jacSite(m, data, jd, None, sd)
                jac = (jd - jb)[:, [db, dd]]
                dq = np.linalg.lstsq(jac, -r, rcond=None)[0]
                data.qpos[kb] += dq[0]
                data.qpos[kd] += dq[1]
        mujoco.mj_forward(m, data)
        if self.loop_gap_m(data, side) > 1e-9:
            raise ValueError(f"cannot close the {side} loop at hips ({q_hip_a_rad}, {q_hip_e_rad}) rad")

    # -- truth for tests and the harness (never for the controller) ----------------------
    def hip_angles_rad(self, data: mujoco.MjData, side: str) -> tuple[float, float]:
        """Seed angles (φ1, φ4) of one leg from its hip joints (docs/conventions.md)."""
        qa = data.qpos[self._qadr[f"{side}_hip_a"]]
        qe = data.qpos[self._qadr[f"{side}_hip_e"]]
        return float(np.pi - (HIP_STOP_RAD + qa)), float(HIP_STOP_RAD + qe)

    def axle_in_leg_frame_m(self, data: mujoco.MjData, side: str) -> np.ndarray:
        """Wheel axle C relative to hip A in the leg plane (x forward, y down), m, from MuJoCo's kinematics."""
        rot = data.xmat[self._base].reshape(3, 3)
        rel = rot.T @ (data.site_xpos[self._site[f"{side}_c_b"]] - data.site_xpos[self._site[f"{side}_a"]])
        return np.array([rel[0], -rel[2]])

    def loop_gap_m(self, data: mujoco.MjData, side: str) -> float:
        """Distance between the two ends of a leg's closed chain at the axle, m (0 when the loop is closed)."""
        return float(np.linalg.norm(data.site_xpos[self._site[f"{side}_c_b"]] - data.site_xpos[self._site[f"{side}_c_d"]]))

    def wheel_normal_force_n(self, data: mujoco.MjData, side: str) -> float:
        """Sum of the contact normal forces on one wheel, N (valid after mj_step/mj_forward)."""
        g = self._wheel_geom[side]
        f6 = np.zeros(6)
        total = 0.0
        for i in range(data.ncon):
            c = data.contact[i]
            if c.geom1 == g or c.geom2 == g:
                mujoco.mj_contactForce(self.model, data, i, f6)
                total += f6[0]
        return total

    def base_pose(self, data: mujoco.MjData) -> BasePose:
        """Pose and velocity of the free-floating base (truth)."""
        a, d = self._qadr["root"], self._dadr["root"]
        return BasePose(
            pos_m=data.qpos[a : a + 3].copy(),
            quat=data.qpos[a + 3 : a + 7].copy(),
            lin_vel_m_s=data.qvel[d : d + 3].copy(),
            ang_vel_rad_s=data.qvel[d + 3 : d + 6].copy(),
        )

    def base_pitch_rad(self, data: mujoco.MjData) -> float:
        """Seed body pitch φ, rad, positive nose up (φ = −rotation about +y_body)."""
        rot = data.xmat[self._base].reshape(3, 3)
        # body x axis in the world: nose up means its z component is positive
        return float(np.arcsin(np.clip(rot[2, 0], -1.0, 1.0)))
