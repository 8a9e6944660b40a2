"""The closed loop: MuJoCo physics, the plant, and the controller, stepped at the control rate."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy as np

from wheelleg import _native as native
from wheelleg import model as wm
from wheelleg.sim.log import COMMAND_PREFIX, TELEMETRY_PREFIX, Log
from wheelleg.sim.native_loop import NativeLoopUnavailable
from wheelleg.sim.native_loop import build as build_native_loop
from wheelleg.sim.plant import BUS_MODES, CAN_BUSES, IMU_DEVICE, MOTOR_JOINTS, N_DEVICES, N_MOTORS, ImuNoise, MOTOR_SIGN, Plant, Readings
from wheelleg.sim.variant import RobotVariant, as_variant, load_variant

#: Operator command fields and their defaults (the brief's `wheelleg.Command`), SI units.
COMMAND_FIELDS: dict[str, bool | float] = {
    "enable": False,
    "jump": False,
    "speed_m_s": 0.0,
    "yaw_rate_rad_s": 0.0,
    "leg_length_m": 0.18,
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
#: The DR16 receiver sends one DBUS frame every 14 ms.
DBUS_PERIOD_S = 0.014
#: The firmware's device monitor times the receiver out after 50 ms without a frame
#: (rust/core/src/devices MonitorConfig::DEFAULT); the mapper then gets `None`.
REMOTE_TIMEOUT_S = 0.050
#: Remote fields `set_remote` takes: sticks in [-1, 1], switches "up"/"middle"/"down", keys.
REMOTE_STICKS = ("right_x", "right_y", "left_x", "left_y")
REMOTE_SWITCHES = ("switch_left", "switch_right")
SWITCH_POSITIONS = ("up", "middle", "down")
#: Keyboard bits of the DBUS key field (wheelleg.encode_dbus).
REMOTE_KEYS = ("W", "S", "A", "D", "Shift", "Ctrl", "Q", "E", "R", "F", "G", "Z", "X", "C", "V", "B")
#: RemoteMapper.link → the code in the Log's ``remote_link`` array.
REMOTE_LINK_CODES = {"online": 0.0, "holding": 1.0, "released": 2.0}
#: Bits of the Log's ``fault_injected`` array: what the harness broke this period.
FAULT_BITS = {**{name: 1 << i for i, name in enumerate(MOTOR_JOINTS)}, "imu_freeze": 1 << 6, "remote_drop": 1 << 7, "imu_stuck": 1 << 8, "can_loss": 1 << 9}
# |normal z| above this makes a contact "ground-like" (floor, slope, step top), not a wall
_GROUND_NORMAL_Z = 0.5


class Controller(Protocol):
    """What the harness needs from a controller (wheelleg.Controller satisfies it)."""

    def step(self, frame: Any, command: Any, dt: float) -> tuple[np.ndarray, np.ndarray]: ...

    def reset(self) -> None: ...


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

    One control period = `substeps` physics steps. Per period: `mj_step1` (state at
    t_k) → plant readings → controller.step → plant command (after `latency`
    periods) → `mj_step2`, then the remaining substeps with `mj_step`; the motor
    envelope is applied before every physics step.

    scene: a shipped scene name (models/) or a path. control_hz: control rate,
    Hz; the period must be a whole number of physics timesteps. seed: seeds the
    IMU noise and biases. noise: True (ImuNoise defaults), False, or an ImuNoise.
    latency: True (one period), False, or a number of periods of command delay.
    controller: any object with step(frame, command, dt) → (torques (6,), telemetry)
    and reset(); default wheelleg.Controller(). Its telemetry names come from its
    `telemetry_names` attribute, else wheelleg.TELEMETRY_NAMES. bus: "ideal" (the
    plant quantises in numpy) or "codec" (every command and feedback through the
    Rust CAN codecs as bytes, see plant.CodecBus). command_source: "command"
    (`set_command`) or "remote": a DT7 state (`set_remote`) is encoded as a DBUS
    frame every 14 ms and the latest frame is fed to wheelleg.RemoteMapper every
    control period, `None` once no frame came for 50 ms (the firmware's monitor).

    native_loop: run stretches that need no Python per period (the Rust controller,
    bus="ideal", no fault in force, command_source="command") in Rust
    (wheelleg.sim.native_loop; the same log as the Python loop, ~3.8× faster);
    False keeps every period in Python.

    Faults: `set_motor_offline`, `set_imu_fault`, `set_can_loss`, `set_remote_online`.
    Besides the arrays documented in wheelleg.sim.log, the Log has ``sensor_fresh``
    (n, 7): the freshness flags the controller got (6 motors, IMU) as 0/1;
    ``fault_injected`` (n,): FAULT_BITS of the faults in force; ``remote_link`` (n,):
    REMOTE_LINK_CODES of the mapper after its update (NaN without a remote).

    robot: a RobotVariant (or a dict of its keys, wheelleg.sim.variant) applied to the
    model at load; the controller keeps its nominal parameters. None: the nominal robot.
    """

    def __init__(
        self,
        scene: str | Path = "scene.xml",
        *,
        control_hz: float = DEFAULT_CONTROL_HZ,
        seed: int = 0,
        noise: bool | ImuNoise = True,
        latency: bool | int = True,
        controller: Controller | None = None,
        quantise: bool = True,
        envelope: bool = True,
        bus: str = "ideal",
        command_source: str = "command",
        attitude: str = "ahrs",
        native_loop: bool = True,
        robot: RobotVariant | dict[str, Any] | None = None,
    ) -> None:
        if bus not in BUS_MODES:
            raise ValueError(f"bus must be one of {', '.join(BUS_MODES)}, got {bus!r}")
        if command_source not in COMMAND_SOURCES:
            raise ValueError(f"command_source must be one of {', '.join(COMMAND_SOURCES)}, got {command_source!r}")
        self.scene = str(scene)
        self.variant = as_variant(robot)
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
        noise_model = ImuNoise() if noise is True else ImuNoise.off() if noise is False else noise
        latency_periods = 1 if latency is True else 0 if latency is False else int(latency)
        self.plant = Plant(
            self.model,
            noise=noise_model,
            quantise=quantise,
            envelope=envelope,
            latency_periods=latency_periods,
            seed=seed,
            bus=bus,
            attitude=attitude,
            period_s=self.period_s,
        )
        self.bus = bus
        self.command_source = command_source

        if controller is None:
            controller = native.Controller()
        self.controller = controller
        names = getattr(controller, "telemetry_names", None)
        if names is None:
            names = native.TELEMETRY_NAMES
        self.telemetry_names = tuple(str(n) for n in names)
        # Python controllers get Python frames and commands; the Rust one its own types
        use_native = isinstance(controller, native.Controller)
        self._frame_type = native.SensorFrame if use_native else PySensorFrame
        self._command_type = native.Command if use_native else PyCommand
        self._command_accepts = _accepted_fields(self._command_type) if use_native else frozenset(COMMAND_FIELDS)
        # the Rust controller's fast path takes one float32 vector in SENSOR_LAYOUT order
        self._flat_order = _sensor_layout_order(native.SENSOR_LAYOUT) if use_native else None
        self._flat64 = np.zeros(Readings.FLAT_SIZE)
        self._flat32 = np.zeros(Readings.FLAT_SIZE, dtype=np.float32)
        self._use_native = use_native
        self._mapper: native.RemoteMapper | None = None
        if command_source == "remote":
            self._native = native
            self._mapper = native.RemoteMapper()
        self._dbus_every = max(1, round(DBUS_PERIOD_S / self.period_s))
        self._remote_timeout_periods = REMOTE_TIMEOUT_S / self.period_s

        self._init_truth_ids()
        self._default_friction = self.model.geom_friction.copy()
        self._default_priority = self.model.geom_priority.copy()
        self.reset()
        #: the Rust loop (wheelleg.sim.native_loop) that runs whole stretches without faults; None: Python only
        self.native_loop = None
        #: why the Rust loop is not used ("" when it is)
        self.native_loop_unavailable = "native_loop=False" if not native_loop else "not the Rust controller"
        if native_loop and use_native:
            self.native_loop_unavailable = ""
            try:
                self.native_loop = build_native_loop(self)
            except NativeLoopUnavailable as e:
                self.native_loop_unavailable = str(e)

    # -- ids resolved once -------------------------------------------------------------------
    def _init_truth_ids(self) -> None:
        m, r = self.model, self.robot
        self._root_q = r.qpos_adr("root")
        self._root_v = r.dof_adr("root")
        self._base = int(m.body("base").id)
        self._wheel_body = [int(m.body(f"{s}_wheel").id) for s in wm.SIDES]
        self._wheel_geom = [int(m.geom(f"{s}_wheel").id) for s in wm.SIDES]
        self._gap_b = [r.site_id(f"{s}_c_b") for s in wm.SIDES]
        self._gap_d = [r.site_id(f"{s}_c_d") for s in wm.SIDES]
        self._wheel_radius_m = float(m.geom_size[self._wheel_geom[0], 0])
        # geom role for contact classification: world, robot wheel (left/right), other robot geom
        root_body = m.body_rootid
        robot_root = int(root_body[self._base])
        self._geom_robot = np.array([int(root_body[m.geom_bodyid[g]]) == robot_root for g in range(m.ngeom)])
        self._geom_wheel_side = np.full(m.ngeom, -1)
        for side, g in enumerate(self._wheel_geom):
            self._geom_wheel_side[g] = side
        self._geom_wheel_side_list = self._geom_wheel_side.tolist()
        self._geom_robot_list = self._geom_robot.tolist()
        self._vel6 = np.zeros(6)
        self._force6 = np.zeros(6)

    # -- state -----------------------------------------------------------------------------------
    def reset(self, keyframe: str = "standing") -> None:
        """Reset physics to a keyframe, the plant, the controller, the command (defaults) and all disturbances."""
        if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, keyframe) < 0:
            keys = [self.model.key(i).name for i in range(self.model.nkey)]
            raise ValueError(f"{self.scene} has no keyframe {keyframe!r}; keyframes: {', '.join(keys)}")
        self.model.geom_friction[:] = self._default_friction
        self.model.geom_priority[:] = self._default_priority
        self.robot.reset(self.data, keyframe)
        self.plant.reset()
        self.plant.settle_attitude(self.data)
        reset = getattr(self.controller, "reset", None)
        if reset is not None:
            reset()
        self.keyframe = keyframe
        self._period = 0  # control periods since reset
        self._step = 0  # physics steps since reset
        self._cmd = np.array([float(v) for v in COMMAND_FIELDS.values()])
        self._cmd_index = {k: i for i, k in enumerate(COMMAND_FIELDS)}
        self._ramps: list[tuple[int, float, float, int, int]] = []
        self._forces: list[tuple[int, np.ndarray, int]] = []
        self._patches: list[tuple[float, float, float]] = []
        self.data.xfrc_applied[:] = 0.0
        self._command_obj = self._build_command()
        self._faults = 0
        self.remote_state: dict[str, object] = {}
        self._remote_online = True
        self._dbus_frame: bytes | None = None
        self._dbus_period = -1  # control period of the last DBUS frame
        if self._mapper is not None:
            self._mapper.reset()

    @property
    def time_s(self) -> float:
        """Time of the next control instant since reset, s."""
        return self._period * self.period_s

    @property
    def command(self) -> dict[str, bool | float]:
        """The command in force (field → value)."""
        return {k: (bool(v) if k in BOOL_FIELDS else float(v)) for k, v in zip(COMMAND_FIELDS, self._cmd)}

    # -- inputs ----------------------------------------------------------------------------------
    def set_command(self, ramp_s: float = 0.0, **fields: bool | float) -> None:
        """Set command fields now (names and defaults: COMMAND_FIELDS).

        ramp_s > 0: float fields move linearly from their present value to the
        new one over ramp_s seconds (booleans switch at once).
        """
        if self._mapper is not None:
            raise ValueError("this Simulation takes its command from the remote (command_source='remote'): use set_remote")
        for k, v in fields.items():
            if k not in COMMAND_FIELDS:
                raise ValueError(f"unknown command field {k!r}; fields: {', '.join(COMMAND_FIELDS)}")
            if k in BOOL_FIELDS and not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"command field {k!r} is a bool, got {v!r}")
            if k in FLOAT_FIELDS and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                raise ValueError(f"command field {k!r} must be a finite number, got {v!r}")
            if k not in self._command_accepts and v != COMMAND_FIELDS[k]:
                raise ValueError(f"the controller's Command has no field {k!r} (it has {', '.join(sorted(self._command_accepts))})")
        if ramp_s < 0.0:
            raise ValueError(f"ramp_s must be >= 0, got {ramp_s!r}")
        n_ramp = round(ramp_s / self.period_s)
        for k, v in fields.items():
            i = self._cmd_index[k]
            self._ramps = [r for r in self._ramps if r[0] != i]  # a new set point overrides a ramp in progress
            if k in FLOAT_FIELDS and n_ramp > 0:
                self._ramps.append((i, float(self._cmd[i]), float(v), self._period, self._period + n_ramp))
            else:
                self._cmd[i] = float(v)
        self._command_obj = self._build_command()

    def _build_command(self) -> Any:
        kw: dict[str, Any] = {}
        for k, v in zip(COMMAND_FIELDS, self._cmd):
            if k in self._command_accepts:
                kw[k] = bool(v) if k in BOOL_FIELDS else float(v)
        return self._command_type(**kw)

    def _advance_ramps(self) -> None:
        keep = []
        for i, v0, v1, k0, k1 in self._ramps:
            frac = min(1.0, (self._period - k0) / (k1 - k0))
            self._cmd[i] = v0 + frac * (v1 - v0)
            if frac < 1.0:
                keep.append((i, v0, v1, k0, k1))
        self._ramps = keep
        self._command_obj = self._build_command()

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
        self._forces.append((bid, f, self._step + steps))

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
        self._patches.append((float(x_min_m), float(x_max_m), float(friction)))

    def _update_patches(self) -> None:
        for g in self._wheel_geom:
            x = self.data.geom_xpos[g, 0]
            mu = self._default_friction[g, 0]
            for x0, x1, f in self._patches:
                if x0 <= x <= x1:
                    mu = f
            self.model.geom_friction[g, 0] = mu

    def _apply_forces(self) -> None:
        xfrc = self.data.xfrc_applied
        for bid, _, _ in self._forces:
            xfrc[bid, :3] = 0.0
        self._forces = [fr for fr in self._forces if fr[2] > self._step]
        for bid, f, _ in self._forces:
            xfrc[bid, :3] += f

    # -- faults ------------------------------------------------------------------------------------
    def set_motor_offline(self, motor: int | str, offline: bool = True) -> None:
        """A motor drops off its bus (`motor`: index or MOTOR_JOINTS name): no more feedback frames,
        and it stops executing commands (unpowered: no torque). offline=False brings it back."""
        m = MOTOR_JOINTS.index(motor) if isinstance(motor, str) and motor in MOTOR_JOINTS else motor
        if not isinstance(m, int) or not 0 <= m < N_MOTORS:
            raise ValueError(f"motor must be an index 0..{N_MOTORS - 1} or one of {', '.join(MOTOR_JOINTS)}, got {motor!r}")
        self.plant.set_offline(m, offline)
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
        self.plant.set_can_loss(probability, bus)
        self._set_fault_bit("can_loss", probability > 0.0)

    def set_remote_online(self, online: bool) -> None:
        """Drop (False) or restore the DR16 receiver's DBUS frames (command_source='remote')."""
        if self._mapper is None:
            raise ValueError("set_remote_online needs command_source='remote'")
        self._remote_online = bool(online)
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
        if self._mapper is None:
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

    def _remote_period(self) -> float:
        """DBUS frame (every 14 ms while online) → monitor (50 ms) → RemoteMapper → the Command of
        this period; returns the mapper's link code."""
        k = self._period
        mapper = self._mapper
        assert mapper is not None, "_remote_period needs command_source='remote'"
        if self._remote_online and (self._dbus_period < 0 or k - self._dbus_period >= self._dbus_every):
            self._dbus_frame = self._native.encode_dbus(self.remote_state)
            self._dbus_period = k
        timed_out = self._dbus_period < 0 or k - self._dbus_period > self._remote_timeout_periods
        cmd = mapper.update(None if timed_out else self._dbus_frame, self.period_s)
        values = self._cmd
        for i, name in enumerate(COMMAND_FIELDS):
            values[i] = float(getattr(cmd, name))
        self._command_obj = cmd if self._use_native else self._build_command()
        return REMOTE_LINK_CODES[mapper.link]

    # -- the loop ----------------------------------------------------------------------------------
    def run(self, duration_s: float) -> Log:
        """Run the closed loop for duration_s (rounded to whole control periods); returns the Log of this run."""
        n = round(duration_s / self.period_s)
        if n < 0:
            raise ValueError(f"duration_s must be >= 0, got {duration_s!r}")
        m, d, plant = self.model, self.data, self.plant
        ctrl: Any = self.controller
        ntel = len(self.telemetry_names)
        rec_time = np.zeros(n)
        rec_truth = np.zeros((n, _TRUTH_COLS))
        rec_sensor = np.zeros((n, Readings.FLAT_SIZE))
        rec_tel = np.zeros((n, ntel), dtype=np.float32)
        rec_cmd = np.zeros((n, len(COMMAND_FIELDS)))
        rec_tq_cmd = np.zeros((n, N_MOTORS))
        rec_tq_app = np.zeros((n, N_MOTORS))
        rec_fresh = np.zeros((n, N_DEVICES))
        rec_faults = np.zeros(n)
        rec_link = np.full(n, np.nan)
        remote = self._mapper is not None
        readings = plant.readings
        if self.native_loop is not None and not remote and not plant._faulty and plant._codec_bus is None:
            self._run_native(n, rec_time, rec_truth, rec_sensor, rec_tel, rec_cmd, rec_tq_cmd, rec_tq_app)
            rec_fresh[:] = readings.fresh
            rec_faults[:] = self._faults
            n = 0  # the Python loop below has nothing left to do
        frame_type = self._frame_type
        flat_order = self._flat_order
        dt = self.period_s
        extra = self.substeps - 1
        for k in range(n):
            mujoco.mj_step1(m, d)
            if self._patches:
                self._update_patches()
            if self._ramps:
                self._advance_ramps()
            if remote:
                rec_link[k] = self._remote_period()
            plant.read(d)
            rec_fresh[k] = readings.fresh
            rec_faults[k] = self._faults
            rec_time[k] = self._period * dt
            self._truth_kinematics(rec_truth[k])
            rec_sensor[k] = readings.flat
            if flat_order is not None:
                np.take(readings.flat, flat_order, out=self._flat64)
                self._flat32[:] = self._flat64
                torques, tel = ctrl.step_flat(self._flat32, readings.fresh, self._command_obj, dt)
            else:
                torques, tel = ctrl.step(frame_type(**readings.frame_kwargs()), self._command_obj, dt)
            plant.command(torques)
            rec_tq_cmd[k] = torques
            if ntel:
                rec_tel[k] = tel
            rec_cmd[k] = self._cmd
            if self._forces:
                self._apply_forces()
            plant.actuate(d)
            rec_tq_app[k] = plant.joint_applied_nm
            mujoco.mj_step2(m, d)
            self._truth_contacts(rec_truth[k])
            self._step += 1
            for _ in range(extra):
                if self._forces:
                    self._apply_forces()
                plant.actuate(d)
                mujoco.mj_step(m, d)
                self._step += 1
            self._period += 1
        if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            raise RuntimeError(f"MuJoCo diverged (bad qacc) by t = {self.time_s:.3f} s in {self.scene}")
        fault_arrays = {"sensor_fresh": rec_fresh, "fault_injected": rec_faults, "remote_link": rec_link}
        return self._make_log(rec_time, rec_truth, rec_sensor, rec_tel, rec_cmd, rec_tq_cmd, rec_tq_app, fault_arrays)

    def _run_native(self, n: int, *rec: np.ndarray) -> None:
        """n periods in the Rust loop, with the plant's and the harness's state handed over and back."""
        plant = self.plant
        assert self.native_loop is not None, "_run_native without the Rust loop"
        noise = plant.take_noise_rows(n) if plant._noisy else None
        biases = [*plant.gyro_bias_rad_s.tolist(), *plant.accel_bias_m_s2.tolist(), *plant._quat_bias]
        delay = np.array(plant._delay, dtype=float).reshape(-1, N_MOTORS)
        forces = [(bid, f.tolist(), end) for bid, f, end in self._forces]
        ramps, forces, elapsed = self.native_loop.run(
            self.controller, plant._ahrs, n, self._period, self._step, self._cmd, self._ramps, forces, self._patches,
            noise, biases, plant._ahrs_elapsed_s, plant.joint_command_nm, plant.joint_applied_nm, delay,
            plant.readings.flat, *rec,
        )  # fmt: skip
        plant._delay = [row.copy() for row in delay]
        plant._ahrs_elapsed_s = elapsed
        self._ramps = ramps
        self._forces = [(bid, np.array(f), end) for bid, f, end in forces]
        self._period += n
        self._step += n * self.substeps
        self._command_obj = self._build_command()

    def _truth_kinematics(self, row: np.ndarray) -> None:
        """Truth at the control instant (after mj_step1), written into row (see _TRUTH_LAYOUT)."""
        d, m = self.data, self.model
        qa, va = self._root_q, self._root_v
        px, py, pz, w, x, y, z = d.qpos[qa : qa + 7].tolist()
        vel = d.qvel[va : va + 6].tolist()
        roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        # heading: body x axis on the ground plane (x forward at start)
        hx, hy = math.cos(yaw), math.sin(yaw)
        values = [px, py, pz, w, x, y, z, roll, pitch, yaw, -pitch, *vel, hx * vel[0] + hy * vel[1]]
        r_w = self._wheel_radius_m
        v6 = self._vel6
        wheel_fwd, slip, gaps, wheel_z = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        for side in (0, 1):
            b = self._wheel_body[side]
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, v6, 0)
            wx, wy, wz, vx, vy, _ = v6.tolist()
            _, ax, _, _, ay, _, _, az, _ = d.xmat[b].tolist()  # column 1: the wheel's axle (its y axis)
            spin = wx * ax + wy * ay + wz * az
            wheel_fwd[side] = hx * vx + hy * vy
            slip[side] = wheel_fwd[side] - spin * r_w
            gaps[side] = mujoco.mju_dist3(d.site_xpos[self._gap_b[side]], d.site_xpos[self._gap_d[side]])
            wheel_z[side] = float(d.xpos[b, 2])
        row[:_KINEMATIC_COLS] = values + wheel_fwd + slip + gaps + wheel_z

    def _truth_contacts(self, row: np.ndarray) -> None:
        """Wheel normal forces and body contact with the world (after mj_step2: constraint forces are known)."""
        d, m = self.data, self.model
        row[_NORMAL] = 0.0
        row[_BODY_CONTACT] = 0.0
        row[_BODY_ANY] = 0.0
        if d.ncon == 0:
            return
        # a handful of contacts: plain Python over lists beats numpy fancy indexing here
        wheel_side, robot = self._geom_wheel_side_list, self._geom_robot_list
        frames = None
        for i, (g1, g2) in enumerate(d.contact.geom.tolist()):
            side = max(wheel_side[g1], wheel_side[g2])
            if side >= 0:
                mujoco.mj_contactForce(m, d, i, self._force6)
                row[_NORMAL_LEFT + side] += self._force6[0]
            elif robot[g1] != robot[g2]:
                row[_BODY_ANY] = 1.0
                if frames is None:
                    frames = d.contact.frame
                if abs(frames[i, 2]) > _GROUND_NORMAL_Z:
                    row[_BODY_CONTACT] = 1.0

    def _make_log(self, t, truth, sensor, tel, cmd, tq_cmd, tq_app, extra=None) -> Log:
        a: dict[str, np.ndarray] = {"time_s": t}
        for name, sl in _TRUTH_LAYOUT:
            a[name] = truth[:, sl]
        i = 0
        for name, width in Readings.FLAT_LAYOUT:
            a["sensor_" + name] = sensor[:, i : i + width]
            i += width
        a.update(extra or {})
        a["torque_cmd_nm"] = tq_cmd
        a["torque_applied_nm"] = tq_app * MOTOR_SIGN  # joint frame → motor frame
        for j, name in enumerate(self.telemetry_names):
            a[TELEMETRY_PREFIX + name] = tel[:, j]
        for j, name in enumerate(COMMAND_FIELDS):
            a[COMMAND_PREFIX + name] = cmd[:, j]
        meta = {
            "scene": self.scene,
            "keyframe": self.keyframe,
            "seed": int(self.seed),
            "control_hz": self.control_hz,
            "substeps": self.substeps,
            "latency_periods": self.plant.latency_periods,
            "bus": self.bus,
            "command_source": self.command_source,
        }
        return Log(a, meta)


