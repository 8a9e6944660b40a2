"""The plant's actuator, sensor and timing imperfections (issue #15): `PlantModel`.

`PlantModel()` is the ideal plant of before, bit for bit; `PlantModel.typical()` (preset
``"typical"``, `TYPICAL`) holds the typical values of the real parts, and every shipped
scenario runs on it unless its ``[plant]`` table says ``preset = "ideal"``; further keys of the
table override the preset's. `Simulation(plant=...)` takes a PlantModel, a preset's name, or a
dict of keys read as a [plant] table is (its ``preset``, default "typical", with the other keys
over it); None is the typical plant too, ``plant="ideal"`` the plant without imperfections.
The models run in the Rust plant (rust/sil: actuator.rs, battery.rs, thermal.rs, timing.rs,
imu.rs, plant.rs); their random streams are numpy's (`wheelleg.sim.plant.RandomStreams`). Sources and typical values: models/README.md.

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
                                   torque and slope stay (a fixed voltage; see battery_open_...)
battery_open_circuit_v    none     the battery model: the pack's open-circuit voltage at the start,
                                   V (sets its state of charge on a 6S Li-ion curve); the bus sags
                                   by battery_resistance_ohm × the motors' summed current, and the
                                   envelopes follow the bus; not with battery_voltage_scale ≠ 1
battery_resistance_ohm    0.06     internal resistance of the pack and its wiring, Ω
battery_capacity_ah       4.5      capacity, A·h (the charge drains with the current)
battery_cells             6        cells in series
hip_resistance_ohm        0.45     CyberGear winding (line) resistance, Ω (copper loss: battery
                                   current and heating)
hip_torque_constant_      0.87     CyberGear torque constant at the output, N·m/A (the current of
nm_per_a                           a torque)
wheel_resistance_ohm      0.194    M3508 winding resistance, Ω (the wheel's torque constant is the
                                   C620 codec's, wheelleg.motors)
hip_winding_start_c       none     the hips' thermal model (winding and housing, fitted to the
                                   CyberGear overload curve): temperature at the start, °C; the
                                   temperature rides in the feedback frame and at 80 °C the motor
                                   raises its over-temperature fault and stops driving (latched)
wheel_winding_start_c     none     the wheels' thermal model (M3508 winding and housing, holding
                                   its 10 A continuous rating at 125 °C): temperature at the
                                   start, °C; in the C620 feedback frame, and at 125 °C the C620
                                   cuts the motor's current (latched)
ambient_temperature_c     25.0     ambient temperature the motors cool to, °C
hip_backlash_rad          0.0      hip gearbox backlash, total play, rad: a dead band between the
                                   motor (and its encoder) and the joint
control_jitter_s          0.0      the command leaves uniformly within [0, this) after the tick, s
imu_sample_jitter_s       0.0      the IMU sample is uniformly within [0, this) older than the
                                   tick, s (linear between the two ticks' samples)
can_timing                false    the CAN frames serialised at 1 Mbit/s (worst-case stuffing, the
                                   core's protocol::bus_load): a command acts after its frame's end,
                                   a reply that misses the next tick is not fresh there, past
                                   capacity frames drop; Log plant_can_load, Plant.bus_load
can_expected_stuffing     false    frame lengths with the stuff bits expected of random data (one
                                   per 30 stuffed bits: 114 / 135 bits standard / extended) instead
                                   of the worst case (135 / 160; the typical and typical-worst)
can_hip_divider           none     each hip commanded (and answering) every this many periods on
                                   CAN2; none: the firmware's schedule for the control rate (core
                                   protocol::bus_load ChassisBuses::scheduled: 1 at 500 Hz, 2 at
                                   1 kHz, the hips taking turns); 1: every hip every period
========================  =======  ===============================================================

The state of the modelled parts is in the Log as ``plant_*`` columns (`PLANT_COLUMNS`: battery
voltage, current and state of charge, each motor's current, the hips' temperature and
over-temperature fault, the measured CAN load, the wheels' temperature and over-temperature
cut-off), NaN where a model is off.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from wheelleg.robot_params import NO_VALUE, ParamError, Spec
from wheelleg.robot_params import check_value as check_key

#: hips are motors 0..4, wheels 4..6 (MOTOR_JOINTS order)
N_HIPS = 4
N_WHEELS = 2


#: What a PlantModel's errors name as their source when no file holds the keys (a scenario's or
#: a campaign's loader names its file instead).
SOURCE = "PlantModel"


class PlantModelError(ParamError):
    """A bad plant-model key or value; `key`, `value` and `msg` (what is valid) name them."""

    def __init__(self, key: str, msg: str, value: Any = None, path: str = SOURCE):
        super().__init__(path, key, NO_VALUE if value is None else value, msg)
        self.value, self.msg = value, msg


def Rule(lo: float, hi: float, doc: str, length: int = 0, optional: bool = False, boolean: bool = False) -> Spec:  # noqa: N802
    """A key's sane range (outside it a value is a typo, not a robot) and its one-line meaning, as
    the project's one key checker's Spec (wheelleg.robot_params): `length` > 0 a list of that
    many numbers, `optional` None allowed (latency_s: whole periods instead), `boolean` true/false."""
    if boolean:
        return Spec("bool", doc=doc)
    if length:
        return Spec("floats", lo, hi, length=length, doc=doc, optional=optional)
    return Spec(lo=lo, hi=hi, doc=doc, optional=optional)


#: Every PlantModel key: range, meaning (units in the name).
RULES: dict[str, Spec] = {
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
    "battery_open_circuit_v": Rule(18.0, 25.2, "battery open-circuit voltage at the start, V (6S: 19.8–25.2)", optional=True),
    "battery_resistance_ohm": Rule(0.0, 1.0, "battery internal resistance, Ω"),
    "battery_capacity_ah": Rule(0.1, 50.0, "battery capacity, A·h"),
    "battery_cells": Rule(6.0, 6.0, "cells in series (the 6S curve of rust/sil/src/battery.rs)"),
    "hip_resistance_ohm": Rule(0.1, 2.0, "hip winding resistance, Ω"),
    "hip_torque_constant_nm_per_a": Rule(0.3, 2.0, "hip torque constant at the output, N·m/A"),
    "wheel_resistance_ohm": Rule(0.01, 2.0, "wheel winding resistance, Ω"),
    "hip_winding_start_c": Rule(-20.0, 80.0, "hip winding temperature at the start, °C (the thermal model)", optional=True),
    "wheel_winding_start_c": Rule(-20.0, 125.0, "wheel winding temperature at the start, °C (the thermal model)", optional=True),
    "ambient_temperature_c": Rule(-20.0, 50.0, "ambient temperature, °C"),
    "hip_backlash_rad": Rule(0.0, 0.05, "hip gearbox backlash (total play), rad"),
    "control_jitter_s": Rule(0.0, 0.002, "control-period jitter (command send delay), s"),
    "imu_sample_jitter_s": Rule(0.0, 0.002, "IMU sample-time jitter (sample age), s"),
    "can_timing": Rule(0.0, 1.0, "CAN frames serialised at the bus bit rate (true/false)", boolean=True),
    "can_expected_stuffing": Rule(0.0, 1.0, "CAN frames with the expected, not the worst-case, stuff bits (true/false)", boolean=True),
    "can_hip_divider": Spec("int", lo=1, hi=N_HIPS, optional=True, doc="hips commanded every this many periods (none: the firmware's)"),
}

#: The motors' rated voltage, V: their envelopes in models/params.toml hold there (CyberGear
#: manual: 24 V rated; the M3508 is rated at 24 V too).
MOTOR_RATED_V = 24.0


def check_model_value(key: str, value: Any) -> Any:
    """One PlantModel value, checked (PlantModelError, a ParamError, names the key, the value and
    the valid range); lists come back as tuples."""
    rule = RULES.get(key)
    if rule is None:
        raise PlantModelError(key, f"unknown plant model key; allowed: {', '.join(RULES)}", value)
    try:
        return check_key(SOURCE, key, value, rule)
    except ParamError as e:
        raise PlantModelError(e.key, e.valid, e.value) from None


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
    battery_open_circuit_v: float | None = None
    battery_resistance_ohm: float = 0.06
    battery_capacity_ah: float = 4.5
    battery_cells: float = 6.0
    hip_resistance_ohm: float = 0.45
    hip_torque_constant_nm_per_a: float = 0.87
    wheel_resistance_ohm: float = 0.194
    hip_winding_start_c: float | None = None
    wheel_winding_start_c: float | None = None
    ambient_temperature_c: float = 25.0
    hip_backlash_rad: float = 0.0
    control_jitter_s: float = 0.0
    imu_sample_jitter_s: float = 0.0
    can_timing: bool = False
    can_expected_stuffing: bool = False
    can_hip_divider: int | None = None

    def __post_init__(self) -> None:
        for key in RULES:
            object.__setattr__(self, key, check_model_value(key, getattr(self, key)))
        if self.battery_open_circuit_v is not None and self.battery_voltage_scale != 1.0:
            raise PlantModelError(
                "battery_voltage_scale",
                "the battery model (battery_open_circuit_v) sets the bus voltage; keep 1.0",
                self.battery_voltage_scale,
            )

    @classmethod
    def typical(cls) -> PlantModel:
        """The typical values of the real parts (models/README.md states each and its source)."""
        return cls(**TYPICAL)

    @classmethod
    def preset(cls, name: str) -> PlantModel:
        """A named plant: "ideal" (today's, no model) or "typical" (PlantModelError otherwise)."""
        if name not in PRESETS:
            raise PlantModelError("preset", f"must be one of {', '.join(PRESETS)}", name)
        return cls(**PRESETS[name])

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

    def config(self, wheel_torque_constant_nm_per_a: float, rotor_inertia_kgm2: list[float]) -> dict[str, Any]:
        """The keys of the Rust plant's config (wheelleg._native.Plant) for these models; the wheels'
        torque constant (the C620 codec's) and each motor's rotor inertia at the output (the joint's
        armature in the compiled model) come from the caller."""
        hip = [self.hip_current_tau_s, self.hip_strength, self.hip_torque_reading_gain, self.hip_torque_reading_offset_nm]
        wheel = [self.wheel_current_tau_s, self.wheel_strength, self.wheel_torque_reading_gain, self.wheel_torque_reading_offset_nm]
        rows = [[*hip, off, self.hip_backlash_rad] for off in self.hip_encoder_offset_rad] + [[*wheel, 0.0, 0.0]] * N_WHEELS
        electric = [[self.hip_torque_constant_nm_per_a, self.hip_resistance_ohm]] * N_HIPS
        electric += [[wheel_torque_constant_nm_per_a, self.wheel_resistance_ohm]] * N_WHEELS
        battery = None
        if self.battery_open_circuit_v is not None:
            battery = [
                self.battery_cells,
                self.battery_open_circuit_v,
                self.battery_resistance_ohm,
                self.battery_capacity_ah,
                MOTOR_RATED_V,
            ]

        def thermal(start_c: float | None) -> list[float] | None:
            return None if start_c is None else [start_c, self.ambient_temperature_c]

        return {
            "motor_models": rows,
            "motor_constants": [[*e, j] for e, j in zip(electric, rotor_inertia_kgm2)],
            "latency_s": self.latency_s,
            "imu_misalignment_rad": list(self.imu_misalignment_rad),
            "gyro_scale_error": self.gyro_scale_error,
            "accel_scale_error": self.accel_scale_error,
            "imu_bias_walk": self.bias_walk,
            "voltage_scale": self.battery_voltage_scale,
            "battery": battery,
            "hip_thermal": thermal(self.hip_winding_start_c),
            "wheel_thermal": thermal(self.wheel_winding_start_c),
            "control_jitter_s": self.control_jitter_s,
            "imu_jitter_s": self.imu_sample_jitter_s,
            "can_timing": self.can_timing,
            "can_expected_stuffing": self.can_expected_stuffing,
            "can_hip_divider": self.can_hip_divider,
        }

    @property
    def jittery(self) -> bool:
        return self.control_jitter_s > 0.0 or self.imu_sample_jitter_s > 0.0


#: The typical values of the real parts (models/README.md: each value, its assumption and source).
TYPICAL: dict[str, Any] = {
    "hip_current_tau_s": 0.00016,  # a 1 kHz current loop (CyberGear L/R 0.4–0.75 ms)
    "wheel_current_tau_s": 0.00016,
    "hip_torque_reading_gain": 0.96,  # the torque estimate from the q-axis current, k_t ±10 %
    "hip_torque_reading_offset_nm": 0.03,
    "wheel_torque_reading_gain": 0.98,
    "latency_s": 0.001,  # the feedback's age at the tick and the firmware's compute; the bus adds its frames
    "hip_encoder_offset_rad": (0.005, -0.004, -0.003, 0.006),  # zero set by hand at the stop, ~0.3°
    "imu_misalignment_rad": (0.003, 0.005, 0.002),  # board mounting, ~0.3°
    "gyro_scale_error": 0.004,
    "accel_scale_error": 0.002,
    "gyro_bias_walk_rad_s_sqrt_s": 3e-4,
    "accel_bias_walk_m_s2_sqrt_s": 3e-3,
    "battery_open_circuit_v": 24.0,  # a 6S pack at 80 % charge
    "hip_winding_start_c": 25.0,
    "wheel_winding_start_c": 25.0,
    "hip_backlash_rad": 0.005,  # ~0.3° of planetary play
    "control_jitter_s": 5e-5,
    "imu_sample_jitter_s": 5e-4,  # BMI088 gyro at 2 kHz, not synchronised to the loop
    "can_timing": True,
}
#: Named plants: the ideal one (today's behaviour) and the typical real parts (the default of scenarios).
PRESETS: dict[str, dict[str, Any]] = {"ideal": {}, "typical": TYPICAL}
#: The preset a scenario's [plant] table starts from unless it names another.
DEFAULT_PRESET = "typical"


def as_plant_model(plant: PlantModel | dict[str, Any] | str | None, whole_periods: bool = False) -> PlantModel:
    """Simulation's `plant` argument as a PlantModel, as a scenario's [plant] table reads: None is
    the DEFAULT_PRESET (the typical real parts), a string a preset, a dict its ``preset`` (default
    DEFAULT_PRESET) with its other keys over it. `whole_periods`: the caller gives the latency in
    control periods, so a preset's latency_s gives way and one set in the dict is refused (a
    PlantModel's own latency_s replaces the periods, as a scenario's checked [plant] does)."""
    if plant is None:
        plant = DEFAULT_PRESET
    if isinstance(plant, PlantModel):
        return plant
    if isinstance(plant, str):
        plant = {"preset": plant}
    if not isinstance(plant, dict):
        raise PlantModelError("plant", "must be a PlantModel, a dict of its keys, a preset name or None", plant)
    table = dict(plant)
    name = table.pop("preset", DEFAULT_PRESET)
    if not isinstance(name, str) or name not in PRESETS:
        raise PlantModelError("preset", f"must be one of {', '.join(PRESETS)}", name)
    if whole_periods and table.get("latency_s") is not None:
        raise PlantModelError("latency_s", "replaces the latency in whole periods; set one", table["latency_s"])
    base = dict(PRESETS[name])
    if whole_periods:
        base.pop("latency_s", None)  # whole periods asked for: the preset's time gives way
    for k, v in table.items():
        if k not in RULES:
            check_model_value(k, v)  # raises: unknown key
    return PlantModel(**{**base, **table})
