"""A robot is a folder: its parameter file, its design config, and what `wheelleg robot build`
makes from them (the MJCF robot and scenes, the gains and robot constants as Rust source for
the firmware and as the data file the bindings load at run time).

    DIR/params.toml    the robot (models/params.toml's keys)          you edit
    DIR/design.toml    the LQR design (lqr_design/config.toml's keys) you edit
    DIR/wheelleg.xml, DIR/scene*.xml                                   generated (models/generate.py)
    DIR/gains.rs       GAINS and ROBOT for the firmware                generated (python -m lqr_design)
    DIR/robot.json     the same numbers for wheelleg.Controller(robot=DIR)

`--robot DIR` on the command line sets WHEELLEG_ROBOT=DIR for the process and its workers, so
every Simulation, Controller and scenario of the run uses that robot.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import sys
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from wheelleg import _native
from wheelleg import model as wm
from wheelleg.robot_params import load_design_config, load_params

PARAMS_FILE = "params.toml"
DESIGN_FILE = "design.toml"
GAINS_FILE = "gains.rs"
#: The data file the bindings load (rust/py/src/gains.rs names it).
DATA_FILE: str = _native.ROBOT_DATA_FILE
#: Environment variable naming the robot folder of this process (`--robot DIR`).
ENV = "WHEELLEG_ROBOT"


class RobotDirError(ValueError):
    """A robot folder that is missing, incomplete or not built: one line naming the path."""


def repo_root() -> Path | None:
    """The checkout holding lqr_design/ (the design pipeline ships with a clone, not the package)."""
    here = Path.cwd().resolve()
    for c in (here, *here.parents, Path(__file__).resolve().parents[2]):
        if (c / "lqr_design" / "__main__.py").is_file():
            return c
    return None


def reference_design_config() -> Path:
    root = repo_root()
    if root is None:
        raise RobotDirError("the design config (lqr_design/config.toml) ships with a checkout of the repository: run from a clone")
    return root / "lqr_design" / "config.toml"


@dataclass(frozen=True)
class RobotDir:
    """One robot folder. `controller_data` is what wheelleg.Controller(robot=...) takes."""

    path: Path

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> RobotDir:
        """A built robot folder (raises RobotDirError naming what is missing)."""
        d = cls(Path(path).resolve())
        if not d.path.is_dir():
            raise RobotDirError(f"{d.path}: no such robot folder (make one with `wheelleg robot init {path}`)")
        for name in (PARAMS_FILE, wm.ROBOT_MODEL, DATA_FILE):
            if not (d.path / name).is_file():
                raise RobotDirError(f"{d.path / name}: missing; run `wheelleg robot build {path}`")
        return d

    def __str__(self) -> str:
        return str(self.path)

    @cached_property
    def params(self) -> dict:
        """Its params.toml, validated (ParamError names the file and the key)."""
        return load_params(self.path / PARAMS_FILE)

    @cached_property
    def controller_data(self) -> dict[str, Any]:
        """The generated gains and robot constants (robot.json)."""
        data: dict[str, Any] = json.loads((self.path / DATA_FILE).read_text())
        return data

    @property
    def standing_l0_m(self) -> float:
        return float(self.params["keyframe"]["standing_l0_m"])

    @property
    def l0_range_m(self) -> tuple[float, float]:
        g = self.controller_data["gains"]
        return float(g["l0_min_m"]), float(g["l0_max_m"])

    def scene(self, name: str | Path) -> Path:
        """A scene: a bare name is this robot's (DIR/name), a path is taken as is."""
        p = Path(name)
        return self.path / p if not p.is_absolute() and p.parent == Path(".") else p


def active(robot_dir: str | os.PathLike[str] | RobotDir | None = None) -> RobotDir | None:
    """The robot folder to use: `robot_dir`, else $WHEELLEG_ROBOT, else None (the reference robot)."""
    if isinstance(robot_dir, RobotDir):
        return robot_dir
    if robot_dir is None:
        robot_dir = os.environ.get(ENV) or None
    return None if robot_dir is None else RobotDir.open(robot_dir)


