"""Scenarios as data: one TOML file each (python/wheelleg/scenarios/), validated, run, judged.

File format (SI units; every key not listed here is an error)::

    description = "what the scenario shows"         # required
    scene = "scene.xml"                              # required: a models/ scene or a path
    keyframe = "standing"                            # start pose (default "standing")
    duration_s = 10.0                                # required, > 0
    control_hz = 500.0                               # default 500
    noise = true                                     # IMU noise and bias (default true)
    latency_periods = 1                              # command latency, control periods (default 1)
    known_failure = "why"                            # optional: the controller does not pass this yet;
                                                     # the suite expects the failure (strict xfail)
    known_failure_seeds = [1]                        # optional: only at these IMU-noise seeds (default: all)
    bus = "ideal"                                    # "codec": every motor command and feedback through
                                                     # the Rust CAN codecs as bytes (default "ideal")
    command_source = "command"                       # "remote": the Command comes from [[remote]] events
                                                     # as DBUS bytes through wheelleg.RemoteMapper
    attitude = "ahrs"                                # default: the IMU quaternion comes from the core's Mahony
                                                     # filter on the noisy gyro/accel, as on the robot;
                                                     # "imu": an ideal attitude sensor (small noise and bias)
    calibration = "factory"                          # default: the robot (its [robot] and [plant]) is first
                                                     # calibrated as after assembly — hip zeros on the stops,
                                                     # IMU mounting on a level stand (wheelleg.sim.calibration,
                                                     # the core's routines through the plant); "none": it is
                                                     # not (hip encoder offsets and IMU misalignment uncorrected)

    [plant]                                          # the plant's models (PLANT_KEYS); the five keys above
    latency_periods = 2                              # may stand here instead (not in both places). Keys:
                                                     # control_hz, noise, latency_periods, bus, attitude,
                                                     # quantise (bus quantisation, default true), envelope
                                                     # (motor torque-speed envelopes, default true), and the
                                                     # imperfection models (wheelleg.sim.plant_model, all off
                                                     # by default; typical values and sources: models/README.md):
    hip_current_tau_s = 0.00016                      # current (torque) loop time constant, s (wheel_... too)
    hip_strength = 0.95                              # applied / commanded torque (wheel_strength)
    hip_torque_reading_gain = 0.95                   # reported = gain·applied + offset (wheel_... too)
    hip_torque_reading_offset_nm = 0.05
    latency_s = 0.003                                # latency as a time (physics-step resolution); instead
                                                     # of latency_periods (not both)
    hip_encoder_offset_rad = [0.01, -0.01, 0.0, 0.02] # zero errors, MOTOR_JOINTS order
    imu_misalignment_rad = [0.0, 0.02, 0.0]          # IMU mounting rotation vector, rad
    gyro_scale_error = 0.01                          # accel_scale_error too
    gyro_bias_walk_rad_s_sqrt_s = 0.0003             # bias random walks (accel_bias_walk_m_s2_sqrt_s)
    battery_voltage_scale = 0.92                     # bus / rated voltage: the envelopes' no-load speed
    battery_open_circuit_v = 24.0                    # or the battery model: sag under the motors' current
    hip_winding_start_c = 25.0                       # the hips' thermal model and over-temperature fault
    hip_backlash_rad = 0.005                         # hip gearbox play
    control_jitter_s = 0.00005                       # imu_sample_jitter_s too
    can_timing = true                                # CAN frames serialised at 1 Mbit/s

    [robot]                                          # a robot variant (wheelleg.sim.variant: keys, units and
    body_mass_scale = 1.1                            # defaults there); the controller keeps its nominal
    payload_kg = 0.5                                 # parameters
    hip_friction_nm = 0.1

    [[command]]                                      # at t_s, set these Command fields
    t_s = 1.0
    ramp_s = 0.5                                     # optional: float fields ramp linearly
    speed_m_s = 1.5                                  # any of wheelleg.sim.COMMAND_FIELDS
                                                     # (only with command_source = "command")

    [[remote]]                                       # command_source = "remote" only: at t_s, the DT7
    t_s = 0.5                                        # remote's sticks right_x, right_y, left_x, left_y
    switch_right = "middle"                          # ([-1, 1]), switches switch_left, switch_right
    right_y = 0.5                                    # ("up", "middle", "down"), keys (list of names:
    keys = ["W"]                                     # W S A D Shift Ctrl Q E R F G Z X C V B); the rest
                                                     # keep their value (start: centred, down, none)

    [[disturbance]]
    kind = "push"                                    # impulse_n_s (world 3-vector, N·s) over
    t_s = 3.0                                        # duration_s (default 0.05) at body (default "base")
    impulse_n_s = [4.0, 0.0, 0.0]
    # kind = "force":          t_s, force_n (N, world), duration_s, body
    # kind = "friction_patch": x_min_m, x_max_m, friction (sliding μ), t_s (default 0)
    # faults, from t_s for duration_s (then the device is back):
    # kind = "motor_offline":  device (a motor: left_hip_a, left_hip_e, right_hip_a, right_hip_e,
    #                          left_wheel, right_wheel): no feedback frames, and it applies no torque
    # kind = "imu_freeze":     the IMU repeats its last reading and reports it as not fresh
    # kind = "imu_stuck":      the IMU repeats its last reading and still reports it as fresh
    # kind = "remote_drop":    no DBUS frames (command_source = "remote")
    # kind = "can_loss":       probability (0..1) per frame, bus ("can1" wheels, "can2" hips,
    #                          "both" (default)), both directions; t_s default 0, duration_s
    #                          default to the end of the run

    [[criterion]]                                    # judged: pass/fail
    label = "|pitch| <= 0.5 deg"                     # optional, for the results table
    metric = "max_abs_pitch_deg"                     # a name in wheelleg.sim.metrics.METRICS
    window_s = [1.0, 11.0]                           # default: the whole run
    op = "<="                                        # "<=" or ">="; "==" with a bool for boolean metrics
    threshold = 0.5
    params = { band_deg = 2.0 }                      # optional metric parameters
    loose_because = "why"                            # optional: why the threshold sits more than 4x
                                                     # from the worst seed (results.LOOSE_MARGIN)
    when_pushed = "recorded"                         # optional ("judged" default): a criterion about the
                                                     # undisturbed robot (drift at rest, a steady speed)
                                                     # that a campaign's random pushes make meaningless
                                                     # is recorded, not judged, on a pushed run
    below_rise_bound = "recorded"                    # optional ("judged" default): a stand-up criterion that
                                                     # is recorded, not judged, on a run whose floor μ is
                                                     # below its robot's rise bound d/h lying
                                                     # (wheelleg.sim.rise_bound: physics forbids the rise);
                                                     # "only": judged on such a run only (how the
                                                     # stand-up gives up), recorded on the others

    [[figure]]                                       # measured and reported, not judged
    metric = "settle_time_s"                         # label, window_s, params as for criteria
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import operator
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco

from wheelleg import model as wm
from wheelleg import robot_dir as rdir
from wheelleg.sim.calibration import CALIBRATIONS, DEFAULT_CALIBRATION, FACTORY_SEED, RobotCalibration, factory_calibration
from wheelleg.sim.log import Log
from wheelleg.sim.metrics import METRICS, MetricError
from wheelleg.sim.plant import ATTITUDE_SOURCES, BUS_MODES, CAN_BUSES, MOTOR_JOINTS
from wheelleg.sim.plant_model import DEFAULT_PRESET, PRESETS, PlantModel, PlantModelError, check_model_value
from wheelleg.sim.plant_model import RULES as MODEL_RULES
from wheelleg.sim.rise_bound import rise_friction_margin
from wheelleg.sim.simulation import (
    BOOL_FIELDS,
    COMMAND_FIELDS,
    COMMAND_SOURCES,
    DEFAULT_CONTROL_HZ,
    FLOAT_FIELDS,
    REMOTE_KEYS,
    REMOTE_STICKS,
    REMOTE_SWITCHES,
    SWITCH_POSITIONS,
    Simulation,
)
from wheelleg.sim.variant import RobotVariant, VariantError

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"
OPS: dict[str, Callable[[Any, Any], bool]] = {"<=": operator.le, ">=": operator.ge, "==": operator.eq}
DEFAULT_PUSH_DURATION_S = 0.05


class ScenarioError(ValueError):
    """A scenario file is invalid; the message names the file, the key and the bad value."""


# -- the parsed form ------------------------------------------------------------------------------
@dataclass(frozen=True)
class CommandEvent:
    t_s: float
    fields: dict[str, bool | float]
    ramp_s: float = 0.0


@dataclass(frozen=True)
class RemoteEvent:
    t_s: float
    fields: dict[str, Any]


#: Disturbances that break a device from t_s for duration_s.
FAULT_KINDS = ("motor_offline", "imu_freeze", "imu_stuck", "remote_drop", "can_loss")


@dataclass(frozen=True)
class Disturbance:
    kind: str  # "push", "force", "friction_patch", or one of FAULT_KINDS
    t_s: float
    vector: tuple[float, float, float] = (0.0, 0.0, 0.0)  # impulse_n_s (push) or force_n (force)
    duration_s: float = 0.0
    body: str = "base"
    x_min_m: float = 0.0
    x_max_m: float = 0.0
    friction: float = 0.0
    device: str = ""  # motor_offline
    probability: float = 0.0  # can_loss
    can_bus: str = "both"  # can_loss


#: What a campaign run with random pushes does with a criterion (Check.when_pushed).
WHEN_PUSHED = ("judged", "recorded")
#: What a run whose floor is below the robot's rise bound does with a criterion (Check.below_rise_bound).
BELOW_RISE_BOUND = ("judged", "recorded", "only")
#: The figure every scenario with a `below_rise_bound` criterion records (the run's floor μ − d/h lying).
RISE_MARGIN_METRIC = "rise_friction_margin"


@dataclass(frozen=True)
class Check:
    """A criterion (op and threshold set) or a recorded figure (op None)."""

    metric: str
    window_s: tuple[float, float]
    params: dict[str, Any]
    label: str
    op: str | None = None
    threshold: float | bool | None = None
    #: why a criterion is looser than 4x the worst seed's value (shown in the results table)
    loose_because: str | None = None
    #: "judged" or "recorded": what a campaign run with random pushes does with this criterion
    when_pushed: str = "judged"
    #: "judged" or "recorded": what a run whose floor μ is below the robot's rise bound does with it
    below_rise_bound: str = "judged"

    def recorded(self) -> Check:
        """This criterion as a recorded (unjudged) figure."""
        return dataclasses.replace(self, op=None, threshold=None, when_pushed="judged", below_rise_bound="judged")


@dataclass(frozen=True)
class Scenario:
    name: str
    path: Path
    description: str
    scene: str
    keyframe: str
    duration_s: float
    control_hz: float
    noise: bool
    latency_periods: int
    commands: tuple[CommandEvent, ...]
    disturbances: tuple[Disturbance, ...]
    criteria: tuple[Check, ...]
    figures: tuple[Check, ...]
    #: Why the controller is known not to pass this scenario yet (None: it must pass).
    known_failure: str | None = None
    #: the seeds known_failure holds at (None: every seed)
    known_failure_seeds: tuple[int, ...] | None = None
    #: "ideal" or "codec" (Simulation bus)
    bus: str = "ideal"
    #: "command" ([[command]] events) or "remote" ([[remote]] events)
    command_source: str = "command"
    remotes: tuple[RemoteEvent, ...] = ()
    #: "ahrs" (the core's filter on the noisy gyro/accelerometer, as on the robot) or "imu"
    #: (an ideal attitude sensor with small noise and bias)
    attitude: str = "ahrs"
    #: plant knobs of the [plant] table beyond the five above (Simulation keywords)
    quantise: bool = True
    envelope: bool = True
    #: the [robot] table (None: the nominal robot)
    robot: RobotVariant | None = None
    #: the [plant] table's imperfection models (load_scenario: the "typical" preset with the table's keys)
    plant_model: PlantModel = PlantModel()
    #: "factory" (the robot is calibrated before the run) or "none" (wheelleg.sim.calibration)
    calibration: str = "factory"
    #: the calibration's own IMU seed (a campaign gives each sample its own)
    calibration_seed: int = FACTORY_SEED

    def known_failure_at(self, seed: int) -> str | None:
        """The known_failure note if it holds at IMU-noise seed `seed`, else None."""
        if self.known_failure_seeds is not None and seed not in self.known_failure_seeds:
            return None
        return self.known_failure


# -- the [plant] table ----------------------------------------------------------------------------
@dataclass(frozen=True)
class PlantKey:
    """One key of the [plant] table: its type, default and allowed values (the Scenario field of that name)."""

    kind: type
    default: Any
    doc: str
    choices: tuple = ()


#: The [plant] keys: the Scenario fields of the Simulation keywords, then the imperfection models
#: (the fields of Scenario.plant_model, wheelleg.sim.plant_model.RULES; default: off).
PLANT_KEYS: dict[str, PlantKey] = {
    "control_hz": PlantKey(float, DEFAULT_CONTROL_HZ, "control rate, Hz (the period: a whole number of physics steps)"),
    "noise": PlantKey(bool, True, "IMU noise and bias"),
    "latency_periods": PlantKey(int, 1, "command latency, whole control periods (>= 0)"),
    "bus": PlantKey(str, "ideal", "motor frames through the Rust codecs as bytes", BUS_MODES),
    "attitude": PlantKey(str, "ahrs", "the IMU quaternion's source", ATTITUDE_SOURCES),
    "quantise": PlantKey(bool, True, "bus quantisation of feedback and commands"),
    "envelope": PlantKey(bool, True, "the motors' torque-speed envelopes"),
    **{k: PlantKey(tuple if r.length else bool if r.boolean else float, getattr(PlantModel(), k), r.doc) for k, r in MODEL_RULES.items()},
}
#: [plant] keys that may also stand at the top level of a scenario file (the older form)
TOP_LEVEL_PLANT_KEYS = ("control_hz", "noise", "latency_periods", "bus", "attitude")


def check_plant_value(ck: _Checker, key: str, value: Any, timestep_s: float) -> Any:
    """A [plant] value, checked against PLANT_KEYS (ScenarioError names ck's file, `key` and the value)."""
    name = key.rsplit(".", 1)[-1]
    spec = PLANT_KEYS.get(name)
    if spec is None:
        raise ck.fail(key, f"unknown plant key; allowed: {', '.join(PLANT_KEYS)}", value)
    if name in MODEL_RULES:
        try:
            return check_model_value(name, value)
        except PlantModelError as e:
            raise ck.fail(key, e.msg, value) from None
    if spec.kind is bool:
        return ck.boolean(value, key)
    if spec.kind is int:
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ck.fail(key, "must be a whole number >= 0", value)
        return value
    if spec.kind is str:
        if value not in spec.choices:
            raise ck.fail(key, f"must be one of {', '.join(spec.choices)}", value)
        return value
    v = ck.number(value, key, positive=True)
    if name == "control_hz":
        ratio = 1.0 / (v * timestep_s)
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ck.fail(key, f"the control period must be a whole multiple of the {timestep_s * 1e3:g} ms timestep", value)
    return v


def _plant_table(ck: _Checker, doc: dict, timestep_s: float) -> dict[str, Any]:
    """The [plant] values: the preset's models (`preset`, default DEFAULT_PRESET) with the table's keys over them."""
    table = doc.get("plant", {})
    if not isinstance(table, dict):
        raise ck.fail("plant", "must be a table ([plant])", table)
    table = dict(table)
    preset = table.pop("preset", DEFAULT_PRESET)
    if preset not in PRESETS:
        raise ck.fail("plant.preset", f"must be one of {', '.join(PRESETS)}", preset)
    base = PlantModel.preset(preset)
    if "latency_periods" in table or "latency_periods" in doc:
        base = dataclasses.replace(base, latency_s=None)  # whole periods asked for: the preset's time gives way
    out = {}
    for k, spec in PLANT_KEYS.items():
        if k in table and k in doc:
            raise ck.fail(f"plant.{k}", "set both at the top level and in [plant]; keep one", table[k])
        if k in table:
            out[k] = check_plant_value(ck, f"plant.{k}", table[k], timestep_s)
        elif k in doc:
            out[k] = check_plant_value(ck, k, doc[k], timestep_s)
        elif k in MODEL_RULES:
            out[k] = getattr(base, k)
        else:
            out[k] = spec.default
    for k in table:
        if k not in PLANT_KEYS:
            check_plant_value(ck, f"plant.{k}", table[k], timestep_s)  # raises: unknown key
    if "latency_s" in table and ("latency_periods" in table or "latency_periods" in doc):
        raise ck.fail("plant.latency_s", "latency_s replaces latency_periods; set one", table["latency_s"])
    return out


def plant_model_of(plant: dict[str, Any], ck: _Checker | None = None) -> PlantModel:
    """The imperfection models among checked [plant] values (a combination the models refuse names ck's file)."""
    try:
        return PlantModel(**{k: v for k, v in plant.items() if k in MODEL_RULES})
    except PlantModelError as e:
        if ck is None:
            raise
        raise ck.fail(f"plant.{e.key}", e.msg, e.value) from None


def robot_table(ck: _Checker, table: Any, where: str = "robot") -> RobotVariant:
    """A [robot] table as a RobotVariant (ScenarioError names the file, the key and the value)."""
    if not isinstance(table, dict):
        raise ck.fail(where, "must be a table ([robot])", table)
    try:
        return RobotVariant.from_dict(table)
    except VariantError as e:
        raise ck.fail(f"{where}.{e.key}", e.msg, e.value) from None


# -- validation -----------------------------------------------------------------------------------
class _Checker:
    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, msg: str, value: Any = None) -> ScenarioError:
        got = "" if value is None else f" (got {value!r})"
        return ScenarioError(f"{self.path}: {key}: {msg}{got}")

    def keys(self, table: dict, where: str, required: set[str], optional: set[str]) -> None:
        for k in table:
            if k not in required | optional:
                raise self.fail(f"{where}{k}" if where else k, f"unknown key; allowed: {', '.join(sorted(required | optional))}", table[k])
        for k in sorted(required):
            if k not in table:
                raise self.fail(f"{where}{k}", "missing required key")

    def number(self, value: Any, key: str, lo: float | None = None, hi: float | None = None, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(key, "must be a finite number", value)
        v = float(value)
        if positive and not v > 0.0:
            raise self.fail(key, "must be > 0", value)
        if lo is not None and v < lo:
            raise self.fail(key, f"must be >= {lo:g}", value)
        if hi is not None and v > hi:
            raise self.fail(key, f"must be <= {hi:g}", value)
        return v

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, "must be a non-empty string", value)
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, "must be true or false", value)
        return value

    def vector3(self, value: Any, key: str) -> tuple[float, float, float]:
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(key, "must be a list of 3 numbers", value)
        x, y, z = (self.number(v, f"{key}[{i}]") for i, v in enumerate(value))
        return (x, y, z)

    def table_list(self, value: Any, key: str) -> list[dict]:
        if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
            raise self.fail(key, f"must be an array of tables ([[{key}]])", value)
        return value


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Read and validate a scenario: a .toml path, or the name of a shipped one (file stem).

    Raises ScenarioError naming the file, the key and the bad value.
    """
    path = _resolve(path_or_name)
    ck = _Checker(path)
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{path}: not valid TOML: {e}") from None

    ck.keys(
        doc,
        "",
        {"description", "scene", "duration_s", "criterion"},
        {"keyframe", "control_hz", "noise", "latency_periods", "command", "disturbance", "figure", "known_failure",
         "known_failure_seeds", "bus", "command_source", "remote", "attitude", "plant", "robot", "calibration"},
    )  # fmt: skip
    description = ck.string(doc["description"], "description")
    known_failure = ck.string(doc["known_failure"], "known_failure") if "known_failure" in doc else None
    known_failure_seeds = None
    if "known_failure_seeds" in doc:
        seeds = doc["known_failure_seeds"]
        if known_failure is None:
            raise ck.fail("known_failure_seeds", "needs a known_failure note", seeds)
        if not isinstance(seeds, list) or not seeds or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in seeds):
            raise ck.fail("known_failure_seeds", "must be a non-empty list of whole numbers >= 0", seeds)
        known_failure_seeds = tuple(seeds)
    scene = ck.string(doc["scene"], "scene")
    try:
        model = wm.load(scene)
    except (FileNotFoundError, ValueError) as e:
        raise ck.fail("scene", f"cannot load the scene: {e}", scene) from None
    keyframe = ck.string(doc.get("keyframe", "standing"), "keyframe")
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe) < 0:
        keys = ", ".join(model.key(i).name for i in range(model.nkey))
        raise ck.fail("keyframe", f"no such keyframe in {scene} (has {keys})", keyframe)
    duration_s = ck.number(doc["duration_s"], "duration_s", positive=True)
    calibration = doc.get("calibration", DEFAULT_CALIBRATION)
    if calibration not in CALIBRATIONS:
        raise ck.fail("calibration", f"must be one of {', '.join(CALIBRATIONS)}", calibration)
    plant = _plant_table(ck, doc, float(model.opt.timestep))
    robot = robot_table(ck, doc["robot"]) if "robot" in doc else None
    source = doc.get("command_source", "command")
    if source not in COMMAND_SOURCES:
        raise ck.fail("command_source", f"must be one of {', '.join(COMMAND_SOURCES)}", source)
    if source == "remote" and "command" in doc:
        raise ck.fail("command", 'command_source = "remote" takes [[remote]] events, not [[command]]')
    if source != "remote" and "remote" in doc:
        raise ck.fail("remote", '[[remote]] events need command_source = "remote"')
    commands = tuple(_command(ck, t, f"command[{i}].", duration_s) for i, t in enumerate(ck.table_list(doc.get("command", []), "command")))
    remotes = tuple(_remote(ck, t, f"remote[{i}].", duration_s) for i, t in enumerate(ck.table_list(doc.get("remote", []), "remote")))
    bodies = {model.body(i).name for i in range(model.nbody)}
    disturbances = tuple(
        _disturbance(ck, t, f"disturbance[{i}].", duration_s, bodies)
        for i, t in enumerate(ck.table_list(doc.get("disturbance", []), "disturbance"))
    )
    for i, d in enumerate(disturbances):
        if d.kind == "remote_drop" and source != "remote":
            raise ck.fail(f"disturbance[{i}].kind", 'remote_drop needs command_source = "remote"', d.kind)
    criteria = tuple(
        _check(ck, t, f"criterion[{i}].", duration_s, True) for i, t in enumerate(ck.table_list(doc["criterion"], "criterion"))
    )
    if not criteria:
        raise ck.fail("criterion", "a scenario needs at least one criterion")
    figures = tuple(_check(ck, t, f"figure[{i}].", duration_s, False) for i, t in enumerate(ck.table_list(doc.get("figure", []), "figure")))
    return Scenario(
        name=path.stem,
        path=path,
        description=description,
        known_failure=known_failure,
        known_failure_seeds=known_failure_seeds,
        scene=scene,
        keyframe=keyframe,
        duration_s=duration_s,
        control_hz=plant["control_hz"],
        noise=plant["noise"],
        latency_periods=plant["latency_periods"],
        commands=commands,
        disturbances=disturbances,
        criteria=criteria,
        figures=figures,
        bus=plant["bus"],
        command_source=source,
        remotes=remotes,
        attitude=plant["attitude"],
        quantise=plant["quantise"],
        envelope=plant["envelope"],
        robot=robot,
        plant_model=plant_model_of(plant, ck),
        calibration=calibration,
    )


def _resolve(path_or_name: str | Path) -> Path:
    p = Path(path_or_name)
    if p.suffix == ".toml" or p.parent != Path("."):
        if not p.is_file():
            raise ScenarioError(f"{p}: scenario file does not exist")
        return p
    shipped = SCENARIO_DIR / f"{p.name}.toml"
    if not shipped.is_file():
        names = ", ".join(s.stem for s in scenario_paths())
        raise ScenarioError(f"{path_or_name!r}: no such shipped scenario; shipped: {names}")
    return shipped


def _command(ck: _Checker, t: dict, where: str, duration_s: float) -> CommandEvent:
    ck.keys(t, where, {"t_s"}, {"ramp_s"} | set(COMMAND_FIELDS))
    t_s = ck.number(t["t_s"], f"{where}t_s", lo=0.0, hi=duration_s)
    ramp_s = ck.number(t.get("ramp_s", 0.0), f"{where}ramp_s", lo=0.0)
    fields: dict[str, bool | float] = {}
    for k, v in t.items():
        if k in BOOL_FIELDS:
            fields[k] = ck.boolean(v, f"{where}{k}")
        elif k in FLOAT_FIELDS:
            fields[k] = ck.number(v, f"{where}{k}")
    if not fields:
        raise ck.fail(f"{where}t_s", "a command entry must set at least one field", t["t_s"])
    if ramp_s > 0.0 and not any(k in FLOAT_FIELDS for k in fields):
        raise ck.fail(f"{where}ramp_s", "a ramp needs a number field (booleans switch at once)", ramp_s)
    return CommandEvent(t_s, fields, ramp_s)


def _remote(ck: _Checker, t: dict, where: str, duration_s: float) -> RemoteEvent:
    ck.keys(t, where, {"t_s"}, set(REMOTE_STICKS) | set(REMOTE_SWITCHES) | {"keys"})
    t_s = ck.number(t["t_s"], f"{where}t_s", lo=0.0, hi=duration_s)
    fields: dict[str, Any] = {}
    for k, v in t.items():
        if k in REMOTE_STICKS:
            fields[k] = ck.number(v, f"{where}{k}", lo=-1.0, hi=1.0)
        elif k in REMOTE_SWITCHES:
            if v not in SWITCH_POSITIONS:
                raise ck.fail(f"{where}{k}", f"must be one of {', '.join(SWITCH_POSITIONS)}", v)
            fields[k] = v
        elif k == "keys":
            if not isinstance(v, list) or any(key not in REMOTE_KEYS for key in v):
                raise ck.fail(f"{where}keys", f"must be a list of key names ({' '.join(REMOTE_KEYS)})", v)
            fields[k] = list(v)
    if not fields:
        raise ck.fail(f"{where}t_s", "a remote entry must set at least one stick, switch or keys", t["t_s"])
    return RemoteEvent(t_s, fields)


def _parse_fault(ck: _Checker, t: dict, where: str, duration_s: float, kind: str) -> Disturbance:
    if kind == "can_loss":
        ck.keys(t, where, {"kind", "probability"}, {"t_s", "duration_s", "bus"})
        t_s = ck.number(t.get("t_s", 0.0), f"{where}t_s", lo=0.0, hi=duration_s)
        bus = t.get("bus", "both")
        if bus not in CAN_BUSES:
            raise ck.fail(f"{where}bus", f"must be one of {', '.join(CAN_BUSES)}", bus)
        return Disturbance(
            kind,
            t_s,
            duration_s=ck.number(t.get("duration_s", duration_s - t_s + 1.0), f"{where}duration_s", positive=True),
            probability=ck.number(t["probability"], f"{where}probability", lo=0.0, hi=1.0),
            can_bus=bus,
        )
    required = {"kind", "t_s", "duration_s"} | ({"device"} if kind == "motor_offline" else set())
    ck.keys(t, where, required, set())
    device = ""
    if kind == "motor_offline":
        device = t["device"]
        if device not in MOTOR_JOINTS:
            raise ck.fail(f"{where}device", f"must be a motor: {', '.join(MOTOR_JOINTS)}", device)
    return Disturbance(
        kind,
        ck.number(t["t_s"], f"{where}t_s", lo=0.0, hi=duration_s),
        duration_s=ck.number(t["duration_s"], f"{where}duration_s", positive=True),
        device=device,
    )


def _disturbance(ck: _Checker, t: dict, where: str, duration_s: float, bodies: set[str]) -> Disturbance:
    kind = t.get("kind")
    if kind in FAULT_KINDS:
        return _parse_fault(ck, t, where, duration_s, kind)
    if kind == "push":
        ck.keys(t, where, {"kind", "t_s", "impulse_n_s"}, {"duration_s", "body"})
        d = Disturbance(
            kind,
            ck.number(t["t_s"], f"{where}t_s", lo=0.0, hi=duration_s),
            ck.vector3(t["impulse_n_s"], f"{where}impulse_n_s"),
            ck.number(t.get("duration_s", DEFAULT_PUSH_DURATION_S), f"{where}duration_s", positive=True),
            ck.string(t.get("body", "base"), f"{where}body"),
        )
    elif kind == "force":
        ck.keys(t, where, {"kind", "t_s", "force_n", "duration_s"}, {"body"})
        d = Disturbance(
            kind,
            ck.number(t["t_s"], f"{where}t_s", lo=0.0, hi=duration_s),
            ck.vector3(t["force_n"], f"{where}force_n"),
            ck.number(t["duration_s"], f"{where}duration_s", positive=True),
            ck.string(t.get("body", "base"), f"{where}body"),
        )
    elif kind == "friction_patch":
        ck.keys(t, where, {"kind", "x_min_m", "x_max_m", "friction"}, {"t_s"})
        x0 = ck.number(t["x_min_m"], f"{where}x_min_m")
        x1 = ck.number(t["x_max_m"], f"{where}x_max_m")
        if not x1 > x0:
            raise ck.fail(f"{where}x_max_m", f"must be greater than x_min_m = {x0:g}", t["x_max_m"])
        return Disturbance(
            kind,
            ck.number(t.get("t_s", 0.0), f"{where}t_s", lo=0.0, hi=duration_s),
            x_min_m=x0,
            x_max_m=x1,
            friction=ck.number(t["friction"], f"{where}friction", positive=True),
        )
    else:
        raise ck.fail(f"{where}kind", f"must be one of push, force, friction_patch, {', '.join(FAULT_KINDS)}", kind)
    if d.body not in bodies:
        raise ck.fail(f"{where}body", "no such body in the scene", d.body)
    return d


def _check(ck: _Checker, t: dict, where: str, duration_s: float, judged: bool) -> Check:
    required = {"metric", "op", "threshold"} if judged else {"metric"}
    ck.keys(
        t, where, required, {"window_s", "params", "label"} | ({"loose_because", "when_pushed", "below_rise_bound"} if judged else set())
    )
    name = t["metric"]
    if name not in METRICS:
        raise ck.fail(f"{where}metric", f"unknown metric; known: {', '.join(sorted(METRICS))}", name)
    met = METRICS[name]
    window = t.get("window_s", [0.0, duration_s])
    if not isinstance(window, list) or len(window) != 2:
        raise ck.fail(f"{where}window_s", "must be [t0, t1] in seconds", window)
    t0 = ck.number(window[0], f"{where}window_s[0]", lo=0.0, hi=duration_s)
    t1 = ck.number(window[1], f"{where}window_s[1]", lo=0.0, hi=duration_s)
    if not t1 > t0:
        raise ck.fail(f"{where}window_s", "t1 must be greater than t0", window)
    params = t.get("params", {})
    if not isinstance(params, dict):
        raise ck.fail(f"{where}params", "must be a table", params)
    for k, v in params.items():
        if k not in met.params:
            raise ck.fail(f"{where}params.{k}", f"metric {name} has no such parameter (it takes: {', '.join(met.params) or 'none'})", v)
        default = met.params[k]
        if isinstance(default, str):
            ck.string(v, f"{where}params.{k}")
        else:
            ck.number(v, f"{where}params.{k}")
    op: str | None = None
    threshold: float | bool | None = None
    if judged:
        op = t["op"]
        if met.boolean:
            if op != "==":
                raise ck.fail(f"{where}op", f'{name} is a boolean metric: use op = "=="', op)
            threshold = ck.boolean(t["threshold"], f"{where}threshold")
        else:
            if op not in ("<=", ">="):
                raise ck.fail(f"{where}op", 'must be "<=" or ">="', op)
            threshold = ck.number(t["threshold"], f"{where}threshold")
    label = ck.string(t.get("label", name), f"{where}label")
    loose = ck.string(t["loose_because"], f"{where}loose_because") if "loose_because" in t else None
    when_pushed = ck.string(t.get("when_pushed", "judged"), f"{where}when_pushed")
    if when_pushed not in WHEN_PUSHED:
        raise ck.fail(f"{where}when_pushed", f"must be one of {', '.join(WHEN_PUSHED)}", when_pushed)
    below = ck.string(t.get("below_rise_bound", "judged"), f"{where}below_rise_bound")
    if below not in BELOW_RISE_BOUND:
        raise ck.fail(f"{where}below_rise_bound", f"must be one of {', '.join(BELOW_RISE_BOUND)}", below)
    return Check(name, (t0, t1), dict(params), label, op, threshold, loose, when_pushed, below)


def scenario_paths() -> list[Path]:
    """The shipped scenario files, sorted by name."""
    return sorted(SCENARIO_DIR.glob("*.toml"))


# -- results --------------------------------------------------------------------------------------
@dataclass
class FigureResult:
    """One measured figure; `passed` is None for a figure that is recorded but not judged."""

    check: Check
    value: float
    unit: str
    passed: bool | None
    error: str | None = None

    @property
    def label(self) -> str:
        return self.check.label

    def value_text(self) -> str:
        if self.error is not None:
            return f"error: {self.error}"
        if self.unit == "bool":
            return "true" if self.value else "false"
        if math.isinf(self.value):
            return "never"
        return f"{self.value:.4g}" if self.unit == "1" else f"{self.value:.4g} {self.unit}"

    def criterion_text(self) -> str:
        c = self.check
        if c.op is None:
            return "(recorded)"
        if isinstance(c.threshold, bool):
            return f"== {str(c.threshold).lower()}"
        unit = "" if self.unit == "1" else f" {self.unit}"
        return f"{c.op} {c.threshold:g}{unit}"

    def window_text(self) -> str:
        return f"[{self.check.window_s[0]:g}, {self.check.window_s[1]:g}] s"


@dataclass
class ScenarioResult:
    scenario: Scenario
    seed: int
    log: Log
    figures: list[FigureResult] = field(default_factory=list)
    wall_time_s: float = 0.0

    @property
    def criteria(self) -> list[FigureResult]:
        return [f for f in self.figures if f.passed is not None]

    @property
    def passed(self) -> bool:
        return all(f.passed for f in self.criteria)

    @property
    def failures(self) -> list[FigureResult]:
        return [f for f in self.criteria if not f.passed]

    def report(self) -> str:
        """Human-readable summary: one line per figure."""
        s = self.scenario
        lines = [f"{s.name}: {'PASS' if self.passed else 'FAIL'} ({s.description}; seed {self.seed}, {self.wall_time_s:.1f} s wall)"]
        for f in self.figures:
            verdict = "recorded" if f.passed is None else ("pass" if f.passed else "FAIL")
            lines.append(f"  {f.label:44s} {f.value_text():>14s}  {f.criterion_text():>14s}  {f.window_text():>14s}  {verdict}")
        return "\n".join(lines)


def evaluate(scenario: Scenario, log: Log, seed: int = 0) -> ScenarioResult:
    """Judge a Log against a scenario's criteria and compute its figures."""
    result = ScenarioResult(scenario, seed, log)
    for check in scenario.criteria + scenario.figures:
        met = METRICS[check.metric]
        try:
            value = met(log, check.window_s[0], check.window_s[1], **check.params)
        except MetricError as e:
            result.figures.append(FigureResult(check, math.nan, met.unit, False if check.op else None, str(e)))
            continue
        passed = None
        if check.op is not None:
            measured: float | bool = bool(value) if met.boolean else value
            passed = bool(OPS[check.op](measured, check.threshold))
        result.figures.append(FigureResult(check, value, met.unit, passed))
    return result


