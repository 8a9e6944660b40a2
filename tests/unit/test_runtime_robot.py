"""A robot's gains and constants at run time: wheelleg.Controller(robot=...) and robot folders."""

from __future__ import annotations

import copy
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import wheelleg
from wheelleg import model as wm
from wheelleg import robot_dir

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from robot_variants import VARIANTS, make_variant  # noqa: E402

pytest.importorskip("casadi")  # the design pipeline (robot build)


def compiled_in_data() -> dict:
    """The compiled-in robot as the data file's structure."""
    return {
        "gains": {
            "l0_min_m": wheelleg.L0_MIN_M,
            "l0_max_m": wheelleg.L0_MAX_M,
            "period_s": wheelleg.GAIN_PERIOD_S,
            "coeffs": wheelleg.GAIN_COEFFS.tolist(),
            "history_coeffs": wheelleg.GAIN_HISTORY_COEFFS.tolist(),
        },
        "robot": dict(wheelleg.ROBOT),
    }


def standing_frame(hip_stop_rad: float) -> wheelleg.SensorFrame:
    q = 0.6 - hip_stop_rad  # thigh 0.6 rad below AE on both hips
    sign, zero = np.array([1, 1, -1, -1]), np.array([0.0, 0.0, 0.3, -0.3])
    return wheelleg.SensorFrame(hip_angle_rad=list(sign * q + zero))


def run(controller: wheelleg.Controller, hip_stop_rad: float, steps: int = 300) -> np.ndarray:
    cmd = wheelleg.Command(enable=True, leg_length_m=wheelleg.ROBOT["standing_l0_m"])
    out = [controller.step(standing_frame(hip_stop_rad), cmd, 0.002) for _ in range(steps)]
    return np.array([np.concatenate([t, tel]) for t, tel in out])


def test_the_compiled_in_robot_as_data_is_the_same_controller() -> None:
    stop = wheelleg.ROBOT["hip_stop_rad"]
    np.testing.assert_array_equal(run(wheelleg.Controller(robot=compiled_in_data()), stop), run(wheelleg.Controller(), stop))
    c = wheelleg.Controller(robot=compiled_in_data())
    assert c.l0_range_m == (wheelleg.L0_MIN_M, wheelleg.L0_MAX_M)
    assert c.robot == wheelleg.ROBOT


def test_another_robots_constants_reach_the_controller() -> None:
    data = compiled_in_data()
    data["robot"]["hip_stop_rad"] = 0.2
    data["gains"]["l0_min_m"], data["gains"]["l0_max_m"] = 0.12, 0.25
    c = wheelleg.Controller(robot=data)
    assert c.l0_range_m == pytest.approx((0.12, 0.25))
    assert c.robot["hip_stop_rad"] == pytest.approx(0.2)
    # Same motor readings, another hip stop: other leg angles, so other torques.
    stop = wheelleg.ROBOT["hip_stop_rad"]
    assert not np.array_equal(run(c, stop, 50), run(wheelleg.Controller(), stop, 50))
    # ... and the same leg angles (readings shifted by the stop) give the default's first torques.
    np.testing.assert_allclose(run(wheelleg.Controller(robot=compiled_in_data()), stop, 1), run(wheelleg.Controller(), stop, 1))


