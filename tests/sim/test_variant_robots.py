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
KNOWN: dict[tuple[str, str], str] = {
    ("bigger", "s16b_fault_wheel_offline"): "the working wheel still coasts at 1.98 rad/s from 3.1 s after the sit-down's "
    "settle brake (13.2 rad/s without it; the reference robot's stops: 0.005 rad/s, the bound 0.02 rad/s): the brake "
    "1.5 N·m s/m stops it but made a slip flag cut the re-arm's rise (1.22 s, bound 1.2 s)",
    ("bigger", "s15_jump_turning"): "the heading after the jump is 0.876 deg off the 229.2 deg asked for at seed 0 "
    "(0.816 at seed 1; bound 0.8) with the gyro's scale calibrated, and 0.810 on the ideal plant: the jump's own yaw "
    "error, which on the reference robot is 0.50 deg ideal (0.08-0.54 typical, seeds 0-3), grows on a robot 25 % "
    "bigger",
}
# Gone: ("bigger", "s13_jump_in_place") — its 2 off-ground "false positives" at seed 0 (4.434 s, 6.932 s)
# were the left wheel skipping in the jump's Recover: off the ground, back for a moment under 8-10 N, off
# again 10-12 ms later; the lift-off was declared in that moment of contact, which s13 no longer counts
# as a false positive (metrics.false_liftoffs skip_s: contacts under 20 ms between two flights).
# Gone: ("bigger", "s22b_governor_yaw_step") — the 11.2 rad/s spin grew a rocking on the 1.25x robot
# (roll 1.59 deg, a wheel at 51.5 rad/s); the governor's spin bound (governor.rs spin_gravity_ratio)
# holds it to 10.1 rad/s.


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
        # KNOWN / XPASS: the reference robot's own known_failure, which this robot fails too / passes
        # (a heavier robot drives through s40i's 6 ms of latency)
        elif verdict not in ("PASS", "BEYOND", "KNOWN", "XPASS"):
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


def test_a_platform_roll_off_is_judged_against_the_reference_robot_at_the_same_froude_number():
    # edges (#20): the variants' 0.5 m/s drops were BEYOND for their pitch inertia (landing tuning);
    # with the push scaled to the robot and softened with the roll-off speed the smaller robot lands off
    # 0.3 and 0.5 m (seeds 0-3: 4/4, 4/4; before 2/4, 1/4). What stays BEYOND is physical: the bigger
    # robot's 0.5 m/s is the reference robot's 0.447 m/s (which lands 0/6 off every platform), the
    # smaller robot's 1 m platform the reference robot's 1.33 m.
    h_ref = 0.23
    assert robot_dir._platform_reasons(1.0, 0.5, h_ref, h_ref) == []
    big = robot_dir._platform_reasons(0.3, 0.5, h_ref, 1.25 * h_ref)
    assert len(big) == 1 and "0.447 m/s" in big[0]
    assert robot_dir._platform_reasons(1.0, 1.0, h_ref, 1.25 * h_ref) == []
    small = robot_dir._platform_reasons(1.0, 0.5, h_ref, 0.75 * h_ref)
    assert len(small) == 1 and "1.33 m drop" in small[0]
    assert robot_dir._platform_reasons(0.5, 0.5, h_ref, 0.75 * h_ref) == []
    # fast enough to clear the edge without the push, the higher drop is no reason
    assert robot_dir._platform_reasons(1.0, 1.0, h_ref, 0.75 * h_ref) == []