# -- running --------------------------------------------------------------------------------------
def run_scenario(
    path_or_name: str | Path | Scenario,
    seed: int = 0,
    controller: Any = None,
    progress: Callable[[float, float], None] | None = None,
    slice_s: float = 0.25,
    robot_dir: Any = None,
) -> ScenarioResult:
    """Run a scenario (file, shipped name, or a loaded Scenario) and judge it.

    controller: injected controller (default wheelleg.Controller()).
    robot_dir: a robot folder (wheelleg.robot_dir; default $WHEELLEG_ROBOT, else the reference robot).
    progress: called as progress(simulated_s, duration_s) at least every `slice_s`
    of simulated time (for progress bars); stopping between control periods
    changes nothing in the run.
    """
    sc = path_or_name if isinstance(path_or_name, Scenario) else load_scenario(path_or_name)
    wall0 = time.perf_counter()
    sim = scenario_simulation(sc, seed, controller, robot_dir)
    hz = sc.control_hz
    end = round(sc.duration_s * hz)
    events = scenario_events(sim, sc)
    step = max(1, round(slice_s * hz)) if progress is not None else end + 1
    logs: list[Log] = []
    done = 0

    def advance_to(k: int) -> None:
        nonlocal done
        while done < k:
            n = min(step - done % step, k - done)
            logs.append(sim.run(n / hz))
            done += n
            if progress is not None:
                progress(done / hz, sc.duration_s)

    for k, apply in events:
        advance_to(k)
        apply()
    advance_to(end)
    log = Log.concat(logs)
    log.meta["scenario"] = sc.name
    # the floor's rise bound (wheelleg.sim.rise_bound), where the scenario asks for it
    if any(c.metric == RISE_MARGIN_METRIC for c in sc.criteria + sc.figures) or any(c.below_rise_bound != "judged" for c in sc.criteria):
        margin = rise_friction_margin(sim.model)
        log.meta[RISE_MARGIN_METRIC] = margin
        sc = beyond_rise_bound(sc, margin)
    if sc.robot is not None:
        log.meta["robot"] = json.dumps(sc.robot.to_dict())  # the variant, so a video shows the robot that ran
    result = evaluate(sc, log, seed)
    result.wall_time_s = time.perf_counter() - wall0
    return result


