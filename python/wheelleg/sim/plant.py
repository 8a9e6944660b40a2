"""The robot's hardware as the controller sees it: MuJoCo state in, motor and IMU readings out.

`Plant` is the only place where simulator state becomes controller input, and
controller output becomes simulator input. It emulates, per docs/conventions.md:

- motor frames: ``reading = sign·q + zero_rad``, ``sign·q̇``, ``sign·τ``
  (table "Motor frames"), and commands ``τ_joint = sign·τ_command``;
- CyberGear type-2 feedback quantisation (hips): angle u16 over ±4π rad, speed
  u16 over ±30 rad/s, torque u16 over ±12 N·m, ``round((x−min)/(max−min)·65535)``
  as in rust/core/src/protocol; the type-1 torque command is quantised the same way;
- C620 / M3508 feedback (wheels): rotor encoder 8192 counts per rotor turn
  behind the 3591/187 gearbox (multi-turn count kept by the driver), speed in
  integer rotor rpm, torque current i16 with 16384 ↔ 20 A, torque = current ×
  the torque constant of wheelleg.motors; the current command is quantised the same way;
- IMU (BMI088-class) noise and constant bias on gyro, accelerometer and the
  attitude quaternion, from a seeded RNG (MJCF `noise=` is only metadata);
- an optional command latency of whole control periods;
- the motors' torque–speed envelopes (wheelleg.motors) at every physics step;
- ``bus="codec"``: every command and every feedback goes through the Rust bus codecs
  as bytes (`CodecBus`): CyberGear type-1 motion frames (torque only, kp = kd = 0) and
  type-2 feedback on CAN2, C620 current frames and feedback on CAN1; the controller
  side decodes them as the firmware does (rust/firmware: wheel output angle from the
  single-turn rotor angle by a multi-turn odometer, speed = rotor speed ÷ 3591/187,
  torque = current × 0.3 N·m/A). The codecs' quantisation replaces the plant's own;
- faults: CAN frame loss per bus and direction (`set_can_loss`), devices whose
  feedback stops (`set_offline`), motors that stop executing commands
  (`set_powered`), an IMU that repeats its last reading while still reporting fresh
  data (`set_imu_stuck`).

What a lost or missing frame does (the assumptions of the SIL):

- lost **feedback** frame → that device's ``fresh`` flag is False this period and the
  controller sees its last received value (for a wheel, the odometer does not advance);
- lost **command** frame → the motor keeps applying its last received command. The
  CyberGear's CAN timeout parameter is 0 (disabled) from the factory, and no command
  watchdog of the C620 is documented in the sources at hand, so both hold their last
  set-point indefinitely (the conservative case for a runaway). One C620 frame (id
  0x200) carries both wheel currents: losing it holds both wheels' commands; each
  CyberGear has its own frame;
- an **unpowered** motor (`set_powered(m, False)`, the `motor_offline` fault) applies
  no torque and sends nothing; when powered again it executes the next command it
  receives.

Sample instant: `read` is called after `mujoco.mj_step1`, so joint, quaternion
and gyro readings are those of the current state; the accelerometer needs the
forces, so it carries the value from the last `mj_step2`, one physics step older.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from wheelleg import model as wm
from wheelleg import motors

#: MJCF joints of the motors, in the order of every motor array (docs/conventions.md).
MOTOR_JOINTS = ("left_hip_a", "left_hip_e", "right_hip_a", "right_hip_e", "left_wheel", "right_wheel")
#: Motor-frame sign per motor (reading = sign·q + zero).
MOTOR_SIGN = np.array([1.0, 1.0, -1.0, -1.0, 1.0, -1.0])
#: Motor-frame reading at q = 0 per motor, rad.
MOTOR_ZERO_RAD = np.array([0.0, 0.0, 0.3, -0.3, 0.0, 0.0])
N_MOTORS = len(MOTOR_JOINTS)
HIPS = slice(0, 4)
WHEELS = slice(4, 6)
#: Devices with a freshness flag: the six motors, then the IMU.
N_DEVICES = N_MOTORS + 1
IMU_DEVICE = N_MOTORS

# CyberGear type-2 feedback / type-1 command ranges (rust/core/src/protocol/cybergear.rs).
CYBERGEAR_ANGLE_MAX_RAD = 4.0 * math.pi
CYBERGEAR_SPEED_MAX_RAD_S = 30.0
CYBERGEAR_TORQUE_MAX_NM = 12.0
U16_MAX = 65535.0
# C620 / M3508 (rust/core/src/protocol/c620.rs).
M3508_GEAR_RATIO = 3591.0 / 187.0
M3508_COUNTS_PER_ROTOR_TURN = 8192
C620_CURRENT_RAW_PER_A = 16384.0 / motors.C620_MAX_CURRENT_A
C620_CURRENT_MAX_RAW = 16384.0
I16_MAX = 32767.0
RPM_TO_RAD_S = 2.0 * math.pi / 60.0
ROTOR_COUNT_RAD = 2.0 * math.pi / M3508_COUNTS_PER_ROTOR_TURN
C620_TORQUE_STEP_NM = motors.M3508_TORQUE_CONSTANT_NM_PER_A / C620_CURRENT_RAW_PER_A
C620_ROTOR_SPEED_MAX_RAD_S = I16_MAX * RPM_TO_RAD_S

#: Bus ids of the firmware (rust/firmware/src/main.rs): CyberGear motor ids of the hips
#: (order L-A, L-E, R-A, R-E), the host id the motors answer to, and the wheels' C620 ESC ids.
HIP_MOTOR_IDS = (1, 2, 3, 4)
HOST_ID = 0xFD
WHEEL_ESC_IDS = (1, 2)
#: Which CAN bus carries each motor's frames: wheels on CAN1, hips on CAN2.
CAN_BUSES = ("can1", "can2", "both")
#: Where the IMU quaternion comes from (see `Plant`).
ATTITUDE_SOURCES = ("ahrs", "imu")
BUS_MODES = ("ideal", "codec")
# CAN frames of one period: 6 feedback frames (one per motor), then the command frames:
# 4 CyberGear motion frames (one per hip), 1 C620 current frame (both wheels).
_FRAMES = 6 + 4 + 1
_FB_BUS = np.array([2, 2, 2, 2, 1, 1])
_CMD_BUS = np.array([2, 2, 2, 2, 1])


class _Codec:
    """Vectorised quantiser: x → lo + clip(floor((x − lo)/step + offset), raw_min, raw_max)·step, per element.

    Same results as the scalar codecs below, for all motors (and quantities) in one pass.
    """

    def __init__(self, lo, step, offset, raw_min, raw_max):
        self.lo = np.asarray(lo, dtype=float)
        self.inv_step = 1.0 / np.asarray(step, dtype=float)
        self.step = np.asarray(step, dtype=float)
        self.offset = np.asarray(offset, dtype=float)
        self.raw_min = np.asarray(raw_min, dtype=float)
        self.raw_max = np.asarray(raw_max, dtype=float)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        r = (x - self.lo) * self.inv_step
        r += self.offset
        np.floor(r, out=r)
        np.maximum(r, self.raw_min, out=r)
        np.minimum(r, self.raw_max, out=r)
        r *= self.step
        r += self.lo
        return r


# -- codecs: what the bytes on the bus can carry ----------------------------------------
def quantise_u16(x, lo: float, hi: float):
    """Value after a u16 round trip over [lo, hi]: saturates, rounds half away from zero like `roundf`."""
    raw = np.clip(np.floor((np.asarray(x, dtype=float) - lo) / (hi - lo) * U16_MAX + 0.5), 0.0, U16_MAX)
    return lo + raw * ((hi - lo) / U16_MAX)


def quantise_rotor_angle_rad(output_angle_rad):
    """Output-shaft angle as the C620 reports it: whole rotor encoder counts (floor), divided by the gearing."""
    count_rad = 2.0 * math.pi / M3508_COUNTS_PER_ROTOR_TURN
    counts = np.floor(np.asarray(output_angle_rad, dtype=float) * M3508_GEAR_RATIO / count_rad)
    return counts * count_rad / M3508_GEAR_RATIO


def quantise_rotor_speed_rad_s(output_speed_rad_s):
    """Output-shaft speed from the C620's integer rotor rpm (i16, saturating)."""
    rpm = np.clip(np.floor(np.asarray(output_speed_rad_s, dtype=float) * M3508_GEAR_RATIO / RPM_TO_RAD_S + 0.5), -I16_MAX - 1.0, I16_MAX)
    return rpm * RPM_TO_RAD_S / M3508_GEAR_RATIO


