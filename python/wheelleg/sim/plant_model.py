"""The plant's actuator, sensor and timing imperfections (issue #15): `PlantModel`.

Every model is off by default (`PlantModel()` is the ideal plant of before, bit for bit);
a scenario's ``[plant]`` table and `Simulation(plant=...)` switch them on. The models run in
the Rust plant (rust/sil: actuator.rs, imu.rs, plant.rs); their random streams are numpy's
(`wheelleg.sim.plant.RandomStreams`). Sources and typical values: models/README.md.

========================  =======  ===============================================================
key                       default  meaning
========================  =======  ===============================================================
hip_current_tau_s         0.0      time constant of each hip motor's closed current (torque) loop,
wheel_current_tau_s                s; the applied torque follows the command as a first-order lag
                                   integrated over each physics step (0: at once)
hip_strength              1.0      applied torque per commanded torque (real over nominal torque
wheel_strength                     constant, "motor strength"); scales the envelope too
hip_torque_reading_gain   1.0      reported torque = gain · applied + offset (motor frame): the
hip_torque_reading_       0.0      CyberGear's torque feedback is an estimate from its q-axis
offset_nm                          current; wheel_torque_reading_gain / _offset_nm for the C620
latency_s                 none     command latency as a time, s: a command sent at t_k acts from
                                   the first physics step starting at or after t_k + latency_s
                                   (resolution: the physics timestep); replaces latency_periods
hip_encoder_offset_rad    [0]*4    hip encoder zero errors (reported − true angle, motor frame),
                                   rad, in MOTOR_JOINTS order
imu_misalignment_rad      [0]*3    rotation of the IMU against the body (rotation vector), rad:
                                   gyro, accelerometer and attitude are those of the rotated sensor
gyro_scale_error          0.0      gyro reading = (1 + e) · rate
accel_scale_error         0.0      accelerometer reading = (1 + e) · specific force
gyro_bias_walk_rad_s_     0.0      gyro bias random walk, rad/s per √s (bias instability's
sqrt_s                             drift), on top of the constant bias
accel_bias_walk_m_s2_     0.0      accelerometer bias random walk, m/s² per √s
sqrt_s
battery_voltage_scale     1.0      bus voltage over the motors' rated voltage (24 V): the
                                   envelopes' no-load speed scales with it (back-EMF line), peak
                                   torque and slope stay
========================  =======  ===============================================================
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

#: hips are motors 0..4, wheels 4..6 (MOTOR_JOINTS order)
N_HIPS = 4
N_WHEELS = 2


class PlantModelError(ValueError):
    """A bad plant-model key or value; `key` and `value` name them."""

    def __init__(self, key: str, msg: str, value: Any = None):
        self.key, self.value, self.msg = key, value, msg
        got = "" if value is None else f" (got {value!r})"
        super().__init__(f"{key}: {msg}{got}")


@dataclass(frozen=True)
class Rule:
    """A key's sane range (outside it a value is a typo, not a robot) and its one-line meaning."""

    lo: float
    hi: float
    doc: str
    length: int = 0  # > 0: a list of that many numbers
    optional: bool = False  # None allowed (latency_s: whole periods instead)


#: Every PlantModel key: range, meaning (units in the name).
RULES: dict[str, Rule] = {
    "hip_current_tau_s": Rule(0.0, 0.01, "hip current loop time constant, s"),
    "wheel_current_tau_s": Rule(0.0, 0.01, "wheel current loop time constant, s"),
    "hip_strength": Rule(0.5, 1.5, "hip applied per commanded torque"),
    "wheel_strength": Rule(0.5, 1.5, "wheel applied per commanded torque"),
    "hip_torque_reading_gain": Rule(0.5, 1.5, "hip reported per applied torque"),
    "hip_torque_reading_offset_nm": Rule(-2.0, 2.0, "hip torque reading offset, N·m"),
    "wheel_torque_reading_gain": Rule(0.5, 1.5, "wheel reported per applied torque"),
    "wheel_torque_reading_offset_nm": Rule(-2.0, 2.0, "wheel torque reading offset, N·m"),
    "latency_s": Rule(0.0, 0.05, "command latency as a time, s (replaces latency_periods)", optional=True),
    "hip_encoder_offset_rad": Rule(-0.2, 0.2, "hip encoder zero errors, rad (4, MOTOR_JOINTS order)", length=N_HIPS),
    "imu_misalignment_rad": Rule(-0.2, 0.2, "IMU mounting rotation (rotation vector x, y, z), rad", length=3),
    "gyro_scale_error": Rule(-0.2, 0.2, "gyro scale error (reading = (1 + e)·rate)"),
    "accel_scale_error": Rule(-0.2, 0.2, "accelerometer scale error"),
    "gyro_bias_walk_rad_s_sqrt_s": Rule(0.0, 0.1, "gyro bias random walk, rad/s per √s"),
    "accel_bias_walk_m_s2_sqrt_s": Rule(0.0, 1.0, "accelerometer bias random walk, m/s² per √s"),
    "battery_voltage_scale": Rule(0.5, 1.25, "bus voltage / the motors' rated voltage"),
}