def test_the_remote_and_the_command_default_follow_the_robot() -> None:
    data = compiled_in_data()
    data["robot"]["standing_l0_m"] = 0.15
    data["gains"]["l0_min_m"], data["gains"]["l0_max_m"] = 0.09, 0.2
    cfg = wheelleg.RemoteMapper.config_dict(data)
    assert (cfg["leg_min_m"], cfg["leg_max_m"], cfg["leg_start_m"]) == pytest.approx((0.09, 0.2, 0.15))
    ref = wheelleg.RemoteMapper.config_dict()
    assert (ref["leg_min_m"], ref["leg_start_m"]) == pytest.approx((wheelleg.L0_MIN_M, wheelleg.ROBOT["standing_l0_m"]))
    assert wheelleg.RemoteMapper(data).update(None, 0.002).leg_length_m == pytest.approx(0.15)
    # Command()'s leg length None is the stepping controller's robot's standing leg
    c, stop = wheelleg.Controller(robot=data), wheelleg.ROBOT["hip_stop_rad"]
    by_default = [c.step(standing_frame(stop), wheelleg.Command(enable=True), 0.002)[1] for _ in range(50)]
    c.reset()
    explicit = [c.step(standing_frame(stop), wheelleg.Command(enable=True, leg_length_m=0.15), 0.002)[1] for _ in range(50)]
    np.testing.assert_array_equal(by_default, explicit)
    c.reset()
    other = [c.step(standing_frame(stop), wheelleg.Command(enable=True, leg_length_m=0.18), 0.002)[1] for _ in range(50)]
    assert not np.array_equal(by_default, other)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d["robot"].pop("wheel_radius_m"), "wheel_radius_m: missing"),
        (lambda d: d["robot"].update(body_mass_kg=-1.0), "body_mass_kg: must be > 0, got -1"),
        (lambda d: d["gains"].update(l0_max_m=0.05), "l0_max_m: must exceed l0_min_m"),
        (lambda d: d["gains"]["coeffs"][0].pop(), "coeffs: must be 2×6×4 numbers"),
        (lambda d: d["gains"]["coeffs"][1][2].__setitem__(0, float("nan")), "coeffs: must be finite"),
        (lambda d: d["gains"].pop("history_coeffs"), "history_coeffs: missing"),
        (lambda d: d["gains"]["history_coeffs"][0].pop(), "history_coeffs: must be 2×4×4 numbers"),
        (lambda d: d["gains"].update(period_s=0.0), "period_s: must be > 0"),
    ],
)
def test_bad_robot_data_names_the_key(edit, match: str) -> None:
    data = copy.deepcopy(compiled_in_data())
    edit(data)
    with pytest.raises(ValueError, match=match):
        wheelleg.Controller(robot=data)


def test_a_folder_that_is_not_built_says_so(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"robot\.json: cannot read the robot's data file"):
        wheelleg.Controller(robot=tmp_path)
    with pytest.raises(robot_dir.RobotDirError, match="no such robot folder"):
        robot_dir.RobotDir.open(tmp_path / "nope")


@pytest.fixture(scope="module")
def reference_dir(tmp_path_factory: pytest.TempPathFactory) -> robot_dir.RobotDir:
    """The reference robot, as a user makes it: robot init, robot build (no edits)."""
    path = tmp_path_factory.mktemp("reference") / "robot"
    robot_dir.init(path)
    robot_dir.build(path)
    return robot_dir.RobotDir.open(path)


def test_building_the_reference_robot_gives_the_compiled_in_one(reference_dir: robot_dir.RobotDir) -> None:
    data = reference_dir.controller_data
    np.testing.assert_allclose(np.array(data["gains"]["coeffs"]), wheelleg.GAIN_COEFFS, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.array(data["gains"]["history_coeffs"]), wheelleg.GAIN_HISTORY_COEFFS, rtol=1e-5, atol=1e-6)
    assert data["gains"]["period_s"] == pytest.approx(wheelleg.GAIN_PERIOD_S)
    assert data["robot"] == pytest.approx(wheelleg.ROBOT, rel=1e-6)
    # the Rust source for the firmware is the committed one (same numbers, same shape)
    committed = (Path(__file__).resolve().parents[2] / "rust" / "core" / "src" / "gains.rs").read_text()
    assert (reference_dir.path / robot_dir.GAINS_FILE).read_text().split("\n", 2)[2] == committed.split("\n", 2)[2]
    assert (reference_dir.path / wm.ROBOT_MODEL).read_text() == (wm.models_dir() / wm.ROBOT_MODEL).read_text()
    for scene in wm.SCENES:
        assert (reference_dir.path / scene).is_file()
    assert json.loads((reference_dir.path / robot_dir.DATA_FILE).read_text())["generated_by"] == "python -m lqr_design"