def quantise_c620_torque_nm(torque_nm):
    """Output torque after a C620 current round trip (i16, 16384 ↔ 20 A, saturating at ±20 A)."""
    kt = motors.M3508_TORQUE_CONSTANT_NM_PER_A
    raw = np.clip(np.floor(np.asarray(torque_nm, dtype=float) / kt * C620_CURRENT_RAW_PER_A + 0.5), -C620_CURRENT_MAX_RAW, C620_CURRENT_MAX_RAW)
    return raw / C620_CURRENT_RAW_PER_A * kt


class CodecBus:
    """The motors' CAN traffic as bytes, through the Rust codecs (wheelleg._native), both ways.

    Motor side: `feedback_frames` encodes what each motor reports (motor frame, SI);
    controller side: `receive_feedback` decodes the frames that arrived into readings,
    as the firmware does. Commands: `send_commands` encodes the controller's torques and
    returns what each motor decodes. Values beyond what a field carries saturate first
    (the motors' u16 / i16 fields saturate; the codecs themselves never clamp).
    """

    def __init__(self, period_s: float = 0.002) -> None:
        import wheelleg

        self._w = wheelleg
        self.period_s = float(period_s)
        # wheel odometers (controller side, the firmware's c620::WheelOdometer), and the
        # output angle each one's zero stands for (set by its first frame)
        self._odometers = [wheelleg.WheelOdometer(), wheelleg.WheelOdometer()]
        self._odometer_zero_rad: list[float | None] = [None, None]

    def reset(self) -> None:
        for odo in self._odometers:
            odo.reset()
        self._odometer_zero_rad = [None, None]

    def feedback_frames(self, angle_rad, speed_rad_s, torque_nm, send) -> list:
        """The frames the motors put on the bus: (can_id, data) per motor, None where `send[m]` is False."""
        w = self._w
        out: list = [None] * N_MOTORS
        a = CYBERGEAR_ANGLE_MAX_RAD
        v = CYBERGEAR_SPEED_MAX_RAD_S
        t = CYBERGEAR_TORQUE_MAX_NM
        for m in range(4):
            if send[m]:
                out[m] = w.encode_cybergear_feedback(
                    HIP_MOTOR_IDS[m],
                    HOST_ID,
                    min(a, max(-a, angle_rad[m])),
                    min(v, max(-v, speed_rad_s[m])),
                    min(t, max(-t, torque_nm[m])),
                )
        kt = motors.M3508_TORQUE_CONSTANT_NM_PER_A
        imax = motors.C620_MAX_CURRENT_A
        for k in range(2):
            m = 4 + k
            if send[m]:
                rotor = angle_rad[m] * M3508_GEAR_RATIO  # in float64, then one turn: f32 keeps counts exact
                speed = min(C620_ROTOR_SPEED_MAX_RAD_S, max(-C620_ROTOR_SPEED_MAX_RAD_S, speed_rad_s[m] * M3508_GEAR_RATIO))
                out[m] = w.encode_c620_feedback(
                    WHEEL_ESC_IDS[k], rotor % (2.0 * math.pi), speed, min(imax, max(-imax, torque_nm[m] / kt))
                )
        return out

    def receive_feedback(self, frames, angle_rad, speed_rad_s, torque_nm, true_wheel_angle_rad) -> None:
        """Decode the frames that arrived (None = nothing) into the reading arrays, in place.
        Called once per control period (the wheel odometers count the time between frames).

        The wheel angle comes from the firmware's odometer (c620::WheelOdometer: rotor
        turns counted with the reported speed, so lost frames lose no turns). Its first
        frame starts it at the true angle to the nearest count (the driver's multi-turn
        count since power-up).
        """
        w = self._w
        for m in range(4):
            f = frames[m]
            if f is not None:
                d = w.decode_cybergear_feedback(f[0], f[1])
                angle_rad[m] = d["angle_rad"]
                speed_rad_s[m] = d["speed_rad_s"]
                torque_nm[m] = d["torque_nm"]
        for k in range(2):
            f = frames[4 + k]
            odo_rad = self._odometers[k].update(f, self.period_s)
            if f is None:
                continue
            zero = self._odometer_zero_rad[k]
            if zero is None:
                start = round(true_wheel_angle_rad[k] * M3508_GEAR_RATIO / ROTOR_COUNT_RAD) * ROTOR_COUNT_RAD / M3508_GEAR_RATIO
                zero = self._odometer_zero_rad[k] = start - odo_rad
            d = w.decode_c620_feedback(f[0], f[1])
            angle_rad[4 + k] = zero + odo_rad
            speed_rad_s[4 + k] = d["output_speed_rad_s"]
            torque_nm[4 + k] = d["output_torque_nm"]

    def send_commands(self, torque_nm: list[float]) -> list[float]:
        """Motor-frame torques → CyberGear motion frames (torque only) and one C620 current
        frame → what each motor decodes (N·m, motor frame)."""
        w = self._w
        t = CYBERGEAR_TORQUE_MAX_NM
        out = [0.0] * N_MOTORS
        for m in range(4):
            can_id, data = w.encode_motion(HIP_MOTOR_IDS[m], min(t, max(-t, torque_nm[m])))
            out[m] = w.decode_cybergear_command(can_id, data)["torque_nm"]
        kt = motors.M3508_TORQUE_CONSTANT_NM_PER_A
        imax = motors.C620_MAX_CURRENT_A
        currents = [0.0] * 4
        for k in range(2):
            currents[WHEEL_ESC_IDS[k] - 1] = min(imax, max(-imax, torque_nm[4 + k] / kt))
        can_id, data = w.encode_c620_currents(1, currents)
        got = w.decode_c620_currents(can_id, data)["currents_a"]
        for k in range(2):
            out[4 + k] = got[WHEEL_ESC_IDS[k] - 1] * kt
        return out


