"""Shared helpers for the sim tests: a fixed-base model, scripted Python controllers, synthetic logs."""

from __future__ import annotations

import mujoco
import numpy as np

from wheelleg import model as wm
from wheelleg.sim import Log
from wheelleg.sim.plant import MOTOR_JOINTS


def fixed_base_model() -> mujoco.MjModel:
    """The robot on the flat scene with the base welded to the world at its `standing` pose (level, at rest)."""
    spec = mujoco.MjSpec.from_file(str(wm.model_path("scene.xml")))
    base = spec.body("base")
    spec.delete(base.first_joint())
    base.pos = [0.0, 0.0, 0.5]  # clear of the floor: no contacts
    for k in list(spec.keys):
        spec.delete(k)
    return spec.compile()


class ScriptedController:
    """Python controller returning `torques_at(k)` at period k and the period index as telemetry."""

    telemetry_names = ("period",)

    def __init__(self, torques_at):
        self.torques_at = torques_at
        self.k = 0
        self.frames = []

    def step(self, frame, command, dt):
        self.frames.append(frame)
        out = np.asarray(self.torques_at(self.k), dtype=float)
        tel = np.array([self.k], dtype=np.float32)
        self.k += 1
        return out, tel

    def reset(self):
        self.k = 0
        self.frames = []


def synthetic_log(t_s: np.ndarray, **arrays: np.ndarray) -> Log:
    """A Log with every truth array a metric may read (zeros unless given)."""
    n = len(t_s)
    base = {
        "time_s": t_s,
        "truth_pos_m": np.zeros((n, 3)),
        "truth_roll_rad": np.zeros(n),
        "truth_pitch_rad": np.zeros(n),
        "truth_yaw_rad": np.zeros(n),
        "truth_phi_rad": np.zeros(n),
        "truth_forward_vel_m_s": np.zeros(n),
        "truth_wheel_slip_m_s": np.zeros((n, 2)),
        "truth_normal_force_n": np.full((n, 2), 20.0),
        "truth_loop_gap_m": np.zeros((n, 2)),
        "truth_body_ground_contact": np.zeros(n),
        "truth_body_any_contact": np.zeros(n),
        "cmd_speed_m_s": np.zeros(n),
        "cmd_pitch_rad": np.zeros(n),
        "cmd_roll_rad": np.zeros(n),
    }
    base.update(arrays)
    return Log(base)


def posed_data(model: mujoco.MjModel, seed: int = 1) -> mujoco.MjData:
    """Legs at an asymmetric pose, wheels turned several revolutions, all motor joints moving."""
    data = mujoco.MjData(model)
    robot = wm.Robot(model)
    mujoco.mj_forward(model, data)
    robot.set_hips(data, "left", 0.7, 0.5)
    robot.set_hips(data, "right", 0.45, 0.8)
    rng = np.random.default_rng(seed)
    for j in MOTOR_JOINTS:
        data.qvel[robot.dof_adr(j)] = rng.uniform(-20.0, 20.0)
    data.qpos[robot.qpos_adr("left_wheel")] = 37.123
    data.qpos[robot.qpos_adr("right_wheel")] = -12.5
    mujoco.mj_forward(model, data)
    return data


def pose_sim(sim, seed: int = 1) -> None:
    """`posed_data`'s pose on a Simulation's own data (floating base): the next period reads it."""
    model, data, robot = sim.model, sim.data, sim.robot
    robot.set_hips(data, "left", 0.7, 0.5)
    robot.set_hips(data, "right", 0.45, 0.8)
    rng = np.random.default_rng(seed)
    for j in MOTOR_JOINTS:
        data.qvel[robot.dof_adr(j)] = rng.uniform(-20.0, 20.0)
    data.qpos[robot.qpos_adr("left_wheel")] = 37.123
    data.qpos[robot.qpos_adr("right_wheel")] = -12.5
    mujoco.mj_forward(model, data)


class Probe(ScriptedController):
    """A ScriptedController that also records, at each step (the sample instant, after
    mj_step1), the joint state and IMU sensors of `sim.data`: the truth its frame came from."""

    def __init__(self, torques_at=lambda k: np.zeros(6)):
        super().__init__(torques_at)
        self.sim = None
        self.qpos: list[np.ndarray] = []
        self.qvel: list[np.ndarray] = []
        self.sensordata: list[np.ndarray] = []

    def step(self, frame, command, dt):
        d = self.sim.data
        self.qpos.append(d.qpos.copy())
        self.qvel.append(d.qvel.copy())
        self.sensordata.append(d.sensordata.copy())
        return super().step(frame, command, dt)

    def joint(self, what: str, k: int) -> np.ndarray:
        """Motor joints' qpos or qvel at period k (MOTOR_JOINTS order)."""
        r = self.sim.robot
        if what == "qpos":
            return np.array([self.qpos[k][r.qpos_adr(j)] for j in MOTOR_JOINTS])
        return np.array([self.qvel[k][r.dof_adr(j)] for j in MOTOR_JOINTS])


def probed(**kwargs):
    """A Simulation around a Probe (torques_at: optional script), and the probe; on the ideal plant
    unless `plant` says otherwise (the probes check the harness's own mechanics)."""
    from wheelleg.sim import Simulation

    kwargs.setdefault("plant", "ideal")
    probe = Probe(kwargs.pop("torques_at", lambda k: np.zeros(6)))
    sim = Simulation(controller=probe, **kwargs)
    probe.sim = sim
    return sim, probe
