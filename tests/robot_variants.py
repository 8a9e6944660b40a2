"""Variant robots for the tests: the reference robot's files with every length and mass scaled.

The parameter file is edited line by line (its comments stay), so a variant is what a user
gets from `wheelleg robot init` plus an editor.
"""

from __future__ import annotations

import re
from pathlib import Path

from wheelleg import robot_dir

#: (table, key) of params.toml that are lengths of the robot (the terrain is the world's: kept).
LENGTH_KEYS = {
    "geometry": ("l1_m", "l2_m", "l3_m", "l4_m", "l5_m", "wheel_radius_m", "half_track_m", "leg_plane_y_m", "wheel_width_m"),
    "body": ("size_m", "centre_m", "imu_pos_m", "bumper_radius_m", "bumper_x_m", "bumper_z_m", "bumper_half_length_m"),
    "leg": ("wheel_motor_radius_m", "wheel_motor_length_m", "link_radius_m"),
    "keyframe": ("standing_l0_m",),
}
MASS_KEYS = {"body": ("mass_kg",), "leg": ("thigh_mass_kg", "shank_mass_kg", "wheel_motor_mass_kg"), "wheel": ("mass_kg",)}
#: The design config's leg range scales with the legs.
DESIGN_LENGTH_KEYS = {"sweep": ("l0_min_m", "l0_max_m")}

_LINE = re.compile(r"^(?P<key>\w+)(?P<eq>\s*=\s*)(?P<value>\[[^\]]*\]|[-+0-9.eE]+)(?P<rest>.*)$")


def _scale_value(text: str, factor: float) -> str:
    if text.startswith("["):
        return "[" + ", ".join(f"{float(v) * factor:.6g}" for v in text.strip("[]").split(",")) + "]"
    return f"{float(text) * factor:.6g}"


def scale_toml(text: str, factors: dict[str, dict[str, float]]) -> str:
    """`text` with each (table, key) of `factors` multiplied by its factor; comments kept."""
    table, out = "", []
    for line in text.splitlines():
        head = line.strip()
        if head.startswith("[") and not _LINE.match(head):
            table = head.strip("[]")
        m = _LINE.match(line)
        if m and m["key"] in factors.get(table, {}):
            line = m["key"] + m["eq"] + _scale_value(m["value"], factors[table][m["key"]]) + m["rest"]
        out.append(line)
    return "\n".join(out) + "\n"


def make_variant(path: Path, length_scale: float, mass_scale: float, design_l0_m: tuple[float, float] | None = None) -> Path:
    """`wheelleg robot init` into `path`, then every length x length_scale, every mass x mass_scale;
    the design's leg range scaled too, or `design_l0_m` (m)."""
    robot_dir.init(path)
    params, design = path / robot_dir.PARAMS_FILE, path / robot_dir.DESIGN_FILE
    lengths = {t: dict.fromkeys(keys, length_scale) for t, keys in LENGTH_KEYS.items()}
    for t, keys in MASS_KEYS.items():
        lengths.setdefault(t, {}).update(dict.fromkeys(keys, mass_scale))
    params.write_text(scale_toml(params.read_text(), lengths))
    design.write_text(scale_toml(design.read_text(), {t: dict.fromkeys(k, length_scale) for t, k in DESIGN_LENGTH_KEYS.items()}))
    if design_l0_m is not None:
        text = re.sub(r"(?m)^l0_min_m = \S+", f"l0_min_m = {design_l0_m[0]}", design.read_text())
        design.write_text(re.sub(r"(?m)^l0_max_m = \S+", f"l0_max_m = {design_l0_m[1]}", text))
    return path


#: The two variants the suite runs on: (name, length scale, mass scale, design leg range or None).
#: The smaller robot's range starts at 0.09 m, not 0.75 x 0.11 = 0.0825 m: below it the gain
#: K[0][3] (wheel speed -> wheel torque) bends more than a cubic follows (lqr_design's 1 % check
#: fails with 1.5 %), which is what a user of a small robot meets too.
VARIANTS = (("bigger", 1.25, 1.25, None), ("smaller", 0.75, 0.75, (0.09, 0.2025)))
