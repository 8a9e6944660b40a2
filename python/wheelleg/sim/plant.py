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
- the motors' torque–speed envelopes (wheelleg.motors) at every physics step.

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
    ) -> None:
        if latency_periods < 0 or int(latency_periods) != latency_periods:
            raise ValueError(f"latency_periods must be a whole number >= 0, got {latency_periods!r}")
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
        self.joint_command_nm[:] = 0.0
        self.joint_applied_nm[:] = 0.0
        self.readings.fresh[:] = True
        self.offline = np.zeros(N_DEVICES, dtype=bool)
        self._any_offline = False

    # -- sensing ---------------------------------------------------------------------------
    def read(self, data: mujoco.MjData) -> Readings:
        """Fill and return `self.readings` from the current MuJoCo state (call after mj_step1 or mj_forward)."""
        rd = self.readings
        raw = self._raw
        np.multiply(MOTOR_SIGN, data.qpos[self._qadr], out=raw[0])
        raw[0] += MOTOR_ZERO_RAD
        np.multiply(MOTOR_SIGN, data.qvel[self._dadr], out=raw[1])
        np.multiply(MOTOR_SIGN, self.joint_applied_nm, out=raw[2])
        fb = self._feedback_codec(raw) if self.quantise else raw
        if not self._any_offline:
            # rows angle, velocity, torque are the first 3 × 6 entries of the flat buffer
            rd.flat[: 3 * N_MOTORS] = fb.ravel()
            self._read_imu(data, rd)
            return rd
        live = ~self.offline
        m = live[:N_MOTORS]
        rd.motor_angle_rad[m] = fb[0, m]
        rd.motor_velocity_rad_s[m] = fb[1, m]
        rd.motor_torque_nm[m] = fb[2, m]
        rd.fresh[:] = live
        if live[IMU_DEVICE]:
            self._read_imu(data, rd)
        return rd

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
        rd.imu_quat_wxyz[:] = q

    def set_offline(self, device: int, offline: bool = True) -> None:
        """Stop (or resume) a device's feedback: its readings are held and `fresh[device]` is False."""
        if not 0 <= device < N_DEVICES:
            raise ValueError(f"device index must be in 0..{N_DEVICES - 1}, got {device}")
        self.offline[device] = offline
        self._any_offline = bool(self.offline.any())
        if not self._any_offline:
            self.readings.fresh[:] = True

    # -- actuation -------------------------------------------------------------------------
    def command(self, torque_cmd_nm) -> None:
        """Take the controller's motor-frame torques (N·m, MOTOR_JOINTS order); they act `latency_periods` later."""
        tau = np.asarray(torque_cmd_nm, dtype=float).reshape(N_MOTORS)
        if not np.isfinite(tau).all():
            # non-finite commands never reach the model (a real driver would reject the frame)
            tau = np.where(np.isfinite(tau), tau, 0.0)
        if self.quantise:
            tau = self._command_codec(tau)
        joint = MOTOR_SIGN * tau
        if self._delay:
            self._delay.append(joint)
            joint = self._delay.pop(0)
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
