"""The factory calibration of a robot in the SIL: hip zeros on the mechanical stops and the IMU
mounting on a level stand and lying on a bumper, run through the emulated robot by the core's own
routines.

A real robot is calibrated once after assembly (rust/core/src/calibration.rs: the hips pushed onto
their "lying" stops; rust/core/src/imu_mounting.rs: the accelerometer averaged with the body
level) and keeps the result in its flash record (rust/core/src/config_store.rs). `calibrate` does
the same to a simulated robot: the robot variant and plant model of a scenario (the same hip
encoder offsets, backlash, stop compliance, IMU misalignment, noise, biases and bias walk), with
the chassis disabled — first lying on a flat floor (its weight folds the legs, the routine pushes
the hips onto their stops), then lifted onto a level stand (two blocks under its front and rear
bumpers, the legs hanging free: the mounting's tilt), then laid on the floor again (lying on its
wheels and rear bumper, pitched ~38° about its level y axis: the same routine's second pose gives the
board's yaw, which gravity along z cannot show), then held level on a turntable that turns it by one whole turn
(rust/core/src/gyro_scale.rs: the gyro's scale about z, which no pose at rest can show; jumpyaw #17: the
typical gyro's 0.4 % left s15's 229° turn 0.9° short); the bench (`_Bench`) holds the remote's gestures and hands the
routines what the firmware would: the hips' motor-frame readings, the IMU's samples. It never reads the
plant's true offsets: what is left (noise, the accelerometer's bias at that power-up, bias walk,
the stop's compliance under the push, backlash) is the calibration's residual.

`RobotCalibration.record` is the flash record; `Simulation(calibration=...)` loads it as the
firmware does at boot (hip zeros into the controller's motor map, the mounting into the IMU
frontend). Scenarios and campaigns calibrate each robot first (`calibration = "factory"`, the
default of the scenario format; `"none"`: the uncalibrated robot), through `factory_calibration`,
which caches a robot's result per process.

Its seed (`FACTORY_SEED` for a scenario's robot, the sample's own in a campaign) seeds the IMU noise
and biases of the calibration's power-up, independent of the runs' seeds: at its next power-up the
accelerometer's bias differs, and that difference (≈ 0.17° per axis, BMI088-class) stays.
"""

from __future__ import annotations

import functools
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import wheelleg
from wheelleg import model as wm
from wheelleg import robot_dir as rdir
from wheelleg.sim.plant import MOTOR_SIGN
from wheelleg.sim.plant_model import PlantModel
from wheelleg.sim.simulation import Simulation
from wheelleg.sim.variant import RobotVariant

#: Where a scenario's robot comes from: calibrated at the factory (default) or not at all.
CALIBRATIONS = ("factory", "none")
DEFAULT_CALIBRATION = "factory"
#: The calibration's IMU seed for a robot that is not a campaign sample (not one of the suite's 0..3).
FACTORY_SEED = 0xCA1B
#: The DT7 gestures the bench holds (rust/core calibration::start_gesture, imu_mounting::level_gesture).
HIP_GESTURE = {"switch_left": "down", "switch_right": "down", "left_x": 1.0, "left_y": -1.0, "right_x": -1.0, "right_y": -1.0}
LEVEL_GESTURE = {"switch_left": "down", "switch_right": "down", "left_x": -1.0, "left_y": -1.0, "right_x": 1.0, "right_y": -1.0}
#: The turntable's gesture (rust/core gyro_scale::turn_gesture): sticks to their upper outer corners.
TURN_GESTURE = {"switch_left": "down", "switch_right": "down", "left_x": -1.0, "left_y": 1.0, "right_x": 1.0, "right_y": 1.0}
#: The turntable: it starts turning this long after the gesture began (2 s gesture + 2 s bias average), turns
#: the robot by one whole turn in TURN_S (a smooth 1 − cos rate, peak 2·2π/TURN_S ≈ 4.2 rad/s) and stops on its
#: index; the routine ends after 1 s of rest and its second 2 s bias average, within TURN_TIMEOUT_S. A short
#: turn is a short integral of the bias walk (a 6 s one left 4e-4 of scale rms over six robots, 3 s 2.5e-4).
TURN_START_S = 4.2
TURN_S = 3.0
TURN_TIMEOUT_S = 18.0
#: Longest the bench waits for each routine, s (the hips: 2 s gesture + ≤ 3 s push; the level: 2 s + ≤ 8 s).
HIP_TIMEOUT_S = 6.0
LEVEL_TIMEOUT_S = 11.0
#: Between the stand and the second (yaw) pose: the robot lifted off the stand and laid on the floor,
#: the IMU powered on (its bias walks on), s.
HANDLING_S = 5.0
#: Blocks of the stand: half-length along x and half-width (inside the bumpers' ±0.09 m), m.
STAND_HALF_X_M = 0.025
STAND_HALF_Y_M = 0.08
#: How far the stand lifts the body above its standing height: the legs hang clear of the floor, m.
STAND_LIFT_M = 0.15