# -- init and build -------------------------------------------------------------------------------
def init(path: Path) -> list[Path]:
    """A new robot folder with copies of the reference robot's params.toml and design config."""
    if path.exists() and any(path.iterdir()):
        raise RobotDirError(f"{path}: exists and is not empty; `wheelleg robot init` makes a new folder")
    path.mkdir(parents=True, exist_ok=True)
    out = [path / PARAMS_FILE, path / DESIGN_FILE]
    shutil.copyfile(wm.models_dir() / PARAMS_FILE, out[0])
    shutil.copyfile(reference_design_config(), out[1])
    return out


def _generate_module():
    """models/generate.py (shipped in the package's models folder, not an importable module)."""
    name = "wheelleg_models_generate"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, wm.models_dir() / "generate.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def build(path: Path) -> list[str]:
    """Validate, generate the MJCF and scenes into `path`, run the design pipeline, write gains.rs
    and robot.json. Returns the lines to print; raises ParamError / RobotDirError / DesignError."""
    params, design = path / PARAMS_FILE, path / DESIGN_FILE
    for f in (params, design):
        if not f.is_file():
            raise RobotDirError(f"{f}: missing; `wheelleg robot init {path}` writes it")
    load_params(params)
    load_design_config(design)
    lines = [f"generated {p}" for p in _generate_module().generate(path, params)]
    root = repo_root()
    if root is None:
        raise RobotDirError("the design pipeline (lqr_design/) ships with a checkout of the repository: run from a clone")
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    from lqr_design.errors import DesignError
    from lqr_design.pipeline import run_design

    try:
        d = run_design(path / wm.ROBOT_MODEL, design)
    except DesignError as e:
        raise RobotDirError(f"{design}: the design failed: {e}") from None
    (path / GAINS_FILE).write_text(d.rust)
    (path / DATA_FILE).write_text(d.data)
    k, m = d.config.scale
    worst = d.latency.worst[0]
    lines += [f"designed {len(d.sweep.l0_m)} leg lengths [{d.config.l0_min_m}, {d.config.l0_max_m}] m in {d.seconds:.1f} s "
              f"(weights scaled to this robot: length x{k:.3f}, mass x{m:.3f}; stable at every checked latency, worst |z| {worst:.4f})",
              f"wrote {path / GAINS_FILE} (firmware: copy it to rust/core/src/gains.rs and build, see README)",
              f"wrote {path / DATA_FILE} (wheelleg.Controller(robot=DIR), --robot DIR)"]  # fmt: skip
    return lines


# -- what a scenario asks of a robot that is not the reference one --------------------------------
#: Relative difference (in mass, or in a length) from the reference robot below which a
#: scenario sized for the reference robot is taken as sized for this one too.
SIZE_TOLERANCE = 0.1
#: Scenes with a step the robot jumps onto, and the scenes the edge push drops off at 0.5 m/s.
STEP_SCENES = frozenset({"scene_step.xml"})


def _hip_height_m(p: dict) -> float:
    """Standing hip height above the floor (m): the standing leg plus the wheel radius."""
    return float(p["keyframe"]["standing_l0_m"] + p["geometry"]["wheel_radius_m"])


def _total_mass_kg(p: dict) -> float:
    leg = p["leg"]
    per_leg = 2 * leg["thigh_mass_kg"] + 2 * leg["shank_mass_kg"] + leg["wheel_motor_mass_kg"] + p["wheel"]["mass_kg"]
    return float(p["body"]["mass_kg"] + 2 * per_leg)


def _differs(a: float, b: float) -> bool:
    return abs(a / b - 1.0) > SIZE_TOLERANCE


