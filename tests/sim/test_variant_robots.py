"""The whole chain on two robots that are not the reference one: `robot init`, edit, `robot
build`, then the suite with `--robot DIR` — every scenario (seed 0) on a robot 25 % bigger and one
25 % smaller in every length and mass (tests/robot_variants.py).

Each scenario passes, or the suite explains why it may not hold on that robot (BEYOND,
wheelleg.robot_dir.explain), or it is one of the failures listed here with their cause (strict:
a listed failure that passes fails this test, so the list cannot go stale).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from wheelleg import cli, robot_dir
from wheelleg.sim import Simulation

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from robot_variants import VARIANTS, make_variant  # noqa: E402

pytest.importorskip("casadi")  # robot build runs the design pipeline

#: (variant, scenario) -> why it fails on that robot, not explained by the suite yet.
KNOWN = {
    ("smaller", "s13_jump_in_place"): "lift-off detected after 20 ms (10 periods) against the 16 ms of the reference robot: "
    "the support-force thresholds (contact.rs, 3 N / 12 N) are absolute, not fractions of the wheel load",
    ("bigger", "s22b_governor_yaw_step"): "|roll| through the 50 rad/s yaw step 2.2 deg against the 1.5 deg bound set on the reference "
    "robot (0.88 deg there); not yet isolated",
    ("smaller", "s11b_support_driving"): "F_N RMS error 0.053 of the static load against 0.05 on the typical plant (reference: 0.048)",
    ("smaller", "s20e_curb_010_v02"): "body contact 0.04 s at the 0.10 m curb at 0.2 m/s: the curb is a third taller against this robot's "
    "hip height, like the 0.15 m curb the reference robot also touches at that speed (s20c)",
}


@pytest.mark.slow
@pytest.mark.parametrize(("name", "length_scale", "mass_scale", "l0_range_m"), VARIANTS, ids=[v[0] for v in VARIANTS])
def test_the_suite_on_a_variant_robot(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name, length_scale, mass_scale, l0_range_m):
    path = make_variant(tmp_path / name, length_scale, mass_scale, l0_range_m)
    robot_dir.build(path)
    monkeypatch.setenv(robot_dir.ENV, str(path))  # what `--robot DIR` does; the suite's workers inherit it
    paths = cli.suite_paths(None)
    results, wall = cli.run_suite(paths, jobs=2, seeds=(0,))
    beyond = cli._beyond(paths)
    table = cli.suite_table(results, wall, 2, beyond)
    print(table)
    unexplained = {}
    for r in results:
        verdict = cli._verdict(r, beyond)
        known = KNOWN.get((name, r.name))
        if known is not None:
            assert verdict == "FAIL", f"{r.name} passes on the {name} robot now: drop it from KNOWN ({known})"
        elif verdict not in ("PASS", "BEYOND", "KNOWN"):  # KNOWN: the reference robot's own known_failure
            unexplained[r.name] = r.failures
    assert not unexplained, f"unexplained failures on the {name} robot: {unexplained}\n{table}"
    # every BEYOND is explained in the output, with the robot's own numbers
    for r in results:
        if cli._verdict(r, beyond) == "BEYOND":
            assert f"  {r.name}: {beyond[r.name]}" in table
    # with the variable set, a Simulation is this robot: its scene, its controller's constants
    sim = Simulation(seed=0)
    assert Path(sim.scene).parent == path.resolve()
    assert sim.controller.robot["total_mass_kg"] == pytest.approx(robot_dir.RobotDir.open(path).controller_data["robot"]["total_mass_kg"])
