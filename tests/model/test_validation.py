"""Bad values in models/params.toml and lqr_design/config.toml: one-line errors naming the file,
the key, the value and the valid range, exit code 2 from the command lines, no traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from wheelleg import model as wm
from wheelleg.robot_params import ParamError, leg_reach_m, load_design_config, load_params

REPO = Path(__file__).resolve().parents[2]
PARAMS = wm.models_dir() / "params.toml"
CONFIG = REPO / "lqr_design" / "config.toml"
MODEL = REPO / "models" / "wheelleg.xml"


def _reach() -> str:
    lo, hi = leg_reach_m(wm.params()["geometry"])
    return f"[{lo:.4f}, {hi:.4f}] m"


# (text in params.toml, its replacement, fragments the message must hold besides the file)
PARAMS_CASES = [
    (
        "l2_m = 0.18",
        "l2_m = 0.05",
        ("[geometry] l1_m..l5_m = [0.11, 0.05, 0.18, 0.11, 0.09]", "does not close", "closes for thigh angles 0.8"),
    ),
    ("standing_l0_m = 0.18", "standing_l0_m = 0.40", ("[keyframe] standing_l0_m = 0.4", f"reachable leg-length range {_reach()}")),
    ("standing_l0_m = 0.18", "standing_l0_m = 0.05", ("[keyframe] standing_l0_m = 0.05", _reach())),
    ("thigh_max_rad = 1.45", "thigh_max_rad = 0.05", ("[geometry] thigh_max_rad = 0.05", "must be > thigh_stop_rad = 0.10472")),
    (
        "thigh_max_rad = 1.45",
        "thigh_max_rad = 3.0",
        ("[geometry] l1_m..l5_m", "does not close", "thigh_stop_rad..thigh_max_rad = 0.10472..3 rad"),
    ),
    ("mass_kg = 2.839", 'mass_kg = "heavy"', ("[body] mass_kg = 'heavy'", "must be a number > 0 and <= 200")),
    ("wheel_width_m = 0.03", "wheel_width_m = [0.03]", ("[geometry] wheel_width_m = [0.03]", "must be a number > 0")),
    ("timestep_s = 0.001", "timestep_s = -0.001", ("[sim] timestep_s = -0.001", "> 0 and <= 0.01")),
    ("size_m = [0.26, 0.20, 0.08]", "size_m = [0.26, 0.20]", ("[body] size_m = [0.26, 0.2]", "3 numbers, each > 0")),
    ('integrator = "implicitfast"', 'integrator = "rk45"', ("[sim] integrator = 'rk45'", "one of Euler, RK4, implicit, implicitfast")),
    ("bumps_count = 60", "bumps_count = 60.5", ("[terrain] bumps_count = 60.5", "an integer in [0, 1000]")),
    ("bumps_x_range_m = [0.5, 3.5]", "bumps_x_range_m = [3.5, 0.5]", ("[terrain] bumps_x_range_m", "low <= high")),
    ("l5_m = 0.09", "l5_m = 0.09\nl6_m = 0.1", ("[geometry] l6_m = 0.1", "unknown key")),
    ("wheel_radius_m = 0.05\n", "", ("[geometry] wheel_radius_m: missing; must be a number > 0",)),
    ("leg_plane_y_m = 0.12", "leg_plane_y_m = 0.2", ("[geometry] leg_plane_y_m = 0.2", "< half_track_m = 0.1577")),
    (
        "rated_speed_rad_s = 25.13274122871834",
        "rated_speed_rad_s = 40.0",
        ("[motor.hip] rated_speed_rad_s = 40.0", "< no_load_speed_rad_s = 30.997"),
    ),
    ("peak_torque_nm = 12.0", "peak_torque_nm = 30.0", ("[motor.hip] peak_torque_nm = 30.0", "stall torque")),
    ("[terrain]", "[terain]", ("[terain]: unknown table; expected body",)),
    ("l1_m = 0.11", "l1_m = 0.11 0.12", ("(TOML syntax): not valid UTF-8 TOML", "line 9")),
]

# (text in config.toml, its replacement, fragments)
CONFIG_CASES = [
    ("l0_min_m = 0.11", "l0_min_m = 0.05", ("[sweep] l0_min_m = 0.05", f"reaches {_reach()}", "try l0_min_m = 0.110, l0_max_m = 0.274")),
    ("l0_max_m = 0.27", "l0_max_m = 0.29", ("[sweep] l0_max_m = 0.29", "outside the reachable leg lengths", "l0_max_m = 0.274")),
    ("l0_min_m = 0.11", "l0_min_m = 0.19", ("[sweep] l0_min_m = 0.19", "standing leg length 0.1800 m")),
    ("l0_min_m = 0.11", "l0_min_m = 0.28", ("[sweep] l0_min_m = 0.28", "must be < l0_max_m = 0.27")),
    ("points = 50 ", "points = 2 ", ("[sweep] points = 2", "an integer in [4, 10000]")),
    ("points = 50 ", "points = 50.5 ", ("[sweep] points = 50.5", "an integer")),
    ("tp = 0.25", "tp = 0.0", ("[lqr.r] tp = 0.0", "> 0")),
    ("\nt = 1.0", "\nt = -1.0", ("[lqr.r] t = -1.0", "> 0")),
    ("x_dot = 10.0", "x_dot = -10.0", ("[lqr.q] x_dot = -10.0", ">= 0")),
    ("phi_dot = 1.0", "phi_dot = 1.0\npsi = 1.0", ("[lqr.q] psi = 1.0", "unknown key")),
    ("hip_rotor_inertia = false", 'hip_rotor_inertia = "no"', ("[model] hip_rotor_inertia = 'no'", "true or false")),
]


def _bad_copy(src: Path, tmp_path: Path, old: str, new: str) -> Path:
    text = src.read_text()
    assert old in text, f"{old!r} not in {src}"
    out = tmp_path / src.name
    out.write_text(text.replace(old, new, 1))
    return out


def _assert_one_line(stderr: str, path: Path, fragments) -> None:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    assert str(path) in lines[0], lines[0]
    for f in fragments:
        assert f in lines[0], (f, lines[0])


def test_the_shipped_files_are_valid():
    assert load_params(PARAMS)["keyframe"]["standing_l0_m"] == pytest.approx(0.18)
    assert load_design_config(CONFIG)["sweep"]["points"] >= 4


@pytest.mark.parametrize(("old", "new", "fragments"), PARAMS_CASES, ids=[c[1].split("\n")[-1] or c[0].strip() for c in PARAMS_CASES])
def test_bad_params_value(tmp_path, old, new, fragments):
    bad = _bad_copy(PARAMS, tmp_path, old, new)
    with pytest.raises(ParamError) as e:
        load_params(bad)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{bad}: ")
    for f in fragments:
        assert f in msg, (f, msg)


@pytest.mark.parametrize(("old", "new", "fragments"), PARAMS_CASES[:3])
def test_generate_cli_exits_2(tmp_path, old, new, fragments):
    bad = _bad_copy(PARAMS, tmp_path, old, new)
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, str(REPO / "models" / "generate.py"), "--params", str(bad), str(out)], capture_output=True, text=True
    )
    assert r.returncode == 2, r.stderr
    _assert_one_line(r.stderr, bad, fragments)
    assert not out.exists() or not any(out.iterdir()), "nothing is written for a bad parameter"


@pytest.mark.parametrize(("old", "new", "fragments"), CONFIG_CASES, ids=[c[1].strip() for c in CONFIG_CASES])
def test_bad_design_config_exits_2(tmp_path, old, new, fragments):
    bad = _bad_copy(CONFIG, tmp_path, old, new)
    r = subprocess.run(
        [sys.executable, "-m", "lqr_design", "--config", str(bad), "--out", str(tmp_path / "g.rs")],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2, r.stderr
    _assert_one_line(r.stderr, bad, fragments)
    assert not (tmp_path / "g.rs").exists()