def explain(robot: RobotDir, scenario: Any) -> str | None:
    """Why `scenario` (a wheelleg.sim.Scenario) may not hold on `robot` although the controller
    follows it: the scenario is sized for the reference robot (pushes in N, a step of fixed
    height, criteria the reference robot's motion sets), or it needs a tunable that does not
    follow the robot yet. None when the scenario applies as it is. The suite prints the reason
    next to a failure (verdict BEYOND) instead of counting it."""
    ref, own = wm.params(), robot.params
    m_ref, m_own = _total_mass_kg(ref), _total_mass_kg(own)
    h_ref, h_own = _hip_height_m(ref), _hip_height_m(own)
    reasons = []
    if any(d.kind in ("push", "force") for d in scenario.disturbances) and _differs(m_own, m_ref):
        reasons.append(
            f"its pushes (N, N·s) and their pitch bounds are sized for the reference robot's {m_ref:.2f} kg; "
            f"this robot weighs {m_own:.2f} kg ({m_own / m_ref:.0%})"
        )
    if Path(scenario.scene).name in STEP_SCENES:
        step = float(ref["terrain"]["step_height_m"])
        if step / h_own > (1.0 + SIZE_TOLERANCE) * step / h_ref:
            reasons.append(
                f"the {step:.2f} m step is {step / h_own:.0%} of this robot's standing hip height {h_own:.3f} m "
                f"(the reference robot's jump onto it: {step / h_ref:.0%} of {h_ref:.3f} m); a smaller robot jumps lower"
            )
    reasons += _edge_reasons(scenario, ref, own)
    reasons += _support_reasons(scenario, ref, own)
    top_speed = governed_top_speed_m_s(robot)
    asked = max((abs(c.fields.get("speed_m_s", 0.0)) for c in scenario.commands), default=0.0)
    if asked > top_speed:
        reasons.append(
            f"it commands {asked:.2f} m/s, beyond the {top_speed:.2f} m/s the command governor allows this robot "
            "(its wheels' no-load rim speed less the balance's headroom): the robot drives at that limit"
        )
    return "; ".join(reasons) or None


def _platform_height_m(scene: str) -> float | None:
    """The height (m) of a generated platform scene (scene_platform_010.xml: 0.10 m), else None."""
    stem = Path(scene).stem
    if not stem.startswith("scene_platform_"):
        return None
    return int(stem.rsplit("_", 1)[1]) / 100.0


def _edge_reasons(scenario: Any, ref: dict, own: dict) -> list[str]:
    """Rolling off a curb or a platform: what of it is sized for the reference robot."""
    height = _platform_height_m(scenario.scene)
    if height is None:
        return []
    speed = max((c.fields.get("speed_m_s", 0.0) for c in scenario.commands), default=0.0)
    h_ref, h_own = _hip_height_m(ref), _hip_height_m(own)
    out = []
    if height < h_ref and height / h_own > (1.0 + SIZE_TOLERANCE) * height / h_ref:
        # a curb: the rear shanks and bumper reach below the hips; the reference robot's own
        # limit is s20c (0.15 m at 0.2 m/s, 65 % of its hip height: shanks on the corner)
        out.append(
            f"the {height:.2f} m curb is {height / h_own:.0%} of this robot's standing hip height {h_own:.3f} m "
            f"({height / h_ref:.0%} of the reference robot's {h_ref:.3f} m, which already touches a curb of "
            f"{0.15 / h_ref:.0%} at 0.2 m/s, s20c): its rear shanks and bumper meet the corner"
        )
    if height >= h_ref:
        out += _platform_reasons(height, speed, h_ref, h_own)
    return out


#: The slowest roll-off speed (m/s) from which the reference robot lands off every platform
#: (results/drop_sweep.md, 6 seeds: 6/6 off 0.3 / 0.5 m, 5/6 off 1 m at 0.5 m/s; at 0.45 m/s
#: 0/6 off each: the rear of the body meets the edge's corner for 34-52 ms).
REF_SLOWEST_ROLL_OFF_M_S = 0.5
#: The highest platform (m) the reference robot is shown to land from (the sweep's 1.0 m).
REF_HIGHEST_PLATFORM_M = 1.0


