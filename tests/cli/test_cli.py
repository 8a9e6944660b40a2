"""`wheelleg` subcommands: behaviour, files written and exit codes (0 pass, 1 fail, 2 bad input)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wheelleg import cli
from wheelleg.sim import Log, ScenarioError, load_scenario, scenario_paths

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


SHORT = """
description = "turn in place, short"
scene = "scene.xml"
duration_s = 2.0
[[command]]
t_s = 0.0
enable = true
[[command]]
t_s = 0.5
yaw_rate_rad_s = 3.0
[[command]]
t_s = 1.1
yaw_rate_rad_s = 0.0
[[criterion]]
label = "90 deg reached"
metric = "yaw_reach_time_s"
window_s = [0.5, 2.0]
params = {{ angle_deg = 90.0 }}
op = "<="
threshold = {threshold}
"""


def _valid(path) -> bool:
    try:
        load_scenario(path)
        return True
    except ScenarioError:
        return False


def test_list_names_every_shipped_scenario(capsys):
    all_valid = all(_valid(p) for p in scenario_paths())
    assert cli.main(["list"]) == (0 if all_valid else 2)
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines] == [p.stem for p in scenario_paths()]
    demo = next(ln for ln in lines if ln.startswith("demo "))
    assert "8.0 s" in demo and "stand up" in demo


def test_run_writes_plot_and_log_and_passes(tmp_path, capsys):
    sc = _write(tmp_path, "short.toml", SHORT.format(threshold=1.0))
    png, npz = tmp_path / "out" / "run.png", tmp_path / "run.npz"
    assert cli.main(["run", str(sc), "--plot", str(png), "--log", str(npz), "--no-noise"]) == 0
    out = capsys.readouterr().out
    assert "short: PASS" in out and "90 deg reached" in out
    assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 20_000
    log = Log.load(npz)
    assert len(log) == 1000  # 2 s at 500 Hz
    assert log.meta["scenario"] == "short"
    assert np.degrees(abs(np.unwrap(log["truth_yaw_rad"])[-1])) > 90.0


def test_failing_scenario_exits_1(tmp_path, capsys):
    sc = _write(tmp_path, "impossible.toml", SHORT.format(threshold=0.01))
    assert cli.main(["run", str(sc)]) == 1
    assert "impossible: FAIL" in capsys.readouterr().out


def test_bad_file_exits_2_naming_file_key_and_value_without_traceback(tmp_path):
    bad = _write(tmp_path, "bad.toml", SHORT.format(threshold=1.0).replace("duration_s = 2.0", "duration_s = -3.5"))
    p = subprocess.run([sys.executable, "-m", "wheelleg", "run", str(bad)], capture_output=True, text=True)
    assert p.returncode == 2
    assert str(bad) in p.stderr and "duration_s" in p.stderr and "-3.5" in p.stderr
    assert "Traceback" not in p.stderr and p.stdout == ""


@pytest.mark.parametrize("target", ["no_such_scenario", "missing/dir/file.toml"])
def test_bad_paths_exit_2(target, capsys):
    assert cli.main(["run", target]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wheelleg: error:") and target in err


def test_unwritable_output_exits_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["run", "s04a_turn_90", "--plot", str(blocker / "x.png")]) == 2
    assert "not a writable directory" in capsys.readouterr().err


def test_demo_passes_and_prints_its_criteria(capsys):
    assert cli.main(["demo"]) == 0
    out = capsys.readouterr().out
    for label in ("balanced within 1.5 s of the stand-up", "speed reached", "90 deg turn done", "stops within 0.25 m"):
        assert label in out
    assert "demo: PASS" in out


def test_suite_subset_in_two_processes(tmp_path, monkeypatch, capsys):
    failing = _write(tmp_path, "impossible.toml", SHORT.format(threshold=0.01))
    monkeypatch.setenv(cli.SUITE_ENV, f"s10_disabled,{failing}")
    assert cli.main(["suite", "--jobs", "2"]) == 1
    out = capsys.readouterr().out
    rows = {ln.split()[0]: ln.split()[2] for ln in out.splitlines() if ln.startswith(("s10_disabled", "impossible"))}
    assert rows == {"s10_disabled": "PASS", "impossible": "FAIL"}
    assert "1 of 2 runs pass" in out and "2 job(s)" in out
    assert cli.main(["suite", "--jobs", "1", "--only", "s10_disabled"]) == 0


def test_suite_writes_the_results_table_over_seeds(tmp_path, capsys):
    """`--seeds 2 --markdown`: every scenario at two seeds, one row per figure (its worst seed), margins."""
    md = tmp_path / "out" / "scenarios.md"
    assert cli.main(["suite", "--jobs", "1", "--seeds", "2", "--only", "s10_disabled", "--markdown", str(md)]) == 0
    out = capsys.readouterr().out
    assert "2 of 2 runs pass" in out
    text = md.read_text()
    assert "seeds 0, 1" in text and "| s10_disabled | falls |" in text
    assert "1 of 1 scenarios pass at every seed (2 runs)" in text


def test_suite_bad_name_exits_2(capsys):
    assert cli.main(["suite", "--only", "nope"]) == 2
    assert "nope" in capsys.readouterr().err


def test_design_forwards_its_arguments(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["design", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "lqr_design" in out and "--check" in out


def test_view_key_help_is_the_code_s_table_and_the_readme_s(monkeypatch, capsys):
    from wheelleg.viewer import gamepad, keys

    assert cli.main(["view", "--keys"]) == 0
    out = capsys.readouterr().out
    assert out == keys.help_text() + "\n" + gamepad.help_text() + "\n"
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert out.rstrip() in readme, "README's key map differs from `wheelleg view --keys`"


def test_view_usage_errors(monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":987")  # the errors come before any window
    assert cli.main(["view", "--rate", "3"]) == 2
    assert "--rate" in capsys.readouterr().err
    assert cli.main(["view", "--remote-serial", "/dev/no-such-tty"]) == 2
    assert "/dev/no-such-tty" in capsys.readouterr().err


def test_view_needs_a_display(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert cli.main(["view", "s01_stand_up"]) == 2
    assert "needs a display" in capsys.readouterr().err


def test_python_dash_m_and_usage_errors():
    p = subprocess.run([sys.executable, "-m", "wheelleg", "list"], capture_output=True, text=True)
    assert p.returncode == 0 and "s01_stand_up" in p.stdout
    p = subprocess.run([sys.executable, "-m", "wheelleg"], capture_output=True, text=True)
    assert p.returncode == 2 and "COMMAND" in p.stderr


def test_design_check_from_the_checkout_root_with_the_console_script():
    """`wheelleg design --check` works from a clone even when the package is installed
    (not editable): lqr_design/ is found from the working directory."""
    from pathlib import Path

    script = Path(sys.executable).with_name("wheelleg")
    if not script.exists():
        pytest.skip(f"no console script next to {sys.executable}")
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run([str(script), "design", "--check"], cwd=root, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "up to date" in done.stdout


def test_suite_counts_known_failures_apart(tmp_path, capsys):
    """A known_failure scenario that fails is KNOWN (exit 0); one that passes is XPASS (exit 1)."""
    known = _write(tmp_path, "known.toml", 'known_failure = "cannot yet"\n' + SHORT.format(threshold=0.01))
    fixed = _write(tmp_path, "fixed.toml", 'known_failure = "was broken"\n' + SHORT.format(threshold=1e9))
    assert cli.main(["suite", "--jobs", "1", "--only", str(known)]) == 0
    assert "KNOWN" in capsys.readouterr().out
    assert cli.main(["suite", "--jobs", "1", "--only", str(fixed)]) == 1
    assert "XPASS" in capsys.readouterr().out