def _sensor_layout_order(layout: Sequence[str]) -> np.ndarray:
    """Indices into Readings.flat for each name of wheelleg.SENSOR_LAYOUT (e.g. 'r_hip_e_torque_nm', 'imu_qw')."""
    motor_of = {"l_hip_a": 0, "l_hip_e": 1, "r_hip_a": 2, "r_hip_e": 3, "l_wheel": 4, "r_wheel": 5}
    quantity_of = {"angle_rad": 0, "velocity_rad_s": 1, "torque_nm": 2}
    imu_base = 3 * N_MOTORS  # quat, gyro, accel follow the motor blocks in Readings.flat
    imu_of = {"imu_qw": 0, "imu_qx": 1, "imu_qy": 2, "imu_qz": 3}
    imu_of.update({f"imu_gyro_{a}_rad_s": 4 + i for i, a in enumerate("xyz")})
    imu_of.update({f"imu_accel_{a}_m_s2": 7 + i for i, a in enumerate("xyz")})
    order = []
    for name in layout:
        if name in imu_of:
            order.append(imu_base + imu_of[name])
            continue
        motor = next((m for m in motor_of if name.startswith(m + "_")), None)
        quantity = name[len(motor) + 1 :] if motor else None
        if motor is None or quantity not in quantity_of:
            raise ValueError(f"unknown wheelleg.SENSOR_LAYOUT entry {name!r}: the harness needs updating")
        order.append(quantity_of[quantity] * N_MOTORS + motor_of[motor])
    if sorted(order) != list(range(Readings.FLAT_SIZE)):
        raise ValueError(f"wheelleg.SENSOR_LAYOUT does not cover the {Readings.FLAT_SIZE} readings once each: {layout}")
    return np.array(order)


