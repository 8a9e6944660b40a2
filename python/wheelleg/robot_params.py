"""Read and validate a robot's parameter file (models/params.toml) and its design config
(lqr_design/config.toml): the one loader every reader uses (models/generate.py,
`wheelleg.model.params`, `lqr_design`).

Every key is checked for type and range, then the whole for physical sense: the five-bar
closes over the thigh range, the standing pose is reachable, the design's leg-length
range lies inside the reachable workspace. A bad value raises `ParamError`, whose message
is one line naming the file, the key, the value and the valid range; the command-line
readers print it and exit 2.
"""

from __future__ import annotations

import math
import numbers
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

#: Symmetric thigh angles sampled between the stop and the joint limit for the closure check.
CLOSURE_SAMPLES = 200
#: Margin (m) the proposed design leg range keeps inside the reachable one at each end.
REACH_MARGIN_M = 0.005
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
#: ParamError's value for a key that has none (missing key, unknown table, syntax error).
NO_VALUE = object()


class ParamError(ValueError):
    """A bad robot parameter or design setting: file, key, value and what is valid."""

    def __init__(self, path: Path | str, key: str, value: object, valid: str):
        self.path, self.key, self.value, self.valid = Path(path), key, value, valid
        shown = key if value is NO_VALUE else f"{key} = {value!r}"
        super().__init__(f"{path}: {shown}: {valid}")


@dataclass(frozen=True)
class Spec:
    """Type and range of one key: kind 'float', 'int', 'bool', 'str' or 'floats' (a list).

    The one key checker of the project: params.toml and the design config (here), a robot
    variant's keys (wheelleg.sim.variant) and the plant model's (wheelleg.sim.plant_model)
    are all `Spec`s checked by `check_value`."""

    kind: str = "float"
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False  # lo itself excluded
    length: int | None = None  # 'floats': exact length (None: at least one)
    choices: tuple[str, ...] = ()
    optional: bool = False  # None allowed (a default decided elsewhere)
    doc: str = ""  # what the key means (units), appended to the error

    @property
    def boolean(self) -> bool:
        return self.kind == "bool"

    def describe(self) -> str:
        """What a valid value is, as the error message says it ("a number in [0.1, 10]")."""
        if self.kind == "str":
            return f"one of {', '.join(self.choices)}"
        if self.kind == "bool":
            return "true or false"
        n = "" if self.kind != "floats" else (f"{self.length} numbers, each " if self.length else "a list of numbers, each ")
        what = "an integer" if self.kind == "int" else "a number"
        if self.kind == "floats":
            what = ""
        if not self.lo_open and math.isfinite(self.lo) and math.isfinite(self.hi):
            rng = f"in [{self.lo:g}, {self.hi:g}]"
        else:
            lo = "" if self.lo == -math.inf else f"{'>' if self.lo_open else '>='} {self.lo:g}"
            hi = "" if self.hi == math.inf else f"<= {self.hi:g}"
            rng = " and ".join(s for s in (lo, hi) if s)
        return (n + (what + " " if what else "") + rng).strip() or "a number"

    def valid(self) -> str:
        """The error's "must be ..." text, with the key's meaning."""
        return f"must be {self.describe()}" + (f" ({self.doc})" if self.doc else "") + (" or absent" if self.optional else "")


POS = Spec(lo=0.0, lo_open=True)
NONNEG = Spec(lo=0.0)


def length(hi: float) -> Spec:
    return Spec(lo=0.0, lo_open=True, hi=hi)


def floats(n: int | None, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False) -> Spec:
    return Spec("floats", lo, hi, lo_open, n)


MOTOR = {
    "peak_torque_nm": length(1000.0),
    "rated_torque_nm": length(1000.0),
    "rated_speed_rad_s": length(10000.0),
    "no_load_speed_rad_s": length(10000.0),
    "armature_kgm2": Spec(lo=0.0, hi=1.0),
    "damping_nm_s": Spec(lo=0.0, hi=100.0),
}
SOLREF = floats(2, lo=0.0, lo_open=True)