def beyond_rise_bound(sc: Scenario, margin: float) -> Scenario:
    """`sc` as judged on a floor `margin` (μ − d/h) from its robot's rise bound: below it (margin < 0), the
    criteria marked below_rise_bound = "recorded" become recorded figures; at or above it, those marked "only"."""
    unjudged = "recorded" if margin < 0.0 else "only"
    recorded = tuple(c.recorded() for c in sc.criteria if c.below_rise_bound == unjudged)
    if not recorded:
        return sc
    return dataclasses.replace(sc, criteria=tuple(c for c in sc.criteria if c.below_rise_bound != unjudged), figures=sc.figures + recorded)


def scenario_simulation(sc: Scenario, seed: int = 0, controller: Any = None, robot_dir: Any = None) -> Simulation:
    """The Simulation a scenario runs in (its scene, plant and robot), reset to its keyframe;
    robot_dir as in `run_scenario`."""
    sim = Simulation(
        sc.scene,
        control_hz=sc.control_hz,
        seed=seed,
        noise=sc.noise,
        latency=sc.latency_periods,
        controller=controller,
        bus=sc.bus,
        command_source=sc.command_source,
        attitude=sc.attitude,
        quantise=sc.quantise,
        envelope=sc.envelope,
        robot=sc.robot,
        plant=sc.plant_model,
        robot_dir=robot_dir,
        calibration=scenario_calibration(sc, robot_dir),
    )
    sim.reset(sc.keyframe)
    return sim