def test_a_simulation_of_a_robot_folder_uses_its_scene_motors_and_controller(reference_dir: robot_dir.RobotDir) -> None:
    sim = wheelleg.sim.Simulation(robot_dir=reference_dir.path, seed=0)
    assert Path(sim.scene) == reference_dir.path / "scene.xml"
    assert isinstance(sim.controller, wheelleg.Controller) and sim.controller.robot == pytest.approx(wheelleg.ROBOT)
    assert sim.command["leg_length_m"] == pytest.approx(reference_dir.standing_l0_m)


def test_a_smaller_robot_builds_and_balances(tmp_path: Path) -> None:
    """25 % shorter and lighter: its own leg range, its own standing leg, and it stands up and holds."""
    name, length_scale, mass_scale, l0_range_m = VARIANTS[1]
    path = make_variant(tmp_path / name, length_scale, mass_scale, l0_range_m)
    lines = robot_dir.build(path)
    assert any("robot.json" in line for line in lines)
    d = robot_dir.RobotDir.open(path)
    assert d.l0_range_m == pytest.approx(l0_range_m, abs=1e-6)
    assert d.standing_l0_m == pytest.approx(0.75 * wheelleg.ROBOT["standing_l0_m"])
    c = wheelleg.Controller(robot=d)
    assert c.robot["total_mass_kg"] == pytest.approx(0.75 * wheelleg.ROBOT["total_mass_kg"], rel=0.01)
    result = wheelleg.sim.run_scenario("s02_balance_rest", seed=0, robot_dir=d)
    assert result.passed, result.report()


def test_a_bad_installed_parameter_file_is_one_line_at_import(tmp_path: Path) -> None:
    """A copy of the installed package with a five-bar that cannot close: `import wheelleg` says so in one line, exit 2."""
    import subprocess

    pkg = Path(wheelleg.__file__).resolve().parent
    shutil.copytree(pkg, tmp_path / "wheelleg")
    params = tmp_path / "wheelleg" / "models" / "params.toml"
    params.write_text(params.read_text().replace(f"l2_m = {wm.params()['geometry']['l2_m']}", "l2_m = 0.05", 1))
    proc = subprocess.run([sys.executable, "-c", "import wheelleg"], cwd=tmp_path, capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "params.toml: [geometry] l1_m..l5_m = [" in lines[0] and "does not close" in lines[0], proc.stderr


def test_robot_init_and_build_on_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from wheelleg import cli

    monkeypatch.setenv(robot_dir.ENV, "")  # `--robot` sets it for the process: restored after the test

    d = tmp_path / "mine"
    assert cli.main(["robot", "init", str(d)]) == 0
    assert (d / "params.toml").read_text() == (wm.models_dir() / "params.toml").read_text()
    assert "[sweep]" in (d / "design.toml").read_text() and "#" in (d / "design.toml").read_text()  # comments kept
    assert cli.main(["robot", "init", str(d)]) == 2  # not over an existing robot
    assert "exists and is not empty" in capsys.readouterr().err
    assert cli.main(["run", "s02_balance_rest", "--robot", str(d)]) == 2  # not built yet
    assert "robot build" in capsys.readouterr().err
    # a bad value: one line naming the file, the key, the value
    params = d / "params.toml"
    good = params.read_text()
    params.write_text(good.replace(f"standing_l0_m = {wm.params()['keyframe']['standing_l0_m']}", "standing_l0_m = 0.40"))
    assert cli.main(["robot", "build", str(d)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{params}: [keyframe] standing_l0_m = 0.4: must lie in the reachable" in err[0]
    params.write_text(good)
    assert cli.main(["robot", "build", str(d)]) == 0
    out = capsys.readouterr().out
    assert "robot.json" in out and "gains.rs" in out
    assert cli.main(["run", "s02_balance_rest", "--robot", str(d)]) == 0
    assert "PASS" in capsys.readouterr().out