# -- IMU ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ImuNoise:
    """IMU error model: white noise (standard deviation per sample) plus a constant bias drawn once per seed.

    Defaults are BMI088-class figures at a 500 Hz sample rate (gyro 0.014 °/s/√Hz,
    accelerometer 175 µg/√Hz over ~250 Hz bandwidth) and a small attitude error
    of the on-board estimator.
    """

    gyro_std_rad_s: float = 0.004
    gyro_bias_std_rad_s: float = 0.002
    accel_std_m_s2: float = 0.03
    accel_bias_std_m_s2: float = 0.03
    #: per-axis small-rotation noise of the reported attitude, rad
    quat_std_rad: float = 0.001
    #: per-axis constant attitude error (roll and pitch only; yaw is relative anyway), rad
    quat_bias_std_rad: float = 0.001

    @classmethod
    def off(cls) -> "ImuNoise":
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class Readings:
    """One period's sensor frame, in preallocated arrays (overwritten by every `Plant.read`).

    Motor arrays follow MOTOR_JOINTS order; `flat` holds everything contiguously
    (motor angle, velocity, torque, then quat, gyro, accel) for logging in one copy.
    """

    FLAT_LAYOUT = (
        ("motor_angle_rad", N_MOTORS),
        ("motor_velocity_rad_s", N_MOTORS),
        ("motor_torque_nm", N_MOTORS),
        ("imu_quat_wxyz", 4),
        ("imu_gyro_rad_s", 3),
        ("imu_accel_m_s2", 3),
    )
    FLAT_SIZE = sum(n for _, n in FLAT_LAYOUT)

    def __init__(self) -> None:
        self.flat = np.zeros(self.FLAT_SIZE)
        views = {}
        i = 0
        for name, n in self.FLAT_LAYOUT:
            views[name] = self.flat[i : i + n]
            i += n
        # views into `flat`: writing them fills the flat buffer
        self.motor_angle_rad: np.ndarray = views["motor_angle_rad"]
        self.motor_velocity_rad_s: np.ndarray = views["motor_velocity_rad_s"]
        self.motor_torque_nm: np.ndarray = views["motor_torque_nm"]
        self.imu_quat_wxyz: np.ndarray = views["imu_quat_wxyz"]
        self.imu_gyro_rad_s: np.ndarray = views["imu_gyro_rad_s"]
        self.imu_accel_m_s2: np.ndarray = views["imu_accel_m_s2"]
        self.imu_quat_wxyz[0] = 1.0
        self.fresh = np.ones(N_DEVICES, dtype=bool)

    def frame_kwargs(self) -> dict:
        """Keyword arguments of `wheelleg.SensorFrame` (lists: cheapest to hand to the bindings)."""
        a, v, t = self.motor_angle_rad, self.motor_velocity_rad_s, self.motor_torque_nm
        return dict(
            hip_angle_rad=a[HIPS].tolist(),
            hip_velocity_rad_s=v[HIPS].tolist(),
            hip_torque_nm=t[HIPS].tolist(),
            wheel_angle_rad=a[WHEELS].tolist(),
            wheel_velocity_rad_s=v[WHEELS].tolist(),
            wheel_torque_nm=t[WHEELS].tolist(),
            imu_quat_wxyz=self.imu_quat_wxyz.tolist(),
            imu_gyro_rad_s=self.imu_gyro_rad_s.tolist(),
            imu_accel_m_s2=self.imu_accel_m_s2.tolist(),
            fresh=self.fresh.tolist(),
        )