def scenario_calibration(sc: Scenario, robot_dir: Any = None) -> RobotCalibration | None:
    """The robot's factory calibration (cached per robot in this process), or None for "none"."""
    if sc.calibration == "none":
        return None
    folder = rdir.active(robot_dir)
    return factory_calibration(
        sc.robot, sc.plant_model, sc.calibration_seed, None if folder is None else str(folder.path), sc.control_hz, sc.noise
    )


def scenario_events(sim: Simulation, sc: Scenario) -> list[tuple[int, Callable[[], None]]]:
    """The scenario's commands, remote inputs and disturbances on `sim` as (control period, apply),
    sorted by period: every event lands on a control instant; the stable sort keeps file order
    at equal times. Each `apply` is called before the period it names is run."""
    hz = sc.control_hz
    events: list[tuple[int, Callable[[], None]]] = []
    for c in sc.commands:
        events.append((round(c.t_s * hz), functools.partial(_command_now, sim, c)))
    for r in sc.remotes:
        events.append((round(r.t_s * hz), functools.partial(sim.set_remote, **r.fields)))
    end = round(sc.duration_s * hz)
    for d in sc.disturbances:
        events.append((round(d.t_s * hz), functools.partial(_disturb, sim, d)))
        if d.kind in FAULT_KINDS and round((d.t_s + d.duration_s) * hz) < end:
            events.append((round((d.t_s + d.duration_s) * hz), functools.partial(_apply_fault, sim, d, False)))
    events.sort(key=lambda e: e[0])
    return events


def _command_now(sim: Simulation, c: CommandEvent) -> None:
    sim.set_command(ramp_s=c.ramp_s, **c.fields)


def _apply_fault(sim: Simulation, d: Disturbance, on: bool) -> None:
    """Start (on) or end a fault disturbance."""
    if d.kind == "motor_offline":
        sim.set_motor_offline(d.device, on)
    elif d.kind == "imu_freeze":
        sim.set_imu_fault("freeze" if on else "none")
    elif d.kind == "imu_stuck":
        sim.set_imu_fault("stuck" if on else "none")
    elif d.kind == "remote_drop":
        sim.set_remote_online(not on)
    else:
        sim.set_can_loss(d.probability if on else 0.0, d.can_bus)


def _disturb(sim: Simulation, d: Disturbance) -> None:
    if d.kind in FAULT_KINDS:
        _apply_fault(sim, d, True)
    elif d.kind == "push":
        sim.apply_impulse(d.vector, d.duration_s, d.body)
    elif d.kind == "force":
        sim.apply_force(d.vector, d.duration_s, d.body)
    else:
        sim.set_friction_patch(d.x_min_m, d.x_max_m, d.friction)