#: Every key of params.toml: table -> key -> Spec (lengths in m, masses in kg, angles in rad).
PARAMS_SCHEMA: dict[str, dict[str, Spec]] = {
    "geometry": {
        **{f"l{i}_m": length(1.0) for i in range(1, 6)},
        "wheel_radius_m": length(0.5),
        "half_track_m": length(1.0),
        "leg_plane_y_m": length(1.0),
        "wheel_width_m": length(0.5),
        "thigh_stop_rad": Spec(lo=-math.pi / 2, hi=math.pi / 2),
        "thigh_max_rad": Spec(lo=0.0, lo_open=True, hi=math.pi),
    },
    "body": {
        "mass_kg": length(200.0),
        "size_m": floats(3, lo=0.0, lo_open=True, hi=5.0),
        "centre_m": floats(3, lo=-1.0, hi=1.0),
        "imu_pos_m": floats(3, lo=-1.0, hi=1.0),
        "bumper_radius_m": length(0.5),
        "bumper_x_m": length(2.0),
        "bumper_z_m": Spec(lo=-1.0, hi=1.0),
        "bumper_half_length_m": length(2.0),
    },
    "leg": {
        "thigh_mass_kg": length(50.0),
        "shank_mass_kg": length(50.0),
        "wheel_motor_mass_kg": Spec(lo=0.0, hi=50.0),
        "wheel_motor_radius_m": length(0.5),
        "wheel_motor_length_m": length(0.5),
        "link_radius_m": length(0.1),
    },
    "wheel": {"mass_kg": length(50.0)},
    "motor.hip": {**MOTOR, "limit_solref": SOLREF},
    "motor.wheel": MOTOR,
    "contact": {"friction": floats(3, lo=0.0, hi=10.0), "floor_friction": floats(3, lo=0.0, hi=10.0)},
    "sim": {
        "timestep_s": length(0.01),
        "integrator": Spec("str", choices=INTEGRATORS),
        "loop_solref": SOLREF,
        "loop_solimp": floats(5, lo=0.0, hi=10.0),
    },
    "keyframe": {"standing_l0_m": length(2.0)},
    "terrain": {
        "step_height_m": length(5.0),
        "step_x_m": length(100.0),
        "platform_heights_m": floats(None, lo=0.0, lo_open=True, hi=100.0),
        "platform_edge_x_m": length(100.0),
        "slope_deg": Spec(lo=0.0, hi=60.0),
        "bumps_height_range_m": floats(2, lo=0.0, lo_open=True, hi=0.04),
        "bumps_x_range_m": floats(2, lo=-100.0, hi=100.0),
        "bumps_count": Spec("int", lo=0, hi=1000),
        "bumps_seed": Spec("int", lo=0),
        "wall_x_m": length(100.0),
        "wall_height_m": length(100.0),
    },
}

#: Every key of the design config (lqr_design/config.toml); [model] is optional.
CONFIG_SCHEMA: dict[str, dict[str, Spec]] = {
    "sweep": {
        "l0_min_m": length(2.0),
        "l0_max_m": length(2.0),
        "points": Spec("int", lo=4, hi=10000),
        "check_points": Spec("int", lo=2, hi=100000),
    },
    "lqr.q": {k: Spec(lo=0.0) for k in ("theta", "theta_dot", "x", "x_dot", "phi", "phi_dot")},
    "lqr.r": {k: POS for k in ("t", "tp")},
    # the robot the weights were tuned on (optional; both keys when present)
    "lqr.tuned_for": {"total_mass_kg": length(200.0), "standing_l0_m": length(2.0)},
    "model": {"hip_rotor_inertia": Spec("bool")},
    # dlqr (#17 delay-aware gains): the loop's period and latencies, s
    "delay": {
        "control_period_s": Spec(lo=1e-4, hi=0.02),
        "latency_s": Spec(lo=0.0, hi=0.02),
        "wheel_frame_s": Spec(lo=0.0, hi=0.01),
        "hip_frame_s": Spec(lo=0.0, hi=0.01),
        "check_latency_max_s": Spec(lo=0.0, hi=0.02),
        "check_latency_step_s": Spec(lo=1e-5, hi=0.01),
    },
}
OPTIONAL_TABLES = frozenset({"model", "lqr.tuned_for"})


