"""Campaign files: which scenarios, how many robots, which distributions — validated like scenarios.

File format (TOML, SI units; every key not listed here is an error)::

    description = "what the campaign asks"          # required
    scenarios = ["s02_balance_rest", "s03_drive"]    # required: shipped names or paths (relative to this file)
    samples = 200                                    # required: robots drawn (sample indices 0 .. samples-1)
    seed = 20261215                                  # required: master seed (an integer >= 0)
    calibration = "factory"                          # optional: "factory" (default: each robot is calibrated
                                                     # as after assembly before its runs, once per sample,
                                                     # wheelleg.sim.calibration) or "none" (uncalibrated);
                                                     # overrides the scenarios' own key

    [robot]                                          # any key of a scenario's [robot] table
    body_mass_scale = { dist = "uniform", low = 0.85, high = 1.15 }
    floor_friction = { dist = "loguniform", low = 0.4, high = 1.2 }
    com_x_m = { dist = "normal", mean = 0.0, std = 0.01, low = -0.02, high = 0.02 }   # truncated to [low, high]
    payload_size_m = [0.1, 0.08, 0.05]               # a plain value: the same for every run

    [plant]                                          # any key of a scenario's [plant] table
    latency_periods = { dist = "choice", values = [1, 2, 3] }
    hip_current_tau_s = { dist = "uniform", low = 0.0001, high = 0.00075 }   # the imperfection models too
    hip_torque_reading_gain = { dist = "normal", mean = 1.0, std = 0.03, low = 0.9, high = 1.1 }
    hip_encoder_offset_rad = [0.01, 0.0, -0.01, 0.0] # a list key: a plain value, or one distribution that
    # imu_misalignment_rad = { dist = "uniform", low = -0.035, high = 0.035 }   draws each element alone

    imu_seed = { dist = "uniform", low = 0, high = 9 }   # optional; default: drawn per run from the run's stream

    [pushes]                                         # optional: random pushes added to the runs
    force_n = [5.0, 15.0]                            # magnitude, uniform, N (horizontal, random direction)
    duration_s = [0.05, 0.15]                        # each push's duration, uniform, s
    interval_s = [1.0, 3.0]                          # pause from one push's end to the next's start, uniform, s
    start_s = 1.0                                    # earliest push (default 1.0 s)
    probability = 1.0                                # share of the runs that are pushed at all (default 1)
    scenarios = ["s02_balance_rest"]                 # optional: only these (default: all)

    [commands]                                       # optional: random set points added to listed scenarios
    scenarios = ["s02_balance_rest"]                 # required (a random command changes what a scenario asks)
    interval_s = [1.0, 3.0]                          # time between two set points, uniform, s
    start_s = 1.0                                    # first one (default 1.0 s)
    ramp_s = 0.5                                     # each one ramps over this (default 0.5 s)
    speed_m_s = [-1.0, 1.0]                          # uniform ranges of the Command fields to vary; each must
    yaw_rate_rad_s = [-1.5, 1.5]                     # lie within the remote's range of that field
    leg_length_m = [0.14, 0.24]                      # (REMOTE_RANGES)

Distributions: ``uniform`` (low, high; integers for integer keys), ``loguniform`` (low > 0, high),
``normal`` (mean, std, low, high: truncated), ``choice`` (values). Both bounds (and every choice) are
checked as values of their key, so a campaign cannot draw a robot the scenario format refuses.

Reproducible runs: every random number of a run comes from a `numpy.random.SeedSequence` with the
master seed as entropy and a spawn key of small integers (never Python's salted `hash`):

- the robot and plant keys of sample k: spawn key (k, h(key)) — sample k is **one robot**, the same in
  every scenario of the campaign, so "robot k passes all scenarios" is a measurable thing;
- the IMU seed, the pushes and the commands of sample k in scenario s: spawn key (k, h(s), h(what));
- the factory calibration's IMU seed of sample k: spawn key (k, h("calibration")) — one calibration
  per robot, whatever the scenario.

h is the first 4 bytes of the SHA-256 of the name. A run is therefore a pure function of (campaign
file, sample index, scenario) and is reproduced bit for bit on any machine and backend; adding a key
or a scenario does not change the numbers drawn for the others.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wheelleg.sim.calibration import CALIBRATIONS
from wheelleg.sim.scenario import PLANT_KEYS, Scenario, ScenarioError, _Checker, check_plant_value, load_scenario
from wheelleg.sim.simulation import FLOAT_FIELDS
from wheelleg.sim.variant import SCALAR_KEYS, VECTOR_KEYS, RobotVariant, VariantError, check_value

DISTRIBUTIONS = ("uniform", "loguniform", "normal", "choice")
#: The remote's set-point ranges (rust/core/src/remote_map.rs RemoteMapConfig::DEFAULT: max_speed_m_s,
#: max_yaw_rate_rad_s, leg_min_m..leg_max_m = the gain schedule's leg range, max_pitch_rad, max_roll_rad).
#: Cached per robot folder (None: the compiled-in robot).
REMOTE_RANGES: dict[str | None, dict[str, tuple[float, float]]] = {}
IMU_SEED_MAX = 2**31 - 1


class CampaignError(ScenarioError):
    """A campaign file is invalid; the message names the file, the key and the bad value."""


@dataclass(frozen=True)
class Distribution:
    dist: str  # one of DISTRIBUTIONS, or "fixed"
    low: float = 0.0
    high: float = 0.0
    mean: float = 0.0
    std: float = 0.0
    values: tuple = ()
    integer: bool = False  # uniform over whole numbers low..high (inclusive)
    length: int = 0  # > 0: a vector key, each of its `length` elements drawn independently


@dataclass(frozen=True)
class Pushes:
    force_n: tuple[float, float]
    duration_s: tuple[float, float]
    interval_s: tuple[float, float]
    start_s: float = 1.0
    probability: float = 1.0
    scenarios: tuple[str, ...] | None = None  # None: all


@dataclass(frozen=True)
class Commands:
    scenarios: tuple[str, ...]
    interval_s: tuple[float, float]
    ranges: dict[str, tuple[float, float]]
    start_s: float = 1.0
    ramp_s: float = 0.5


@dataclass(frozen=True)
class Campaign:
    path: Path
    text: str  # the file as read: what makes the campaign (kept with its results)
    description: str
    scenarios: tuple[Scenario, ...]
    samples: int
    seed: int
    robot: dict[str, Distribution] = field(default_factory=dict)
    plant: dict[str, Distribution] = field(default_factory=dict)
    imu_seed: Distribution | None = None
    pushes: Pushes | None = None
    commands: Commands | None = None
    #: "factory" or "none" for every run; None: each scenario's own (its default "factory")
    calibration: str | None = None

    @property
    def name(self) -> str:
        return self.path.stem

    def scenario(self, name: str) -> Scenario:
        for s in self.scenarios:
            if s.name == name:
                return s
        raise CampaignError(
            f"{self.path}: scenarios: no scenario {name!r} in this campaign (it has {', '.join(s.name for s in self.scenarios)})"
        )

    @property
    def parameters(self) -> list[str]:
        """The names of the sampled parameters, as they appear in the results (robot.X, plant.X, imu_seed)."""
        names = []
        for table, dists in (("robot", self.robot), ("plant", self.plant)):
            for k, d in dists.items():
                if d.dist != "fixed":
                    names += [f"{table}.{k}[{i}]" for i in range(d.length)] if d.length else [f"{table}.{k}"]
        return names + ["imu_seed"]


def name_hash(name: str) -> int:
    """A stable 32-bit integer of a name (SeedSequence spawn keys; Python's hash() is salted per process)."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:4], "little")


# -- loading --------------------------------------------------------------------------------------
def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file (CampaignError names the file, the key and the value)."""
    path = Path(path)
    if not path.is_file():
        raise CampaignError(f"{path}: campaign file does not exist")
    text = path.read_text()
    ck = _CampaignChecker(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise CampaignError(f"{path}: not valid TOML: {e}") from None
    ck.keys(doc, "", {"description", "scenarios", "samples", "seed"}, {"robot", "plant", "imu_seed", "pushes", "commands", "calibration"})
    description = ck.string(doc["description"], "description")
    scenarios = _scenarios(ck, doc["scenarios"], path)
    samples = _whole(ck, doc["samples"], "samples", 1)
    seed = _whole(ck, doc["seed"], "seed", 0)
    timestep_s = min(_timestep_s(s) for s in scenarios)
    robot = {k: _distribution(ck, v, f"robot.{k}", _robot_checker(ck)) for k, v in _table(ck, doc, "robot").items()}
    plant = {
        k: _distribution(ck, v, f"plant.{k}", lambda key, val: check_plant_value(ck, key, val, timestep_s), PLANT_KEYS.get(k))
        for k, v in _table(ck, doc, "plant").items()
    }
    imu_seed = (
        _distribution(ck, doc["imu_seed"], "imu_seed", lambda key, val: _whole(ck, val, key, 0, IMU_SEED_MAX))
        if "imu_seed" in doc
        else None
    )
    names = [s.name for s in scenarios]
    pushes = _pushes(ck, doc["pushes"], names) if "pushes" in doc else None
    commands = _commands(ck, doc["commands"], scenarios) if "commands" in doc else None
    calibration = doc.get("calibration")
    if calibration is not None and calibration not in CALIBRATIONS:
        raise ck.fail("calibration", f"must be one of {', '.join(CALIBRATIONS)}", calibration)
    return Campaign(path, text, description, scenarios, samples, seed, robot, plant, imu_seed, pushes, commands, calibration)


class _CampaignChecker(_Checker):
    """The scenario format's checks, failing with CampaignError."""

    def fail(self, key: str, msg: str, value: Any = None) -> CampaignError:
        got = "" if value is None else f" (got {value!r})"
        return CampaignError(f"{self.path}: {key}: {msg}{got}")


def _timestep_s(sc: Scenario) -> float:
    from wheelleg import model as wm

    return float(wm.load(sc.scene).opt.timestep)


def _whole(ck: _Checker, value: Any, key: str, lo: int, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        bound = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ck.fail(key, f"must be a whole number {bound}", value)
    return value


def _table(ck: _Checker, doc: dict, key: str) -> dict:
    t = doc.get(key, {})
    if not isinstance(t, dict):
        raise ck.fail(key, f"must be a table ([{key}])", t)
    return t


def _scenarios(ck: _Checker, value: Any, path: Path) -> tuple[Scenario, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ck.fail("scenarios", "must be a non-empty list of scenario names or paths", value)
    out = []
    for i, name in enumerate(value):
        p = Path(name)
        ref = str(path.parent / p) if (p.suffix == ".toml" and not p.is_absolute()) else name
        try:
            out.append(load_scenario(ref))
        except ScenarioError as e:
            raise ck.fail(f"scenarios[{i}]", f"cannot load the scenario: {e}", name) from None
    names = [s.name for s in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ck.fail("scenarios", f"listed twice: {', '.join(dup)}", value)
    return tuple(out)


def _robot_checker(ck: _Checker):
    def check(key: str, value: Any) -> Any:
        try:
            return check_value(key.split(".", 1)[1], value)
        except VariantError as e:
            raise ck.fail(key, e.msg, value) from None

    return check


def _distribution(ck: _Checker, value: Any, key: str, check, kind: Any = None) -> Distribution:
    """A distribution table or a plain value; both ends of its range checked as values of the key."""
    name = key.split(".", 1)[-1]
    if key.startswith("robot.") and name not in SCALAR_KEYS and name not in VECTOR_KEYS:
        raise ck.fail(key, f"unknown robot key; allowed: {', '.join(sorted([*SCALAR_KEYS, *VECTOR_KEYS]))}", value)
    if not isinstance(value, dict):
        return Distribution("fixed", values=(check(key, value),))
    length = 0
    if (key.startswith("robot.") and name in VECTOR_KEYS) or getattr(kind, "kind", None) is tuple:
        # a distribution of a vector key draws each element alone: its ends are checked as every element's
        length = len(kind.default) if kind is not None else len(getattr(RobotVariant(), name))
        whole = check
        check = lambda k, v: whole(k, [v] * length)[0]  # noqa: E731
        kind = None
    dist = value.get("dist")
    if dist not in DISTRIBUTIONS:
        raise ck.fail(f"{key}.dist", f"must be one of {', '.join(DISTRIBUTIONS)}", dist)
    kind_type = getattr(kind, "kind", float) if kind is not None else (int if key == "imu_seed" else float)
    if dist == "choice":
        ck.keys(value, f"{key}.", {"dist", "values"}, set())
        vals = value["values"]
        if not isinstance(vals, list) or not vals:
            raise ck.fail(f"{key}.values", "must be a non-empty list", vals)
        return Distribution("choice", values=tuple(check(f"{key}", v) for v in vals), length=length)
    if kind_type in (bool, str):
        raise ck.fail(f"{key}.dist", 'a true/false or named key takes dist = "choice"', dist)
    integer = kind_type is int
    if dist == "normal":
        ck.keys(value, f"{key}.", {"dist", "mean", "std", "low", "high"}, set())
        mean = ck.number(value["mean"], f"{key}.mean")
        std = ck.number(value["std"], f"{key}.std", positive=True)
    else:
        ck.keys(value, f"{key}.", {"dist", "low", "high"}, set())
        mean = std = 0.0
    if integer and dist != "uniform":
        raise ck.fail(f"{key}.dist", "a whole-number key takes uniform (integers) or choice", dist)
    low, high = check(key, value["low"]), check(key, value["high"])
    if not high >= low:
        raise ck.fail(f"{key}.high", f"must be >= low = {low}", value["high"])
    if dist == "loguniform" and not low > 0:
        raise ck.fail(f"{key}.low", "loguniform needs low > 0", value["low"])
    if dist == "normal" and not low <= mean <= high:
        raise ck.fail(f"{key}.mean", f"must lie in [low, high] = [{low}, {high}]", mean)
    return Distribution(dist, float(low), float(high), mean, std, integer=integer, length=length)


def _pair(ck: _Checker, value: Any, key: str, lo: float = 0.0) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ck.fail(key, "must be [low, high]", value)
    a = ck.number(value[0], f"{key}[0]", lo=lo)
    b = ck.number(value[1], f"{key}[1]", lo=lo)
    if not b >= a:
        raise ck.fail(f"{key}[1]", f"must be >= {a:g}", value[1])
    return (a, b)


def _names(ck: _Checker, value: Any, key: str, known: list[str]) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or any(v not in known for v in value):
        raise ck.fail(key, f"must be a list of this campaign's scenarios ({', '.join(known)})", value)
    return tuple(value)


def _pushes(ck: _Checker, t: Any, names: list[str]) -> Pushes:
    if not isinstance(t, dict):
        raise ck.fail("pushes", "must be a table ([pushes])", t)
    ck.keys(t, "pushes.", {"force_n", "duration_s", "interval_s"}, {"start_s", "probability", "scenarios"})
    duration = _pair(ck, t["duration_s"], "pushes.duration_s")
    if not duration[0] > 0:
        raise ck.fail("pushes.duration_s[0]", "must be > 0", t["duration_s"][0])
    interval = _pair(ck, t["interval_s"], "pushes.interval_s")
    if not interval[1] > 0:
        raise ck.fail("pushes.interval_s[1]", "must be > 0", t["interval_s"][1])
    return Pushes(
        force_n=_pair(ck, t["force_n"], "pushes.force_n"),
        duration_s=duration,
        interval_s=interval,
        start_s=ck.number(t.get("start_s", 1.0), "pushes.start_s", lo=0.0),
        probability=ck.number(t.get("probability", 1.0), "pushes.probability", lo=0.0, hi=1.0),
        scenarios=_names(ck, t["scenarios"], "pushes.scenarios", names) if "scenarios" in t else None,
    )


def _commands(ck: _Checker, t: Any, scenarios: tuple[Scenario, ...]) -> Commands:
    if not isinstance(t, dict):
        raise ck.fail("commands", "must be a table ([commands])", t)
    remote = remote_ranges()
    fields = set(remote)
    ck.keys(t, "commands.", {"scenarios", "interval_s"}, {"start_s", "ramp_s"} | fields)
    names = _names(ck, t["scenarios"], "commands.scenarios", [s.name for s in scenarios])
    for s in scenarios:
        if s.name in names and s.command_source != "command":
            raise ck.fail(
                "commands.scenarios",
                f'{s.name} takes its command from the remote: random set points need command_source = "command"',
                list(names),
            )
    ranges = {}
    for k in sorted(fields & set(t)):
        lo, hi = _pair(ck, t[k], f"commands.{k}", lo=-math.inf)
        rlo, rhi = remote[k]
        if lo < rlo - 1e-9 or hi > rhi + 1e-9:
            raise ck.fail(f"commands.{k}", f"must lie within the remote's range [{rlo:g}, {rhi:g}]", t[k])
        ranges[k] = (lo, hi)
    if not ranges:
        raise ck.fail("commands", f"set the range of at least one field ({', '.join(sorted(fields))})")
    interval = _pair(ck, t["interval_s"], "commands.interval_s")
    if not interval[0] > 0:
        raise ck.fail("commands.interval_s[0]", "must be > 0", t["interval_s"][0])
    return Commands(
        scenarios=names,
        interval_s=interval,
        ranges=ranges,
        start_s=ck.number(t.get("start_s", 1.0), "commands.start_s", lo=0.0),
        ramp_s=ck.number(t.get("ramp_s", 0.5), "commands.ramp_s", lo=0.0),
    )


def remote_ranges(robot: Any = None) -> dict[str, tuple[float, float]]:
    """Set-point ranges of the Command fields the DT7 remote drives (through wheelleg.RemoteMapper)
    on `robot` (a robot folder; None: the active one, `--robot DIR` / $WHEELLEG_ROBOT, else the
    compiled-in reference robot): the leg range is that robot's gain table's."""
    from wheelleg import robot_dir

    active = robot_dir.active(robot)
    key = None if active is None else str(active.path)
    if key not in REMOTE_RANGES:
        import wheelleg

        cfg = wheelleg.RemoteMapper.config_dict(active)

        def r(name: str) -> float:
            return round(float(cfg[name]), 6)  # f32 settings: 0.27000001 -> 0.27

        REMOTE_RANGES[key] = {
            "speed_m_s": (-r("max_speed_m_s"), r("max_speed_m_s")),
            "yaw_rate_rad_s": (-r("max_yaw_rate_rad_s"), r("max_yaw_rate_rad_s")),
            "leg_length_m": (r("leg_min_m"), r("leg_max_m")),
            "pitch_rad": (-r("max_pitch_rad"), r("max_pitch_rad")),
            "roll_rad": (-r("max_roll_rad"), r("max_roll_rad")),
        }
    ranges = REMOTE_RANGES[key]
    assert set(ranges) <= FLOAT_FIELDS
    return ranges