def _platform_reasons(height: float, speed: float, h_ref: float, h_own: float) -> list[str]:
    """Rolling off a platform, compared with the reference robot at the same Froude number: a
    similar robot makes the same motion at the speed scaled by √(h_own / h_ref) (the fall to the
    edge's height takes √(2h/g), the overhang to pass it is ∝ h) and off the height scaled by
    h_own / h_ref (edge::EdgeScale scales the push the same way)."""
    out = []
    speed_ref = speed * math.sqrt(h_ref / h_own)
    height_ref = height * h_ref / h_own
    if 0.0 < speed_ref < REF_SLOWEST_ROLL_OFF_M_S * (1.0 - 0.01):
        # measured on the 1.25x variant of tests/robot_variants.py (seeds 0-3, 0.5 m/s): off 0.3 / 0.5 /
        # 1 m 3/4, 1/4, 0/4 (its rear bumper on the platform's top at the edge); the reference robot at
        # 0.447 m/s 0/6 off each
        out.append(
            f"rolling off at {speed:.2f} m/s is, for this robot's hip height {h_own:.3f} m, the reference robot's "
            f"{speed_ref:.3f} m/s (speed / √(g·h)), slower than the slowest roll-off it lands from "
            f"({REF_SLOWEST_ROLL_OFF_M_S} m/s; at 0.447 m/s 0/6 off 0.3, 0.5 and 1 m: the rear of the body meets "
            "the edge's corner before it has passed it)"
        )
    if height_ref > REF_HIGHEST_PLATFORM_M * (1.0 + 0.01) and speed_ref < REF_CLEARS_UNAIDED_M_S:
        # measured on the 0.75x variant (seeds 0-3, 0.5 m/s): off 1 m 0/4 (lands nose-up, the body on the
        # floor), off 0.3 / 0.5 m 4/4
        out.append(
            f"the {height:.2f} m platform is, for this robot's hip height {h_own:.3f} m, a {height_ref:.2f} m drop "
            f"for the reference robot, higher than the {REF_HIGHEST_PLATFORM_M} m it is shown to land from after "
            "the edge push: the push's nose-up spin has the longer fall to run on"
        )
    return out


#: From this roll-off speed (m/s) the reference robot's rear clears the edge without the push
#: (results/drop_sweep.md: every platform 6/6 from 0.75 m/s), so the push's spin does not come in.
REF_CLEARS_UNAIDED_M_S = 0.75


#: The support-force scenarios (s11a-c) judge the estimate by its error relative to the static wheel load.
SUPPORT_METRIC = "support_rms_err_frac"


def _support_reasons(scenario: Any, ref: dict, own: dict) -> list[str]:
    """The F_N estimate's error is the hip motors' torque-reading error over the leg's lever: the
    same motors on a lighter robot with shorter legs weigh more against its wheel load."""
    if not any(c.metric == SUPPORT_METRIC for c in scenario.criteria):
        return []
    share = (_total_mass_kg(ref) * float(ref["keyframe"]["standing_l0_m"])) / (
        _total_mass_kg(own) * float(own["keyframe"]["standing_l0_m"])
    )
    if share <= 1.0 + SIZE_TOLERANCE:
        return []
    return [
        f"its support-force criteria are relative to the static wheel load, and the F_N estimate's error comes from the "
        f"hip motors' torque readings (the same motors, the typical plant's offsets in N·m) over the leg's lever: on this "
        f"robot's load x standing leg that error weighs {share:.2f}x what it does on the reference robot "
        "(measured on the smaller variant, seed 0: F_N RMS error 0.053 of the load against the reference's 0.048; "
        "one false lift-off on the bumps)"
    ]


def governed_top_speed_m_s(robot: RobotDir) -> float:
    """The speed the controller's command governor allows `robot` driving straight (m/s): the
    controller's own figure (telemetry `gov_speed_max_m_s`, from its robot constants)."""
    ctrl = _native.Controller(robot=robot.controller_data)
    _, tel = ctrl.step(_native.SensorFrame(), _native.Command(), 0.002)
    return float(tel[list(_native.TELEMETRY_NAMES).index("gov_speed_max_m_s")])