def check_model_value(key: str, value: Any) -> Any:
    """One PlantModel value, checked (PlantModelError names the key and the value)."""
    rule = RULES.get(key)
    if rule is None:
        raise PlantModelError(key, f"unknown plant model key; allowed: {', '.join(RULES)}", value)
    if value is None and rule.optional:
        return None
    if rule.length:
        if not isinstance(value, (list, tuple)) or len(value) != rule.length:
            raise PlantModelError(key, f"must be a list of {rule.length} numbers", value)
        return tuple(_number(f"{key}[{i}]", v, rule) for i, v in enumerate(value))
    return _number(key, value, rule)


def _number(key: str, value: Any, rule: Rule) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise PlantModelError(key, "must be a finite number", value)
    if not rule.lo <= value <= rule.hi:
        raise PlantModelError(key, f"must lie in [{rule.lo:g}, {rule.hi:g}] ({rule.doc})", value)
    return float(value)


@dataclass(frozen=True)
class PlantModel:
    """The plant's imperfections (keys: module docstring). Validated on construction (PlantModelError)."""

    hip_current_tau_s: float = 0.0
    wheel_current_tau_s: float = 0.0
    hip_strength: float = 1.0
    wheel_strength: float = 1.0
    hip_torque_reading_gain: float = 1.0
    hip_torque_reading_offset_nm: float = 0.0
    wheel_torque_reading_gain: float = 1.0
    wheel_torque_reading_offset_nm: float = 0.0
    latency_s: float | None = None
    hip_encoder_offset_rad: tuple[float, ...] = (0.0,) * N_HIPS
    imu_misalignment_rad: tuple[float, ...] = (0.0, 0.0, 0.0)
    gyro_scale_error: float = 0.0
    accel_scale_error: float = 0.0
    gyro_bias_walk_rad_s_sqrt_s: float = 0.0
    accel_bias_walk_m_s2_sqrt_s: float = 0.0
    battery_voltage_scale: float = 1.0

    def __post_init__(self) -> None:
        for key in RULES:
            object.__setattr__(self, key, check_model_value(key, getattr(self, key)))

    @classmethod
    def from_dict(cls, table: dict[str, Any]) -> PlantModel:
        """From a dict of keys: every key checked (PlantModelError names the key and the value)."""
        for k, v in table.items():
            if k not in RULES:
                check_model_value(k, v)  # raises: unknown key
        return cls(**table)

    def to_dict(self) -> dict[str, Any]:
        """The keys that differ from the ideal plant."""
        ideal = PlantModel()
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if getattr(self, f.name) != getattr(ideal, f.name)}

    @property
    def ideal(self) -> bool:
        return self == PlantModel()

    @property
    def bias_walk(self) -> bool:
        return self.gyro_bias_walk_rad_s_sqrt_s > 0.0 or self.accel_bias_walk_m_s2_sqrt_s > 0.0

    def latency_steps(self, timestep_s: float) -> int | None:
        """latency_s in whole physics steps, rounded up (a command acts at the first step after it elapsed)."""
        if self.latency_s is None:
            return None
        return max(0, math.ceil(self.latency_s / timestep_s - 1e-9))

    def config(self, timestep_s: float) -> dict[str, Any]:
        """The keys of the Rust plant's config (wheelleg._native.Plant) for these models."""
        hip = [self.hip_current_tau_s, self.hip_strength, self.hip_torque_reading_gain, self.hip_torque_reading_offset_nm]
        wheel = [self.wheel_current_tau_s, self.wheel_strength, self.wheel_torque_reading_gain, self.wheel_torque_reading_offset_nm]
        rows = [[*hip, off] for off in self.hip_encoder_offset_rad] + [[*wheel, 0.0]] * N_WHEELS
        return {
            "motor_models": rows,
            "latency_steps": self.latency_steps(timestep_s),
            "imu_misalignment_rad": list(self.imu_misalignment_rad),
            "gyro_scale_error": self.gyro_scale_error,
            "accel_scale_error": self.accel_scale_error,
            "imu_bias_walk": self.bias_walk,
            "voltage_scale": self.battery_voltage_scale,
        }


def as_plant_model(plant: PlantModel | dict[str, Any] | None) -> PlantModel:
    """Simulation's `plant` argument as a PlantModel (None: the ideal plant)."""
    if plant is None:
        return PlantModel()
    if isinstance(plant, PlantModel):
        return plant
    if isinstance(plant, dict):
        return PlantModel.from_dict(plant)
    raise PlantModelError("plant", "must be a PlantModel, a dict of its keys, or None", plant)