class CalibrationFailed(RuntimeError):
    """A calibration routine refused the robot (the message names the routine and the core's reason)."""


@dataclass(frozen=True)
class RobotCalibration:
    """What a factory calibration found: the flash record and its contents."""

    hip_zero_rad: tuple[float, float, float, float]  # motor frames: the reading on the "lying" stop
    imu_rotvec_rad: tuple[float, float, float]  # the IMU mounting (sensor → body rotation vector)
    gyro_scale_error: float  # the gyro's body-z scale error (gyro_scale::TurnCalibration)
    record: bytes  # config_store's record, as the firmware writes it to flash
    seed: int  # the calibration's IMU seed
    accel_std_m_s2: float  # the accelerometer's spread over the level average


class _Bench:
    """The firmware's calibration half with the chassis disabled, as a controller of the plant loop:
    one routine (`hips` or `level`) with its gesture held; every other motor limp."""

    telemetry_names: tuple[str, ...] = ()

    def __init__(self, routine: str, current_rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0), start_s: float = 0.0) -> None:
        self.routine = routine
        self.hips = wheelleg._native.HipCalibration([float(s) for s in MOTOR_SIGN[:4]], set_zero=False)
        # the samples come corrected by the mounting already stored (the sim loads it, as the firmware)
        self.level = wheelleg._native.LevelCalibration(list(current_rotvec_rad))
        self.turn = wheelleg._native.TurnCalibration()
        #: the turntable (routine "turn"): the simulation whose mocap table it turns, and the robot's pose on it
        self.table: Any = None
        self.result: list[float] | None = None
        self.start_s = start_s  # the gesture is given from this time on (before: hands on the robot)
        self._t_s = 0.0

    def reset(self) -> None:
        pass

    def step(self, frame: Any, command: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
        torques = np.zeros(6)
        fresh = [bool(f) for f in frame.fresh]
        self._t_s += dt
        if self._t_s < self.start_s:
            return torques, np.zeros(0, dtype=np.float32)
        if self.result is None and self.routine == "hips":
            angle = [float(a) for a in frame.hip_angle_rad]
            speed = [float(v) for v in frame.hip_velocity_rad_s]
            hip_t, _, done = self.hips.update(HIP_GESTURE, angle, speed, fresh[:4], True, dt)
            if hip_t is not None:
                torques[:4] = hip_t
            self.result = None if done is None else [float(z) for z in done]
        elif self.result is None and self.routine == "turn":
            self._turn_table()
            imu = fresh[6]
            gyro = [float(v) for v in frame.imu_gyro_rad_s] if imu else None
            accel = [float(v) for v in frame.imu_accel_m_s2] if imu else None
            done_scale = self.turn.update(TURN_GESTURE, gyro, accel, True, dt)
            self.result = None if done_scale is None else [float(done_scale)]
        elif self.result is None:
            imu = fresh[6]
            gyro = [float(v) for v in frame.imu_gyro_rad_s] if imu else None
            accel = [float(v) for v in frame.imu_accel_m_s2] if imu else None
            done = self.level.update(LEVEL_GESTURE, gyro, accel, True, dt)
            self.result = None if done is None else [float(r) for r in done]
        return torques, np.zeros(0, dtype=np.float32)

    def _turn_table(self) -> None:
        """The table's angle at this period: at rest, one smooth whole turn from TURN_START_S, at rest on its index."""
        data, q0 = self.table
        t = min(max(self._t_s - TURN_START_S, 0.0), TURN_S)
        angle = 2.0 * np.pi * (t / TURN_S - np.sin(2.0 * np.pi * t / TURN_S) / (2.0 * np.pi))
        turn = np.array([np.cos(angle / 2.0), 0.0, 0.0, np.sin(angle / 2.0)])
        mujoco.mju_mulQuat(data.mocap_quat[0], turn, q0)

    @property
    def _routine(self) -> Any:
        return {"hips": self.hips, "turn": self.turn}.get(self.routine, self.level)

    @property
    def failed(self) -> bool:
        return self._routine.state == "failed"

    @property
    def error(self) -> str:
        r = self._routine
        return str(r.error or r.state)


def calibrate(
    robot: RobotVariant | None = None,
    plant: PlantModel | None = None,
    *,
    seed: int = FACTORY_SEED,
    robot_dir: str | Path | rdir.RobotDir | None = None,
    control_hz: float = 500.0,
    noise: bool = True,
) -> RobotCalibration:
    """Calibrate one robot (variant `robot`, plant `plant`; None: nominal, ideal): the hips with it
    lying on a flat floor (the body's weight folds the legs onto their stops), the IMU's tilt with it
    on its level stand, the IMU's yaw with it lying on the floor again (the level routine's second
    pose, HANDLING_S after the stand); CalibrationFailed when a routine refuses it."""
    folder = rdir.active(robot_dir)
    kw: dict[str, Any] = {"control_hz": control_hz, "seed": seed, "noise": noise, "robot": robot, "plant": plant, "robot_dir": folder}
    hips = _Bench("hips")
    sim = Simulation("scene.xml", controller=hips, **kw)
    sim.reset("lying")
    _run_until(sim, hips, HIP_TIMEOUT_S)
    level = _Bench("level")
    with tempfile.TemporaryDirectory(prefix="wheelleg-stand-") as tmp:
        sim = Simulation(_stand_scene(Path(tmp), folder), controller=level, **kw)
    sim.reset("standing")
    sim.data.qpos[2] += STAND_LIFT_M  # lifted onto the stand (before the first step: the plant sees it)
    mujoco.mj_forward(sim.model, sim.data)
    _run_until(sim, level, LEVEL_TIMEOUT_S)
    assert hips.result is not None and level.result is not None
    zero = (hips.result[0], hips.result[1], hips.result[2], hips.result[3])
    tilt = (level.result[0], level.result[1], level.result[2])
    # the second pose: the firmware corrects the samples by the tilt just stored
    yaw = _Bench("level", tilt, start_s=HANDLING_S)
    sim = Simulation("scene.xml", controller=yaw, calibration=_record(zero, tilt, control_hz), **kw)
    sim.reset("lying")
    _run_until(sim, yaw, HANDLING_S + LEVEL_TIMEOUT_S)
    assert yaw.result is not None
    rotvec = (yaw.result[0], yaw.result[1], yaw.result[2])
    scale = _turntable(kw, folder, _record(zero, rotvec, control_hz))
    record = _record(zero, rotvec, control_hz, scale)
    average = level.level.average
    return RobotCalibration(zero, rotvec, scale, bytes(record), seed, float(average[3]) if average else float("nan"))


def _turntable(kw: dict[str, Any], folder: rdir.RobotDir | None, record: bytes) -> float:
    """The gyro's body-z scale error: the robot (its mounting stored) held level on the turntable, turned by one turn."""
    turn = _Bench("turn")
    with tempfile.TemporaryDirectory(prefix="wheelleg-turntable-") as tmp:
        sim = Simulation(_turntable_scene(Path(tmp), folder), controller=turn, calibration=record, **kw)
    sim.reset("standing")
    sim.data.qpos[2] += STAND_LIFT_M  # held clear of the floor, level, by the table's clamp
    sim.data.mocap_pos[0] = sim.data.qpos[:3]
    sim.data.mocap_quat[0] = sim.data.qpos[3:7]
    mujoco.mj_forward(sim.model, sim.data)
    turn.table = (sim.data, sim.data.qpos[3:7].copy())
    _run_until(sim, turn, TURN_TIMEOUT_S)
    assert turn.result is not None
    return turn.result[0]


def _record(zero: tuple[float, ...], rotvec: tuple[float, ...], control_hz: float, gyro_scale_error: float | None = None) -> bytes:
    """The flash record of hip zeros `zero`, IMU mounting `rotvec` and (if calibrated) the gyro's scale."""
    return bytes(
        wheelleg._native.encode_config_record(
            hip_zero_rad=list(zero),
            hips_calibrated=True,
            imu_rotvec_rad=list(rotvec),
            imu_calibrated=True,
            control_hz=round(control_hz),
            gyro_scale_error=gyro_scale_error,
        )
    )


def _run_until(sim: Simulation, bench: _Bench, limit_s: float, slice_s: float = 0.25) -> None:
    """Runs until the bench's routine has its result; CalibrationFailed after limit_s."""
    t = 0.0
    while bench.result is None and t < limit_s and not bench.failed:
        sim.run(slice_s)
        t += slice_s
    if bench.result is None:
        raise CalibrationFailed(f"{bench.routine} calibration: {bench.error} after {t:g} s")


@functools.lru_cache(maxsize=64)
def factory_calibration(
    robot: RobotVariant | None,
    plant: PlantModel,
    seed: int = FACTORY_SEED,
    robot_dir: str | None = None,
    control_hz: float = 500.0,
    noise: bool = True,
) -> RobotCalibration:
    """`calibrate`, once per robot (variant, plant, seed, folder, rate) in this process."""
    return calibrate(robot, plant, seed=seed, robot_dir=robot_dir, control_hz=control_hz, noise=noise)


def _stand_scene(tmp: Path, robot_folder: rdir.RobotDir | None) -> Path:
    """A scene file in `tmp`: the robot over a flat floor, two level blocks under its bumpers
    STAND_LIFT_M above the standing pose (the body rests on them level, the legs hang free)."""
    robot_xml = robot_folder.scene("wheelleg.xml") if robot_folder is not None else wm.model_path("wheelleg.xml")
    floor = robot_folder.scene("scene.xml") if robot_folder is not None else wm.model_path("scene.xml")
    model = mujoco.MjModel.from_xml_path(str(floor))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, int(model.key("standing").id))
    mujoco.mj_forward(model, data)
    blocks = []
    for name in ("bumper_front", "bumper_rear"):
        g = model.geom(name)
        x, y, z = data.geom_xpos[g.id]
        top = z - float(model.geom_size[g.id][0]) - 0.001 + STAND_LIFT_M
        blocks.append(
            f'<geom name="stand_{name}" type="box" pos="{x:.6f} {y:.6f} {top / 2:.6f}" '
            f'size="{STAND_HALF_X_M} {STAND_HALF_Y_M} {top / 2:.6f}" rgba="0.6 0.5 0.3 1"/>'
        )
    text = (
        f'<mujoco model="wheelleg calibration stand">\n  <include file="{robot_xml}"/>\n  <worldbody>\n'
        f'    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 0"/>\n    ' + "\n    ".join(blocks) + "\n  </worldbody>\n</mujoco>\n"
    )
    path = tmp / "scene_stand.xml"
    path.write_text(text)
    return path


def _turntable_scene(tmp: Path, robot_folder: rdir.RobotDir | None) -> Path:
    """A scene file in `tmp`: the robot over a flat floor, its base clamped (a stiff weld) to the turntable's
    mocap frame, which the bench turns about the vertical."""
    robot_xml = robot_folder.scene("wheelleg.xml") if robot_folder is not None else wm.model_path("wheelleg.xml")
    text = (
        f'<mujoco model="wheelleg calibration turntable">\n  <include file="{robot_xml}"/>\n  <worldbody>\n'
        '    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 0"/>\n'
        '    <body name="turntable" mocap="true"/>\n  </worldbody>\n'
        '  <equality>\n    <weld body1="turntable" body2="base" relpose="0 0 0 1 0 0 0" solref="0.05 1"/>\n  </equality>\n</mujoco>\n'
    )
    path = tmp / "scene_turntable.xml"
    path.write_text(text)
    return path