def _layout(spec: Sequence[tuple[str, int]]):
    out, i = [], 0
    for name, width in spec:
        out.append((name, slice(i, i + width) if width > 1 else i))
        i += width
    return out, i


_TRUTH_LAYOUT, _TRUTH_COLS = _layout(
    [
        ("truth_pos_m", 3),
        ("truth_quat_wxyz", 4),
        ("truth_roll_rad", 1),
        ("truth_pitch_rad", 1),
        ("truth_yaw_rad", 1),
        ("truth_phi_rad", 1),
        ("truth_vel_m_s", 3),
        ("truth_ang_vel_rad_s", 3),
        ("truth_forward_vel_m_s", 1),
        ("truth_wheel_forward_vel_m_s", 2),
        ("truth_wheel_slip_m_s", 2),
        ("truth_loop_gap_m", 2),
        ("truth_wheel_z_m", 2),
        # written after mj_step2 (constraint forces)
        ("truth_normal_force_n", 2),
        ("truth_body_ground_contact", 1),
        ("truth_body_any_contact", 1),
    ]
)
_T = dict(_TRUTH_LAYOUT)
_BODY_CONTACT = _T["truth_body_ground_contact"]
_BODY_ANY = _T["truth_body_any_contact"]
_NORMAL = _T["truth_normal_force_n"]
_NORMAL_LEFT = _NORMAL.start
#: columns written by _truth_kinematics: everything before the contact columns
_KINEMATIC_COLS = _NORMAL_LEFT
