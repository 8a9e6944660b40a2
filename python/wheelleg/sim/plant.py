"""The robot's hardware as the controller sees it: its layouts and the seeded random streams.

The emulated robot itself — sensor readings in each motor's frame with the CyberGear /
C620 quantisation, the IMU and the on-board AHRS, command latency, the motors'
torque–speed envelopes, the codec-routed CAN bus with frame loss, device faults, the
DT7 remote link, disturbances and truth — is written once, in Rust (rust/sil, crate
wheelleg-sil), and reached as `wheelleg._native.Plant`; see `wheelleg.sim.Simulation`
and docs/conventions.md. The layouts below are the Rust ones, by name.

What stays here is what numpy does: the IMU noise model's figures (`ImuNoise`) and the
seeded streams the plant draws from (`RandomStreams`: biases once per seed, then noise,
CAN-loss, IMU bias random-walk and timing-jitter draws in blocks, so a run's sequence does not depend on
how it is split). The imperfection models' figures are `wheelleg.sim.plant_model.PlantModel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from wheelleg import _native


def _version(v: int) -> str:
    return f"{v // 1_000_000}.{v // 1000 % 1000}.{v % 1000}"


if mujoco.mj_version() != _native.MUJOCO_VERSION_HEADER:
    raise ImportError(
        f"the mujoco package loaded MuJoCo {_version(mujoco.mj_version())}, but the plant's bindings "
        f"(rust/sil/src/mujoco_sys.rs) were generated from the headers of MuJoCo {_version(_native.MUJOCO_VERSION_HEADER)}: "
        "install that mujoco version or regenerate them with `bash scripts/gen_mujoco_bindings.sh`"
    )

#: MJCF joints (and actuators) of the motors, in the order of every motor array.
MOTOR_JOINTS: tuple[str, ...] = tuple(_native.MOTOR_JOINTS)
#: Motor-frame sign per motor (reading = sign·q + zero, τ_joint = sign·τ_command).
MOTOR_SIGN = np.array(_native.MOTOR_SIGN)
#: Motor-frame reading at q = 0 per motor, rad.
MOTOR_ZERO_RAD = np.array(_native.MOTOR_ZERO_RAD)
N_MOTORS = len(MOTOR_JOINTS)
#: Devices with a freshness flag: the six motors, then the IMU.
N_DEVICES = N_MOTORS + 1
IMU_DEVICE = N_MOTORS
#: CAN buses a loss can be set on: "can1" (wheels), "can2" (hips) or both.
CAN_BUSES = ("can1", "can2", "both")
#: Where the IMU quaternion comes from: the on-board AHRS, or an attitude sensor with small noise and bias.
ATTITUDE_SOURCES = ("ahrs", "imu")
#: "ideal": readings and commands quantised to the bus fields; "codec": every frame through the core's codecs as bytes.
BUS_MODES = ("ideal", "codec")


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
    def off(cls) -> ImuNoise:
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class RandomStreams:
    """The plant's seeded draws: IMU biases (at construction), then IMU noise rows, CAN-loss
    uniforms and IMU bias random-walk steps served a block at a time (`wheelleg._native.Plant`
    asks for them). The walk has its own generator: switching it on changes no other draw.

    walk_per_sqrt_s: random-walk intensity of the gyro (rad/s/√s) and accelerometer (m/s²/√s)
    biases; period_s: the sample period the walk's steps are scaled to (σ·√period_s)."""

    BLOCK_ROWS = 4096

    def __init__(self, seed: int, noise: ImuNoise, walk_per_sqrt_s: tuple[float, float] = (0.0, 0.0), period_s: float = 0.0) -> None:
        self._rng = np.random.default_rng(seed)
        gyro = self._rng.standard_normal(3) * noise.gyro_bias_std_rad_s
        accel = self._rng.standard_normal(3) * noise.accel_bias_std_m_s2
        tilt = self._rng.standard_normal(2) * noise.quat_bias_std_rad
        #: gyro bias (3) rad/s, accelerometer bias (3) m/s², attitude tilt (roll, pitch) rad
        self.biases: list[float] = [*gyro.tolist(), *accel.tolist(), *tilt.tolist()]
        n = noise
        self._scale = np.array([n.gyro_std_rad_s] * 3 + [n.accel_std_m_s2] * 3 + [n.quat_std_rad] * 3)
        #: whether any noise is drawn at all
        self.noisy = bool(np.any(self._scale > 0.0))
        self._loss_rng = np.random.default_rng([int(seed), 0x105])
        self._walk_rng = np.random.default_rng([int(seed), 0x107])
        self._timing_rng = np.random.default_rng([int(seed), 0x109])
        g, a = walk_per_sqrt_s
        self._walk_scale = np.array([g] * 3 + [a] * 3) * np.sqrt(period_s)

    def imu_noise_block(self) -> np.ndarray:
        """(BLOCK_ROWS, 9) scaled noise: gyro, accelerometer, attitude rotation vector."""
        return self._rng.standard_normal((self.BLOCK_ROWS, _native.IMU_NOISE_COLS)) * self._scale

    def loss_block(self) -> np.ndarray:
        """(BLOCK_ROWS, CAN_FRAMES) uniforms in [0, 1): one per CAN frame of a period."""
        return self._loss_rng.random((self.BLOCK_ROWS, _native.CAN_FRAMES))

    def timing_block(self) -> np.ndarray:
        """(BLOCK_ROWS, TIMING_COLS) uniforms in [0, 1): control and IMU sample jitter per period."""
        return self._timing_rng.random((self.BLOCK_ROWS, _native.TIMING_COLS))

    def imu_walk_block(self) -> np.ndarray:
        """(BLOCK_ROWS, 6) random-walk steps of the gyro (3) and accelerometer (3) biases per sample."""
        return self._walk_rng.standard_normal((self.BLOCK_ROWS, _native.IMU_WALK_COLS)) * self._walk_scale
