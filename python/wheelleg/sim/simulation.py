"""The closed loop: MuJoCo physics, the plant, and the controller, stepped at the control rate."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol, cast

import mujoco
import numpy as np

import wheelleg
from wheelleg import model as wm
from wheelleg import motors
from wheelleg import robot_dir as rdir
from wheelleg.sim.log import COMMAND_PREFIX, TELEMETRY_PREFIX, Log, LogStream
from wheelleg.sim.plant import ATTITUDE_SOURCES, BUS_MODES, CAN_BUSES, IMU_DEVICE, MOTOR_JOINTS, N_MOTORS, ImuNoise, RandomStreams
from wheelleg.sim.plant_model import PlantModel, as_plant_model
from wheelleg.sim.variant import RobotVariant, as_variant, load_variant

#: Operator command fields and their defaults (the brief's `wheelleg.Command`), SI units.
COMMAND_FIELDS: dict[str, bool | float] = {
    "enable": False,
    "jump": False,
    "speed_m_s": 0.0,
    "yaw_rate_rad_s": 0.0,
    "leg_length_m": wm.params()["keyframe"]["standing_l0_m"],  # the standing pose (params.toml), as the core's Command
    "pitch_rad": 0.0,
    "roll_rad": 0.0,
    "turn_compensation": True,
}
BOOL_FIELDS = frozenset(k for k, v in COMMAND_FIELDS.items() if isinstance(v, bool))
FLOAT_FIELDS = frozenset(COMMAND_FIELDS) - BOOL_FIELDS
DEFAULT_CONTROL_HZ = 500.0
#: Where the controller's Command comes from: `set_command` ("command"), or a DT7 remote
#: whose DBUS frames go through wheelleg.RemoteMapper ("remote", `set_remote`).
COMMAND_SOURCES = ("command", "remote")
#: The DR16 receiver sends one DBUS frame every 14 ms (emulated in rust/sil/src/remote.rs).
DBUS_PERIOD_S: float = wheelleg._native.DBUS_PERIOD_S
#: The firmware's device monitor times the receiver out after 50 ms without a frame
#: (rust/core/src/devices MonitorConfig::DEFAULT); the mapper then gets `None`.
REMOTE_TIMEOUT_S: float = wheelleg._native.REMOTE_TIMEOUT_S
#: Remote fields `set_remote` takes: sticks in [-1, 1], switches "up"/"middle"/"down", keys.
REMOTE_STICKS = ("right_x", "right_y", "left_x", "left_y")
REMOTE_SWITCHES = ("switch_left", "switch_right")
SWITCH_POSITIONS = ("up", "middle", "down")
#: Keyboard bits of the DBUS key field (wheelleg.encode_dbus).
REMOTE_KEYS = ("W", "S", "A", "D", "Shift", "Ctrl", "Q", "E", "R", "F", "G", "Z", "X", "C", "V", "B")
#: RemoteMapper.link → the code in the Log's ``remote_link`` array.
REMOTE_LINK_CODES = {"online": 0.0, "holding": 1.0, "released": 2.0}
#: Bits of the Log's ``fault_injected`` array: what the harness broke this period.
FAULT_BITS = {
    **{name: 1 << i for i, name in enumerate(MOTOR_JOINTS)},
    "imu_freeze": 1 << 6,
    "remote_drop": 1 << 7,
    "imu_stuck": 1 << 8,
    "can_loss": 1 << 9,
}
if tuple(COMMAND_FIELDS) != tuple(wheelleg._native.COMMAND_FIELDS):
    raise ImportError(f"COMMAND_FIELDS {tuple(COMMAND_FIELDS)} differ from the plant's {wheelleg._native.COMMAND_FIELDS}")


class Controller(Protocol):
    """What the harness needs from a controller (wheelleg.Controller satisfies it)."""

    def step(self, frame: Any, command: Any, dt: float) -> tuple[np.ndarray, np.ndarray]: ...

    def reset(self) -> None: ...

    # Optional: `attitude_aid_m_s2() -> (3,)` m/s², the body acceleration the controller knows
    # (level heading frame: forward, left, up), which the plant feeds to the next IMU sample's
    # attitude filter as the firmware does; without it the filter runs unaided.


class PySensorFrame:
    """Python stand-in for `wheelleg.SensorFrame` (same keyword fields), for Python controllers."""

    __slots__ = (
        "hip_angle_rad", "hip_velocity_rad_s", "hip_torque_nm",
        "wheel_angle_rad", "wheel_velocity_rad_s", "wheel_torque_nm",
        "imu_quat_wxyz", "imu_gyro_rad_s", "imu_accel_m_s2", "fresh",
    )  # fmt: skip

    def __init__(self, **fields: Sequence[float]):
        for k in self.__slots__:
            setattr(self, k, fields[k])


class PyCommand:
    """Python stand-in for `wheelleg.Command`: the COMMAND_FIELDS as attributes."""

    def __init__(self, **fields: bool | float):
        for k, v in COMMAND_FIELDS.items():
            setattr(self, k, fields.get(k, v))

    def __repr__(self) -> str:
        return "PyCommand(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in COMMAND_FIELDS) + ")"


class ZeroController:
    """The controller switched off: zero torque on every motor, no telemetry (falls; scenario 10 semantics)."""

    telemetry_names: tuple[str, ...] = ()

    def __init__(self) -> None:
        self.steps = 0

    def step(self, frame: Any, command: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
        self.steps += 1
        return np.zeros(N_MOTORS), np.zeros(0, dtype=np.float32)

    def reset(self) -> None:
        self.steps = 0


def _accepted_fields(command_type: type) -> frozenset[str]:
    probe = command_type()
    return frozenset(k for k in COMMAND_FIELDS if hasattr(probe, k))


class Simulation:
    """The robot in a scene, closed around a controller that only sees what the plant reports.

    The emulated robot and the loop are Rust (`wheelleg._native.Plant`, crate rust/sil):
    one control period = `substeps` physics steps; per period `mj_step1` (state at t_k) →
    plant readings → controller.step → plant command (after `latency` periods) →
    `mj_step2`, then the remaining substeps with `mj_step`; the motor envelope is applied
    before every physics step. The model is compiled here (`self.model`, `self.data`:
    edits of the MjModel before the first step are seen by the plant).

    scene: a shipped scene name (models/) or a path. control_hz: control rate,
    Hz; the period must be a whole number of physics timesteps. seed: seeds the
    IMU noise and biases and the CAN loss. noise: True (ImuNoise defaults), False, or an ImuNoise.
    latency: None (the plant model's `latency_s`, else one period), True (one period), False,
    or a number of periods of command delay; whole periods replace a preset's latency_s (as a
    scenario's latency_periods does), a latency_s in a `plant` dict with them is an error, and
    a PlantModel's latency_s replaces them.
    controller: any object with step(frame, command, dt) → (torques (6,), telemetry)
    and reset(), called per period from the loop; default wheelleg.Controller() (runs
    inside the loop, no Python per period). Its telemetry names come from its
    `telemetry_names` attribute, else wheelleg.TELEMETRY_NAMES. bus: "ideal" (readings and
    commands quantised to the bus fields) or "codec" (every command and feedback through the
    core's CAN codecs as bytes). command_source: "command" (`set_command`) or "remote": a DT7
    state (`set_remote`) is encoded as a DBUS frame every 14 ms and the latest frame is fed to
    the core's RemoteMapper every control period, `None` once no frame came for 50 ms (the
    firmware's monitor). attitude: "ahrs" (the core's AHRS on the noisy IMU, as on the robot)
    or "imu" (an attitude sensor).

    Faults: `set_motor_offline`, `set_imu_fault`, `set_can_loss`, `set_remote_online`.
    Besides the arrays documented in wheelleg.sim.log, the Log has ``sensor_fresh``
    (n, 7): the freshness flags the controller got (6 motors, IMU) as 0/1;
    ``fault_injected`` (n,): FAULT_BITS of the faults in force; ``remote_link`` (n,):
    REMOTE_LINK_CODES of the mapper after its update (NaN without a remote).

    robot: a RobotVariant (or a dict of its keys, wheelleg.sim.variant) applied to the
    model at load; the controller keeps its nominal parameters. None: the nominal robot.

    robot_dir: a robot folder built by `wheelleg robot build` (wheelleg.robot_dir): a bare
    scene name is its scene, its motors' envelopes and standing leg length apply, and the
    default controller is wheelleg.Controller(robot=robot_dir). None: $WHEELLEG_ROBOT
    (`--robot DIR`), else the reference robot of the package.

    plant: a PlantModel (or a dict of its keys, or a preset's name: "ideal", "typical";
    wheelleg.sim.plant_model): the actuator, sensor and timing imperfections — current
    loops, motor strength, torque reading error, latency as a time (its `latency_s` replaces
    `latency`), encoder zero offsets, IMU misalignment, scale errors and bias random walk,
    battery sag, winding temperature, backlash, jitter, CAN serialisation. A dict may name
    its starting preset (`{"preset": "ideal", "hip_backlash_rad": 0.01}`; default "typical"),
    as a scenario's [plant] table does. None: the typical real parts, as every scenario;
    plant="ideal" for the plant without imperfections (comparisons, ideal physics).

    calibration: the robot's flash record (bytes, or a `wheelleg.sim.calibration.RobotCalibration`
    made by its factory calibration), loaded as the firmware does at boot: the hip zero offsets
    into the controller's motor map (`apply_config_record`, for a controller that has it), the IMU
    mounting into the plant's IMU frontend. None: an uncalibrated robot.
    """

    def __init__(
        self,
        scene: str | Path = "scene.xml",
        *,
        control_hz: float = DEFAULT_CONTROL_HZ,
        seed: int = 0,
        noise: bool | ImuNoise = True,
        latency: bool | int | None = None,
        controller: Controller | None = None,
        quantise: bool = True,
        envelope: bool = True,
        bus: str = "ideal",
        command_source: str = "command",
        attitude: str = "ahrs",
        robot: RobotVariant | dict[str, Any] | None = None,
        plant: PlantModel | dict[str, Any] | str | None = None,
        robot_dir: str | Path | rdir.RobotDir | None = None,
        calibration: Any = None,
    ) -> None:
        if bus not in BUS_MODES:
            raise ValueError(f"bus must be one of {', '.join(BUS_MODES)}, got {bus!r}")
        if command_source not in COMMAND_SOURCES:
            raise ValueError(f"command_source must be one of {', '.join(COMMAND_SOURCES)}, got {command_source!r}")
        if attitude not in ATTITUDE_SOURCES:
            raise ValueError(f"attitude must be one of {', '.join(ATTITUDE_SOURCES)}, got {attitude!r}")
        self.robot_dir = rdir.active(robot_dir)
        if self.robot_dir is not None:
            scene = self.robot_dir.scene(scene)
        #: the command in force after reset: COMMAND_FIELDS, with the robot folder's standing leg
        self.command_defaults = dict(COMMAND_FIELDS)
        if self.robot_dir is not None:
            self.command_defaults["leg_length_m"] = self.robot_dir.standing_l0_m
        self.scene = str(scene)
        self.variant = as_variant(robot)
        self.plant_model = as_plant_model(plant, whole_periods=latency is not None)
        self.model = load_variant(scene, self.variant)
        self.data = mujoco.MjData(self.model)
        self.robot = wm.Robot(self.model)
        timestep_s = float(self.model.opt.timestep)
        if not control_hz > 0.0:
            raise ValueError(f"control_hz must be positive, got {control_hz!r}")
        ratio = 1.0 / (control_hz * timestep_s)
        substeps = round(ratio)
        if substeps < 1 or abs(ratio - substeps) > 1e-6:
            raise ValueError(
                f"control period {1.0 / control_hz * 1e3:g} ms (control_hz={control_hz:g}) is not a whole multiple "
                f"of the physics timestep {timestep_s * 1e3:g} ms of {self.scene}"
            )
        self.control_hz = float(control_hz)
        self.substeps = substeps
        self.period_s = substeps * timestep_s
        self.seed = seed
        self.noise = ImuNoise() if noise is True else ImuNoise.off() if noise is False else noise
        self.latency_periods = 1 if latency is None or latency is True else 0 if latency is False else int(latency)
        if self.latency_periods < 0 or (not isinstance(latency, (bool, type(None))) and int(latency) != latency):
            raise ValueError(f"latency must be a whole number of periods >= 0, got {latency!r}")
        if self.plant_model.latency_s is not None:
            self.latency_periods = 0  # the latency is the model's time, in physics steps
        self.bus = bus
        self.command_source = command_source
        self.attitude = attitude

        if controller is None:
            controller = wheelleg.Controller(robot=self.robot_dir)
        self.controller = controller
        names = getattr(controller, "telemetry_names", None)
        self.telemetry_names = tuple(str(n) for n in (wheelleg.TELEMETRY_NAMES if names is None else names))
        # the Rust controller runs inside the loop; Python controllers get Python frames and commands
        use_native = isinstance(controller, wheelleg.Controller)
        self._command_accepts = _accepted_fields(wheelleg.Command) if use_native else frozenset(COMMAND_FIELDS)
        self._accepts = [k in self._command_accepts for k in COMMAND_FIELDS]
        self._wheel_geom = [int(self.model.geom(f"{s}_wheel").id) for s in wm.SIDES]
        self._default_friction = self.model.geom_friction.copy()
        self._default_priority = self.model.geom_priority.copy()
        self._streams = self._new_streams()
        #: the emulated robot and its loop (rust/sil)
        self.plant = wheelleg._native.Plant(self.model, self.data, self._plant_config(quantise, envelope), self._streams.biases)
        if command_source == "remote" and self.robot_dir is not None:
            self.plant.set_remote_robot(self.robot_dir)  # the firmware's mapper: this robot's leg range
        self.calibration = calibration
        self._load_calibration(getattr(calibration, "record", calibration))
        self.reset()

    def _load_calibration(self, record: bytes | None) -> None:
        """The robot's flash record at boot (`calibration`): hip zeros to the controller, IMU mounting to the frontend."""
        if record is None:
            return
        stored = wheelleg._native.decode_config_record(record)
        self.plant.set_imu_correction(cast("list[float]", stored["imu_rotvec_rad"]))
        scale = stored.get("gyro_scale_error")
        if scale is not None:  # the turntable's gyro scale
            self.plant.set_gyro_scale(float(cast("float", scale)))
        apply = getattr(self.controller, "apply_config_record", None)
        if apply is not None:
            apply(record)

    def _new_streams(self) -> RandomStreams:
        pm = self.plant_model
        walk = (pm.gyro_bias_walk_rad_s_sqrt_s, pm.accel_bias_walk_m_s2_sqrt_s)
        return RandomStreams(self.seed, self.noise, walk, self.period_s)

    def _plant_config(self, quantise: bool, envelope: bool) -> dict:
        table = motors.ACTUATOR_MOTORS if self.robot_dir is None else motors.actuator_motors(self.robot_dir.params)
        specs = [table[j] for j in MOTOR_JOINTS]
        models = {} if self.plant_model.ideal else self.plant_model.config(motors.M3508_TORQUE_CONSTANT_NM_PER_A, self._armatures())
        return {
            **models,
            "envelopes": [[s.peak_torque_nm, s.speed_droop_nm_per_rad_s, s.no_load_speed_rad_s] for s in specs],
            "torque_constant_nm_per_a": motors.M3508_TORQUE_CONSTANT_NM_PER_A,
            "max_current_a": motors.C620_MAX_CURRENT_A,
            "quantise": bool(quantise),
            "envelope": bool(envelope),
            "latency_periods": self.latency_periods,
            "codec_bus": self.bus == "codec",
            "ahrs": self.attitude == "ahrs",
            "noisy": self._streams.noisy,
            "remote": self.command_source == "remote",
            "substeps": self.substeps,
        }

    def _armatures(self) -> list[float]:
        """Each motor joint's armature in the compiled model (its rotor inertia at the output), kg·m²."""
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in MOTOR_JOINTS]
        return [float(self.model.dof_armature[self.model.jnt_dofadr[i]]) for i in ids]

    # -- state -----------------------------------------------------------------------------------
    def reset(self, keyframe: str = "standing") -> None:
        """Reset physics to a keyframe, the plant, the controller, the command (defaults) and all disturbances."""
        if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, keyframe) < 0:
            keys = [self.model.key(i).name for i in range(self.model.nkey)]
            raise ValueError(f"{self.scene} has no keyframe {keyframe!r}; keyframes: {', '.join(keys)}")
        self.model.geom_friction[:] = self._default_friction
        self.model.geom_priority[:] = self._default_priority
        self.robot.reset(self.data, keyframe)
        self.data.xfrc_applied[:] = 0.0
        self._streams = self._new_streams()
        self.plant.reset(self._streams.biases, [float(v) for v in self.command_defaults.values()])
        reset = getattr(self.controller, "reset", None)
        if reset is not None:
            reset()
        self.keyframe = keyframe
        self._faults = 0
        self.remote_state: dict[str, object] = {}

    @property
    def time_s(self) -> float:
        """Time of the next control instant since reset, s."""
        return self.plant.period * self.period_s

    @property
    def command(self) -> dict[str, bool | float]:
        """The command in force (field → value)."""
        return {k: (bool(v) if k in BOOL_FIELDS else float(v)) for k, v in zip(COMMAND_FIELDS, self.plant.command)}

    # -- inputs ----------------------------------------------------------------------------------
    def set_command(self, ramp_s: float = 0.0, **fields: bool | float) -> None:
        """Set command fields now (names and defaults: COMMAND_FIELDS).

        ramp_s > 0: float fields move linearly from their present value to the
        new one over ramp_s seconds (booleans switch at once).
        """
        if self.command_source == "remote":
            raise ValueError("this Simulation takes its command from the remote (command_source='remote'): use set_remote")
        for k, v in fields.items():
            if k not in COMMAND_FIELDS:
                raise ValueError(f"unknown command field {k!r}; fields: {', '.join(COMMAND_FIELDS)}")
            if k in BOOL_FIELDS and not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"command field {k!r} is a bool, got {v!r}")
            if k in FLOAT_FIELDS and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                raise ValueError(f"command field {k!r} must be a finite number, got {v!r}")
            if k not in self._command_accepts and v != self.command_defaults[k]:
                raise ValueError(f"the controller's Command has no field {k!r} (it has {', '.join(sorted(self._command_accepts))})")
        if ramp_s < 0.0:
            raise ValueError(f"ramp_s must be >= 0, got {ramp_s!r}")
        n_ramp = round(ramp_s / self.period_s)
        fields_order = list(COMMAND_FIELDS)
        for k, v in fields.items():
            self.plant.set_command_field(fields_order.index(k), float(v), n_ramp if k in FLOAT_FIELDS else 0)

    def apply_force(self, force_n: Sequence[float] | np.ndarray, duration_s: float, body: str = "base") -> None:
        """Push: a world-frame force (N, 3-vector) at the body's centre of mass, from now for duration_s.

        The duration is rounded to whole physics steps (at least one).
        """
        f = np.asarray(force_n, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ValueError(f"force_n must be a finite 3-vector, got {force_n!r}")
        bid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, body)
        if bid < 0:
            raise ValueError(f"{self.scene} has no body {body!r}")
        steps = max(1, round(duration_s / float(self.model.opt.timestep)))
        self.plant.add_force(bid, f.tolist(), steps)

    def apply_impulse(self, impulse_n_s: Sequence[float] | np.ndarray, duration_s: float = 0.05, body: str = "base") -> None:
        """Push with a given impulse (N·s, world 3-vector) spread as a constant force over duration_s (rounded to steps)."""
        steps = max(1, round(duration_s / float(self.model.opt.timestep)))
        exact_s = steps * float(self.model.opt.timestep)
        self.apply_force(np.asarray(impulse_n_s, dtype=float) / exact_s, exact_s, body)

    def set_friction_patch(self, x_min_m: float, x_max_m: float, friction: float) -> None:
        """A band x_min_m ≤ x ≤ x_max_m (world, full width) where the tyres grip with sliding friction `friction`.

        Implemented on the wheel geoms (given contact priority so their friction
        governs) and switched per control period by the wheel centre's x.
        """
        if not x_max_m > x_min_m:
            raise ValueError(f"friction patch needs x_max_m > x_min_m, got [{x_min_m}, {x_max_m}]")
        if not friction > 0.0:
            raise ValueError(f"friction must be positive, got {friction!r}")
        for g in self._wheel_geom:
            self.model.geom_priority[g] = int(self._default_priority.max()) + 1
        self.plant.add_friction_patch(float(x_min_m), float(x_max_m), float(friction))

    # -- faults ------------------------------------------------------------------------------------
    def set_motor_offline(self, motor: int | str, offline: bool = True) -> None:
        """A motor drops off its bus (`motor`: index or MOTOR_JOINTS name): no more feedback frames,
        and it stops executing commands (unpowered: no torque). offline=False brings it back."""
        m = MOTOR_JOINTS.index(motor) if isinstance(motor, str) and motor in MOTOR_JOINTS else motor
        if not isinstance(m, int) or not 0 <= m < N_MOTORS:
            raise ValueError(f"motor must be an index 0..{N_MOTORS - 1} or one of {', '.join(MOTOR_JOINTS)}, got {motor!r}")
        self.plant.set_offline(m, bool(offline))
        self.plant.set_powered(m, not offline)
        self._set_fault_bit(MOTOR_JOINTS[m], offline)

    def set_imu_fault(self, kind: str) -> None:
        """IMU fault: "freeze" (repeats its last reading, not fresh), "stuck" (repeats it and
        still reports fresh data: undetectable by freshness), or "none"."""
        if kind not in ("none", "freeze", "stuck"):
            raise ValueError(f"IMU fault must be none, freeze or stuck, got {kind!r}")
        self.plant.set_offline(IMU_DEVICE, kind == "freeze")
        self.plant.set_imu_stuck(kind == "stuck")
        self._set_fault_bit("imu_freeze", kind == "freeze")
        self._set_fault_bit("imu_stuck", kind == "stuck")

    def set_can_loss(self, probability: float, bus: str = "both") -> None:
        """Lose CAN frames at random (both directions) on "can1" (wheels), "can2" (hips) or "both"; 0 stops it."""
        if bus not in CAN_BUSES:
            raise ValueError(f"bus must be one of {', '.join(CAN_BUSES)}, got {bus!r}")
        self.plant.set_can_loss(float(probability), bus)
        self._set_fault_bit("can_loss", probability > 0.0)

    def set_remote_online(self, online: bool) -> None:
        """Drop (False) or restore the DR16 receiver's DBUS frames (command_source='remote')."""
        if self.command_source != "remote":
            raise ValueError("set_remote_online needs command_source='remote'")
        self.plant.set_remote_online(bool(online))
        self._set_fault_bit("remote_drop", not online)

    def _set_fault_bit(self, name: str, on: bool) -> None:
        bit = FAULT_BITS[name]
        self._faults = (self._faults | bit) if on else (self._faults & ~bit)

    # -- the remote ----------------------------------------------------------------------------------
    def set_remote(self, **fields: object) -> None:
        """Move the remote's sticks (REMOTE_STICKS, [-1, 1]), switches (REMOTE_SWITCHES: "up",
        "middle", "down") or keys (`keys`: a list of REMOTE_KEYS names held down); fields not
        given keep their value (initially sticks centred, switches down, nothing pressed).
        The change goes out with the next DBUS frame (≤ 14 ms)."""
        if self.command_source != "remote":
            raise ValueError("set_remote needs command_source='remote'")
        for k, v in fields.items():
            if k in REMOTE_STICKS:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not -1.0 <= v <= 1.0:
                    raise ValueError(f"remote stick {k!r} must be a number in [-1, 1], got {v!r}")
                self.remote_state[k] = float(v)
            elif k in REMOTE_SWITCHES:
                if v not in SWITCH_POSITIONS:
                    raise ValueError(f"remote switch {k!r} must be one of {', '.join(SWITCH_POSITIONS)}, got {v!r}")
                self.remote_state[k] = v
            elif k == "keys":
                if not isinstance(v, (list, tuple)) or any(key not in REMOTE_KEYS for key in v):
                    raise ValueError(f"remote keys must be a list of {', '.join(REMOTE_KEYS)}, got {v!r}")
                self.remote_state["keys"] = sum(1 << REMOTE_KEYS.index(key) for key in set(v))
            else:
                raise ValueError(f"unknown remote field {k!r}; fields: {', '.join(REMOTE_STICKS + REMOTE_SWITCHES)}, keys")
        self.plant.set_remote(self.remote_state)

    # -- the loop ----------------------------------------------------------------------------------
    def run(self, duration_s: float) -> Log:
        """Run the closed loop for duration_s (rounded to whole control periods); returns the Log of this run."""
        n = round(duration_s / self.period_s)
        if n < 0:
            raise ValueError(f"duration_s must be >= 0, got {duration_s!r}")
        out = self.plant.run(n, self.controller, self._streams, PySensorFrame, PyCommand, self._accepts, len(self.telemetry_names))
        if self.plant.diverged:
            raise RuntimeError(f"MuJoCo diverged (bad qacc) by t = {self.time_s:.3f} s in {self.scene}")
        return self._make_log(out, n)

    def run_streamed(self, duration_s: float, stream: LogStream, chunk_s: float = 1.0) -> int:
        """Run for duration_s writing the log to `stream` (a wheelleg.sim.log.LogStream) every
        chunk_s of simulated time, so memory stays bounded whatever the duration; returns the
        control periods run. The rows are those `run` would give."""
        n = round(duration_s / self.period_s)
        if n < 0:
            raise ValueError(f"duration_s must be >= 0, got {duration_s!r}")
        chunk = max(1, round(chunk_s / self.period_s))
        done = 0
        while done < n:
            k = min(chunk, n - done)
            stream.write(self.run(k * self.period_s))
            done += k
        return n

    def _make_log(self, out: dict[str, np.ndarray], n: int) -> Log:
        a: dict[str, np.ndarray] = {"time_s": out["time_s"]}
        a.update(_columns(out["truth"], wheelleg._native.TRUTH_COLUMNS))
        a.update(_columns(out["sensor"], wheelleg._native.SENSOR_COLUMNS, prefix="sensor_"))
        a["sensor_fresh"] = out["sensor_fresh"]
        a["fault_injected"] = np.full(n, float(self._faults))  # faults change only between runs
        a["remote_link"] = out["remote_link"]
        a["torque_cmd_nm"] = out["torque_cmd_nm"]
        a["torque_applied_nm"] = out["torque_applied_nm"]
        a.update(_columns(out["plant"], wheelleg._native.PLANT_COLUMNS, prefix="plant_"))
        tel = out["telemetry"]
        for j, name in enumerate(self.telemetry_names):
            a[TELEMETRY_PREFIX + name] = tel[:, j]
        cmd = out["command"]
        for j, name in enumerate(COMMAND_FIELDS):
            a[COMMAND_PREFIX + name] = cmd[:, j]
        meta = {
            "scene": self.scene,
            "keyframe": self.keyframe,
            "seed": int(self.seed),
            "control_hz": self.control_hz,
            "substeps": self.substeps,
            "latency_periods": self.latency_periods,
            "bus": self.bus,
            **({"plant": json.dumps(self.plant_model.to_dict())} if not self.plant_model.ideal else {}),
            "command_source": self.command_source,
            **({"robot_dir": str(self.robot_dir)} if self.robot_dir is not None else {}),
        }
        return Log(a, meta)


def _columns(block: np.ndarray, layout: Sequence[tuple[str, int]], prefix: str = "") -> dict[str, np.ndarray]:
    """The named columns of a (n, sum of widths) block: 1-d arrays for width 1, else (n, width) views."""
    out, i = {}, 0
    for name, width in layout:
        out[prefix + name] = block[:, i] if width == 1 else block[:, i : i + width]
        i += width
    return out