def _quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _small_rotation(rx: float, ry: float, rz: float):
    """Unit quaternion of the rotation vector (rx, ry, rz), rad."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), rx * s, ry * s, rz * s)


# -- the plant ----------------------------------------------------------------------------
class Plant:
    """Sensor emulation and actuator path of one simulated robot.

    Per control period: `read(data)` → Readings for the controller; `command(τ)`
    with the controller's motor-frame torques (N·m); then `actuate(data)` before
    every physics step writes the enveloped joint torques to `data.ctrl`.
    """

    # noise is drawn in blocks so the per-period cost is one slice, and the
    # sequence does not depend on how a run is split into calls
    _NOISE_BLOCK = 4096
    _NOISE_COLS = 9  # gyro 3, accel 3, attitude 3

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        noise: ImuNoise | None = None,
        quantise: bool = True,
        envelope: bool = True,
        latency_periods: int = 0,
        seed: int = 0,
        bus: str = "ideal",
        attitude: str = "ahrs",
        period_s: float = 0.002,
    ) -> None:
        if latency_periods < 0 or int(latency_periods) != latency_periods:
            raise ValueError(f"latency_periods must be a whole number >= 0, got {latency_periods!r}")
        if bus not in BUS_MODES:
            raise ValueError(f"bus must be one of {', '.join(BUS_MODES)}, got {bus!r}")
        #: "ideal": values quantised in numpy (`quantise`); "codec": every frame through the Rust codecs as bytes
        self.bus = bus
        if attitude not in ATTITUDE_SOURCES:
            raise ValueError(f"attitude must be one of {', '.join(ATTITUDE_SOURCES)}, got {attitude!r}")
        #: "ahrs": the quaternion comes from the core's Mahony filter run on the noisy gyro and
        #: accelerometer at the control period, and the gyro has its estimated bias removed — what
        #: the firmware gives the controller; "imu": an attitude sensor with small noise and bias
        self.attitude = attitude
        self.period_s = float(period_s)
        self._ahrs = None
        if attitude == "ahrs":
            import wheelleg

            self._ahrs = wheelleg.Ahrs()
        self._codec_bus = CodecBus(self.period_s) if bus == "codec" else None
        self.model = model
        self.robot = wm.Robot(model)
        self.noise = noise if noise is not None else ImuNoise.off()
        self.quantise = quantise
        self.envelope = envelope
        self.latency_periods = int(latency_periods)
        self.seed = seed
        r = self.robot
        self._qadr = np.array([r.qpos_adr(j) for j in MOTOR_JOINTS])
        self._dadr = np.array([r.dof_adr(j) for j in MOTOR_JOINTS])
        self._act = np.array([r.actuator_id(j) for j in MOTOR_JOINTS])
        self._quat_adr = self._sensor_adr("imu_quat", 4)
        self._gyro_adr = self._sensor_adr("imu_gyro", 3)
        self._acc_adr = self._sensor_adr("imu_acc", 3)
        specs = [motors.ACTUATOR_MOTORS[j] for j in MOTOR_JOINTS]
        self._peak_nm = np.array([s.peak_torque_nm for s in specs])
        self._droop = np.array([s.speed_droop_nm_per_rad_s for s in specs])
        self._no_load_rad_s = np.array([s.no_load_speed_rad_s for s in specs])
        self.readings = Readings()
        self._raw = np.zeros((3, N_MOTORS))
        self._feedback_codec = _Codec(
            # rows: angle, speed, torque; columns: hips (CyberGear u16), wheels (C620)
            lo=[[-CYBERGEAR_ANGLE_MAX_RAD] * 4 + [0.0] * 2, [-CYBERGEAR_SPEED_MAX_RAD_S] * 4 + [0.0] * 2, [-CYBERGEAR_TORQUE_MAX_NM] * 4 + [0.0] * 2],
            step=[
                [2 * CYBERGEAR_ANGLE_MAX_RAD / U16_MAX] * 4 + [ROTOR_COUNT_RAD / M3508_GEAR_RATIO] * 2,
                [2 * CYBERGEAR_SPEED_MAX_RAD_S / U16_MAX] * 4 + [RPM_TO_RAD_S / M3508_GEAR_RATIO] * 2,
                [2 * CYBERGEAR_TORQUE_MAX_NM / U16_MAX] * 4 + [C620_TORQUE_STEP_NM] * 2,
            ],
            # encoder counts truncate; everything else rounds
            offset=[[0.5] * 4 + [0.0] * 2, [0.5] * 6, [0.5] * 6],
            raw_min=[[0.0] * 4 + [-np.inf] * 2, [0.0] * 4 + [-I16_MAX - 1.0] * 2, [0.0] * 4 + [-C620_CURRENT_MAX_RAW] * 2],
            raw_max=[[U16_MAX] * 4 + [np.inf] * 2, [U16_MAX] * 4 + [I16_MAX] * 2, [U16_MAX] * 4 + [C620_CURRENT_MAX_RAW] * 2],
        )
        self._command_codec = _Codec(
            lo=[-CYBERGEAR_TORQUE_MAX_NM] * 4 + [0.0] * 2,
            step=[2 * CYBERGEAR_TORQUE_MAX_NM / U16_MAX] * 4 + [C620_TORQUE_STEP_NM] * 2,
            offset=[0.5] * 6,
            raw_min=[0.0] * 4 + [-C620_CURRENT_MAX_RAW] * 2,
            raw_max=[U16_MAX] * 4 + [C620_CURRENT_MAX_RAW] * 2,
        )
        self._dadr_list = self._dadr.tolist()
        self._peak_list = self._peak_nm.tolist()
        self._droop_list = self._droop.tolist()
        self._no_load_list = self._no_load_rad_s.tolist()
        self._applied_list = [0.0] * N_MOTORS
        #: joint-frame torque the controller asked for that is in force now (after latency), N·m
        self.joint_command_nm = np.zeros(N_MOTORS)
        #: joint-frame torque delivered at the last physics step (after the envelope), N·m
        self.joint_applied_nm = np.zeros(N_MOTORS)
        self.reset()

    def _sensor_adr(self, name: str, dim: int) -> int:
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if sid < 0 or int(self.model.sensor_dim[sid]) != dim:
            raise ValueError(f"model has no {dim}-d sensor {name!r} (docs/conventions.md names)")
        return int(self.model.sensor_adr[sid])

    def reset(self) -> None:
        """Zero the actuator path, clear the latency line, redraw the biases and the noise stream from the seed."""
        self._rng = np.random.default_rng(self.seed)
        n = self.noise
        self.gyro_bias_rad_s = self._rng.standard_normal(3) * n.gyro_bias_std_rad_s
        self.accel_bias_m_s2 = self._rng.standard_normal(3) * n.accel_bias_std_m_s2
        tilt = self._rng.standard_normal(2) * n.quat_bias_std_rad
        self._quat_bias = _small_rotation(float(tilt[0]), float(tilt[1]), 0.0)
        self._noise_scale = np.array([n.gyro_std_rad_s] * 3 + [n.accel_std_m_s2] * 3 + [n.quat_std_rad] * 3)
        self._noisy = bool(np.any(self._noise_scale > 0.0))
        self._noise_block = np.zeros((0, self._NOISE_COLS))
        self._noise_i = 0
        self._delay = [np.zeros(N_MOTORS) for _ in range(self.latency_periods)]
        if self._ahrs is not None:
            self._ahrs.reset()
        self._ahrs_elapsed_s = 0.0
        self.joint_command_nm[:] = 0.0
        self.joint_applied_nm[:] = 0.0
        self.readings.fresh[:] = True
        #: devices whose feedback has stopped (6 motors, then the IMU)
        self.offline = np.zeros(N_DEVICES, dtype=bool)
        #: motors that execute commands (False: unpowered, no torque, no frames)
        self.powered = np.ones(N_MOTORS, dtype=bool)
        #: the IMU repeats its last reading but reports it as fresh
        self.imu_stuck = False
        #: probability that a CAN frame is lost, per motor's bus (feedback and command frames)
        self.loss_probability = 0.0
        self._loss_frames = np.zeros(_FRAMES)  # per-frame loss probability this configuration
        self._loss_rng = np.random.default_rng([int(self.seed), 0x105])
        self._loss_block = np.zeros((0, _FRAMES))
        self._loss_i = 0
        self._lost = np.zeros(_FRAMES, dtype=bool)
        #: frames lost since reset: feedback (6 motors), commands (4 hips, 1 C620 frame)
        self.frames_lost = np.zeros(_FRAMES, dtype=np.int64)
        self._faulty = False
        if self._codec_bus is not None:
            self._codec_bus.reset()

    # -- sensing ---------------------------------------------------------------------------
    def read(self, data: mujoco.MjData) -> Readings:
        """Fill and return `self.readings` from the current MuJoCo state (call after mj_step1 or mj_forward)."""
        rd = self.readings
        self._ahrs_elapsed_s += self.period_s
        raw = self._raw
        np.multiply(MOTOR_SIGN, data.qpos[self._qadr], out=raw[0])
        raw[0] += MOTOR_ZERO_RAD
        np.multiply(MOTOR_SIGN, data.qvel[self._dadr], out=raw[1])
        np.multiply(MOTOR_SIGN, self.joint_applied_nm, out=raw[2])
        if not self._faulty and self._codec_bus is None:
            fb = self._feedback_codec(raw) if self.quantise else raw
            # rows angle, velocity, torque are the first 3 × 6 entries of the flat buffer
            rd.flat[: 3 * N_MOTORS] = fb.ravel()
            self._read_imu(data, rd)
            return rd
        self._draw_losses()
        received = self.powered & ~self.offline[:N_MOTORS] & ~self._lost[:N_MOTORS]
        if self._codec_bus is not None:
            bus = self._codec_bus
            angle, speed, torque = raw.tolist()
            frames = bus.feedback_frames(angle, speed, torque, received.tolist())
            a, v, t = rd.motor_angle_rad.tolist(), rd.motor_velocity_rad_s.tolist(), rd.motor_torque_nm.tolist()
            bus.receive_feedback(frames, a, v, t, angle[4:])
            rd.flat[: 3 * N_MOTORS] = a + v + t
        else:
            fb = self._feedback_codec(raw) if self.quantise else raw
            rd.motor_angle_rad[received] = fb[0, received]
            rd.motor_velocity_rad_s[received] = fb[1, received]
            rd.motor_torque_nm[received] = fb[2, received]
        rd.fresh[:N_MOTORS] = received
        imu_live = not self.offline[IMU_DEVICE]
        rd.fresh[IMU_DEVICE] = imu_live
        if imu_live and not self.imu_stuck:
            self._read_imu(data, rd)
        return rd

    def _draw_losses(self) -> None:
        """This period's lost frames (feedback now, commands at the next `command`), from the loss stream."""
        if self.loss_probability <= 0.0:
            self._lost[:] = False
            return
        if self._loss_i >= len(self._loss_block):
            self._loss_block = self._loss_rng.random((self._NOISE_BLOCK, _FRAMES))
            self._loss_i = 0
        np.less(self._loss_block[self._loss_i], self._loss_frames, out=self._lost)
        self._loss_i += 1
        self.frames_lost += self._lost

    def take_noise_rows(self, n: int) -> np.ndarray:
        """The next n IMU noise rows (n, 9), scaled, taken from the stream as n reads would take them."""
        out = np.empty((n, self._NOISE_COLS))
        i = 0
        while i < n:
            if self._noise_i >= len(self._noise_block):
                self._noise_block = self._rng.standard_normal((self._NOISE_BLOCK, self._NOISE_COLS)) * self._noise_scale
                self._noise_i = 0
            take = min(n - i, len(self._noise_block) - self._noise_i)
            out[i : i + take] = self._noise_block[self._noise_i : self._noise_i + take]
            self._noise_i += take
            i += take
        return out

    def _read_imu(self, data: mujoco.MjData, rd: Readings) -> None:
        s = data.sensordata
        qa, ga, aa = self._quat_adr, self._gyro_adr, self._acc_adr
        q = (float(s[qa]), float(s[qa + 1]), float(s[qa + 2]), float(s[qa + 3]))
        rd.imu_gyro_rad_s[:] = s[ga : ga + 3]
        rd.imu_accel_m_s2[:] = s[aa : aa + 3]
        if self._noisy:
            if self._noise_i >= len(self._noise_block):
                self._noise_block = self._rng.standard_normal((self._NOISE_BLOCK, self._NOISE_COLS)) * self._noise_scale
                self._noise_i = 0
            w = self._noise_block[self._noise_i]
            self._noise_i += 1
            rd.imu_gyro_rad_s += self.gyro_bias_rad_s + w[0:3]
            rd.imu_accel_m_s2 += self.accel_bias_m_s2 + w[3:6]
            # error rotation in the body frame: q_meas = q_true ⊗ bias ⊗ noise
            q = _quat_mul(_quat_mul(q, self._quat_bias), _small_rotation(float(w[6]), float(w[7]), float(w[8])))
        elif self._quat_bias[0] != 1.0:
            q = _quat_mul(q, self._quat_bias)
        if self._ahrs is not None:
            gyro, accel = rd.imu_gyro_rad_s.tolist(), rd.imu_accel_m_s2.tolist()
            # the time since the filter's last sample: a long IMU outage is a gap it restarts after
            q = self._ahrs.update(gyro, accel, self._ahrs_elapsed_s)
            self._ahrs_elapsed_s = 0.0
            rd.imu_gyro_rad_s -= self._ahrs.gyro_bias_rad_s
        rd.imu_quat_wxyz[:] = q

    def settle_attitude(self, data: mujoco.MjData) -> None:
        """Start the attitude filter where a robot that has been powered and still for a
        while would have it: at the true attitude, tilted by the IMU's mounting bias."""
        if self._ahrs is None:
            return
        import wheelleg

        s, qa = data.sensordata, self._quat_adr
        q = (float(s[qa]), float(s[qa + 1]), float(s[qa + 2]), float(s[qa + 3]))
        # already converged: no warm-up now (its high gain would chase the first accelerations)
        self._ahrs = wheelleg.Ahrs(quat_wxyz=list(_quat_mul(q, self._quat_bias)), settled=True)
        # as if its last sample were one period before the first read (`read` adds the period)
        self._ahrs_elapsed_s = 0.0

    def set_offline(self, device: int, offline: bool = True) -> None:
        """Stop (or resume) a device's feedback: its readings are held and `fresh[device]` is False."""
        if not 0 <= device < N_DEVICES:
            raise ValueError(f"device index must be in 0..{N_DEVICES - 1}, got {device}")
        self.offline[device] = offline
        self._update_faulty()

    def set_powered(self, motor: int, powered: bool = True) -> None:
        """Power a motor down (no torque, no feedback frames) or up again (executes the next command it receives)."""
        if not 0 <= motor < N_MOTORS:
            raise ValueError(f"motor index must be in 0..{N_MOTORS - 1}, got {motor}")
        self.powered[motor] = powered
        if not powered:
            self.joint_command_nm[motor] = 0.0
        self._update_faulty()

    def set_imu_stuck(self, stuck: bool = True) -> None:
        """The IMU repeats its last reading (attitude, gyro, accelerometer) but still reports it as fresh."""
        self.imu_stuck = bool(stuck)
        self._update_faulty()

    def set_can_loss(self, probability: float, bus: str = "both") -> None:
        """Lose each CAN frame (feedback and command, both directions) on `bus` ("can1": wheels,
        "can2": hips, "both") independently with `probability` (0..1), from the seeded loss stream;
        frames on the other bus are not lost."""
        if not 0.0 <= probability <= 1.0:
            raise ValueError(f"loss probability must be in [0, 1], got {probability!r}")
        if bus not in CAN_BUSES:
            raise ValueError(f"bus must be one of {', '.join(CAN_BUSES)}, got {bus!r}")
        on = np.r_[_FB_BUS, _CMD_BUS]
        mask = np.ones(_FRAMES, dtype=bool) if bus == "both" else on == int(bus[-1])
        self.loss_probability = float(probability)
        self._loss_frames = np.where(mask, self.loss_probability, 0.0)
        self._update_faulty()

    def _update_faulty(self) -> None:
        self._faulty = bool(self.offline.any() or not self.powered.all() or self.imu_stuck or self.loss_probability > 0.0)
        if not self._faulty:
            self.readings.fresh[:] = True
            self._lost[:] = False

    # -- actuation -------------------------------------------------------------------------
    def command(self, torque_cmd_nm) -> None:
        """Take the controller's motor-frame torques (N·m, MOTOR_JOINTS order); they act `latency_periods` later."""
        tau = np.asarray(torque_cmd_nm, dtype=float).reshape(N_MOTORS)
        if not np.isfinite(tau).all():
            # non-finite commands never reach the model (a real driver would reject the frame)
            tau = np.where(np.isfinite(tau), tau, 0.0)
        if self._codec_bus is not None:
            tau = np.array(self._codec_bus.send_commands(tau.tolist()))
        elif self.quantise:
            tau = self._command_codec(tau)
        joint = MOTOR_SIGN * tau
        if self._faulty:
            # a lost frame never arrives: NaN marks "keep the last received command"
            lost = self._lost
            if lost[6:].any():
                joint[np.r_[lost[6:10], lost[10], lost[10]]] = np.nan
        if self._delay:
            self._delay.append(joint)
            joint = self._delay.pop(0)
        if self._faulty or self._delay:
            # (the delay line may still hold lost frames after the loss was switched off)
            joint = np.where(np.isnan(joint), self.joint_command_nm, joint)
            joint[~self.powered] = 0.0
        self.joint_command_nm[:] = joint

    def actuate(self, data: mujoco.MjData) -> None:
        """Write the joint torques in force, limited by each motor's torque–speed envelope, to `data.ctrl`."""
        if not self.envelope:
            self.joint_applied_nm[:] = self.joint_command_nm
            data.ctrl[self._act] = self.joint_applied_nm
            return
        # MotorSpec.limit per motor; six scalars are ~3x faster in plain Python than in numpy
        qvel = data.qvel
        out = self._applied_list
        for i, tau in enumerate(self.joint_command_nm.tolist()):
            w = qvel[self._dadr_list[i]]
            cap = self._peak_list[i]
            if tau * w > 0.0:  # motoring: the voltage limit line
                line = self._droop_list[i] * (self._no_load_list[i] - abs(w))
                cap = 0.0 if line < 0.0 else min(line, cap)
            out[i] = cap if tau > cap else (-cap if tau < -cap else tau)
        self.joint_applied_nm[:] = out
        data.ctrl[self._act] = self.joint_applied_nm