# ---------------------------------------------------------------------------
# reading and per-key checks


def load_toml(path: Path | str) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise ParamError(path, "(file)", NO_VALUE, "no such file")
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ParamError(path, "(TOML syntax)", NO_VALUE, f"not valid UTF-8 TOML: {e}") from None


def _table(doc: dict, dotted: str) -> Any:
    t: Any = doc
    for part in dotted.split("."):
        t = t.get(part) if isinstance(t, dict) else None
    return t


def _is_number(v: object) -> bool:
    """A finite real number, not a bool (numpy scalars count: campaigns draw them)."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)


def check_value(path: Path | str, key: str, v: object, spec: Spec) -> Any:
    """`v` checked against `spec` (ParamError naming `path`, `key`, `v` and the valid range);
    returns it normalised: a float, an int, a tuple of floats ('floats'), a bool, a str or None."""
    bad = ParamError(path, key, v, spec.valid())
    if v is None and spec.optional:
        return None
    if spec.kind == "bool":
        if not isinstance(v, bool):
            raise bad
        return v
    if spec.kind == "str":
        if v not in spec.choices:
            raise bad
        return v
    if spec.kind == "int" and (not isinstance(v, numbers.Integral) or isinstance(v, bool)):
        raise bad
    if spec.kind == "floats" and (not isinstance(v, (list, tuple)) or (len(v) != spec.length if spec.length else not v)):
        raise bad
    values: list = list(cast(list, v)) if spec.kind == "floats" else [v]
    for i, x in enumerate(values):
        if not _is_number(x) or x > spec.hi or x < spec.lo or (spec.lo_open and x == spec.lo):
            raise bad if spec.kind != "floats" else ParamError(path, f"{key}[{i}]", x, spec.valid())
    if spec.kind == "floats":
        return tuple(float(x) for x in values)
    return int(cast(int, v)) if spec.kind == "int" else float(cast(float, v))


def check_schema(doc: dict, path: Path | str, schema: dict[str, dict[str, Spec]], optional: frozenset[str] = frozenset()) -> None:
    """Every table and key present (unless optional), none unknown, each of its type and range."""
    path = Path(path)
    known_top = {t.split(".")[0] for t in schema}
    for top in doc:
        if top not in known_top:
            raise ParamError(path, f"[{top}]", NO_VALUE, f"unknown table; expected {', '.join(sorted(known_top))}")
    for name, keys in schema.items():
        table = _table(doc, name)
        if table is None and name in optional:
            continue
        if not isinstance(table, dict):
            raise ParamError(path, f"[{name}]", NO_VALUE, f"missing table; it holds {', '.join(keys)}")
        for k in table:
            if k not in keys and not (isinstance(table[k], dict) and any(s.startswith(f"{name}.{k}") for s in schema)):
                raise ParamError(path, f"[{name}] {k}", table[k], f"unknown key; expected {', '.join(keys)}")
        for k, spec in keys.items():
            if k not in table:
                if name in optional:
                    continue
                raise ParamError(path, f"[{name}] {k}", NO_VALUE, f"missing; must be {spec.describe()}")
            check_value(path, f"[{name}] {k}", table[k], spec)


# ---------------------------------------------------------------------------
# physical sense


def _five_bar(g: dict):
    from wheelleg._native import FiveBar  # the controller's own kinematics (Rust core)

    return FiveBar(g["l1_m"], g["l2_m"], g["l3_m"], g["l4_m"], g["l5_m"])


def symmetric_l0_m(g: dict, a_rad: float) -> float | None:
    """Leg length L0 (m) with both thighs at angle a below AE, None where the five-bar does not close."""
    try:
        pose = _five_bar(g).forward(math.pi - a_rad, a_rad)
    except ValueError:
        return None
    # the working branch has the axle C below the hips (y down in the leg frame)
    return float(pose.l0) if pose.c[1] > 0.0 else None


def leg_reach_m(g: dict) -> tuple[float, float]:
    """Reachable leg lengths (m): symmetric leg at the thigh stop and at the joint limit."""
    lo, hi = symmetric_l0_m(g, g["thigh_stop_rad"]), symmetric_l0_m(g, g["thigh_max_rad"])
    assert lo is not None and hi is not None, "call check_params first"
    return lo, hi


def _closing_range(g: dict) -> str:
    """The thigh angles (rad) at which the five-bar closes, for the error message."""
    grid = [-math.pi / 2 + k * 1.5 * math.pi / 600 for k in range(601)]
    ok = [a for a in grid if symmetric_l0_m(g, a) is not None]
    return f"the five-bar closes for thigh angles {ok[0]:.3f} to {ok[-1]:.3f} rad" if ok else "the five-bar closes at no thigh angle"


def check_geometry(p: dict, path: Path) -> None:
    g = p["geometry"]
    l1, l2, l3, l4, l5 = (g[f"l{i}_m"] for i in range(1, 6))
    if l5 >= l1 + l2 + l3 + l4:
        raise ParamError(
            path, "[geometry] l5_m", l5, f"must be < l1_m + l2_m + l3_m + l4_m = {l1 + l2 + l3 + l4:g} m (the loop cannot close)"
        )
    if g["thigh_max_rad"] <= g["thigh_stop_rad"]:
        raise ParamError(path, "[geometry] thigh_max_rad", g["thigh_max_rad"], f"must be > thigh_stop_rad = {g['thigh_stop_rad']:g} rad")
    n = CLOSURE_SAMPLES
    a0, a1 = g["thigh_stop_rad"], g["thigh_max_rad"]
    for k in range(n + 1):
        a = a0 + (a1 - a0) * k / n
        if symmetric_l0_m(g, a) is None:
            # which link is off cannot be told from the failure: name all five and the thigh range
            raise ParamError(
                path,
                "[geometry] l1_m..l5_m",
                [l1, l2, l3, l4, l5],
                f"the five-bar does not close (axle below the hips) at thigh angle {a:.4f} rad, inside "
                f"thigh_stop_rad..thigh_max_rad = {a0:g}..{a1:g} rad; with these links {_closing_range(g)}",
            )
    if g["leg_plane_y_m"] >= g["half_track_m"]:
        raise ParamError(
            path,
            "[geometry] leg_plane_y_m",
            g["leg_plane_y_m"],
            f"must be < half_track_m = {g['half_track_m']:g} m (wheel outboard of the leg)",
        )


def check_motor(p: dict, path: Path, name: str) -> None:
    m, key = p["motor"][name], f"[motor.{name}]"
    if m["rated_speed_rad_s"] >= m["no_load_speed_rad_s"]:
        raise ParamError(
            path, f"{key} rated_speed_rad_s", m["rated_speed_rad_s"], f"must be < no_load_speed_rad_s = {m['no_load_speed_rad_s']:g} rad/s"
        )
    if m["rated_torque_nm"] > m["peak_torque_nm"]:
        raise ParamError(path, f"{key} rated_torque_nm", m["rated_torque_nm"], f"must be <= peak_torque_nm = {m['peak_torque_nm']:g} N·m")
    stall = m["rated_torque_nm"] * m["no_load_speed_rad_s"] / (m["no_load_speed_rad_s"] - m["rated_speed_rad_s"])
    if m["peak_torque_nm"] > stall:
        raise ParamError(
            path, f"{key} peak_torque_nm", m["peak_torque_nm"], f"must be <= {stall:.4g} N·m, the stall torque of the rated line"
        )


def check_ranges(p: dict, path: Path) -> None:
    t, si = p["terrain"], p["sim"]
    for key in ("bumps_height_range_m", "bumps_x_range_m"):
        lo, hi = t[key]
        if lo > hi:
            raise ParamError(path, f"[terrain] {key}", t[key], "must be [low, high] with low <= high")
    dmin, dmax, width, mid, power = si["loop_solimp"]
    if not (0.0 < dmin <= dmax < 1.0 and width > 0.0 and 0.0 < mid < 1.0 and power >= 1.0):
        raise ParamError(
            path,
            "[sim] loop_solimp",
            si["loop_solimp"],
            "must be [dmin, dmax, width, midpoint, power] with 0 < dmin <= dmax < 1, width > 0, 0 < midpoint < 1, power >= 1",
        )


def check_standing(p: dict, path: Path) -> None:
    lo, hi = leg_reach_m(p["geometry"])
    l0 = p["keyframe"]["standing_l0_m"]
    if not lo <= l0 <= hi:
        raise ParamError(
            path,
            "[keyframe] standing_l0_m",
            l0,
            f"must lie in the reachable leg-length range [{lo:.4f}, {hi:.4f}] m (thigh_stop_rad..thigh_max_rad)",
        )


def check_params(doc: dict, path: Path | str) -> dict:
    """Validate a parsed params.toml; returns it unchanged."""
    path = Path(path)
    check_schema(doc, path, PARAMS_SCHEMA)
    check_geometry(doc, path)
    for name in ("hip", "wheel"):
        check_motor(doc, path, name)
    check_ranges(doc, path)
    check_standing(doc, path)
    return doc


def load_params(path: Path | str) -> dict:
    """params.toml, parsed and validated (raises ParamError)."""
    return check_params(load_toml(path), path)


# ---------------------------------------------------------------------------
# the design config


def proposed_range_m(reach: tuple[float, float]) -> tuple[float, float]:
    """A design leg range inside the reachable one, REACH_MARGIN_M from each end, at mm steps."""
    lo, hi = reach
    return math.ceil((lo + REACH_MARGIN_M) * 1000.0) / 1000.0, math.floor((hi - REACH_MARGIN_M) * 1000.0) / 1000.0


def check_leg_range(
    path: Path | str, l0_min_m: float, l0_max_m: float, reach: tuple[float, float], standing_l0_m: float | None = None
) -> None:
    """The design's leg range inside the reachable workspace, around the standing pose."""
    lo, hi = reach
    plo, phi = proposed_range_m(reach)
    hint = f"the robot reaches [{lo:.4f}, {hi:.4f}] m; try l0_min_m = {plo:.3f}, l0_max_m = {phi:.3f}"
    if l0_min_m >= l0_max_m:
        raise ParamError(path, "[sweep] l0_min_m", l0_min_m, f"must be < l0_max_m = {l0_max_m:g} m")
    if l0_min_m < lo:
        raise ParamError(path, "[sweep] l0_min_m", l0_min_m, f"outside the reachable leg lengths: {hint}")
    if l0_max_m > hi:
        raise ParamError(path, "[sweep] l0_max_m", l0_max_m, f"outside the reachable leg lengths: {hint}")
    if standing_l0_m is not None and not l0_min_m <= standing_l0_m <= l0_max_m:
        key, val = ("[sweep] l0_min_m", l0_min_m) if standing_l0_m < l0_min_m else ("[sweep] l0_max_m", l0_max_m)
        raise ParamError(path, key, val, f"the range must hold the standing leg length {standing_l0_m:.4f} m; {hint}")


def load_design_config(path: Path | str) -> dict:
    """lqr_design/config.toml, parsed, every key checked for type and range (raises ParamError).

    The leg range against the robot's reach is `check_leg_range`, once the robot is known."""
    doc = load_toml(path)
    check_schema(doc, path, CONFIG_SCHEMA, OPTIONAL_TABLES)
    tuned = doc["lqr"].get("tuned_for")
    for k, spec in CONFIG_SCHEMA["lqr.tuned_for"].items():
        if tuned is not None and k not in tuned:
            raise ParamError(path, f"[lqr.tuned_for] {k}", NO_VALUE, f"missing; must be {spec.describe()} (or remove the table)")
    sweep = doc["sweep"]
    if sweep["l0_min_m"] >= sweep["l0_max_m"]:
        raise ParamError(path, "[sweep] l0_min_m", sweep["l0_min_m"], f"must be < l0_max_m = {sweep['l0_max_m']:g} m")
    return doc
