"""Platform drops and curbs beyond the scenario files (wheelleg.sim.drop_sweep): every height
(curbs 0.10 and 0.15 m, platforms 0.3, 0.5 and 1.0 m) at roll-off speeds 0.2-1.5 m/s, six
IMU-noise seeds each, judged by the criteria of the height's scenario file (s20 curbs: also no
body contact).

The committed table results/drop_sweep.md (`wheelleg sweep --markdown results/drop_sweep.md`)
is the claim: every cell it shows as landing (at least 5 of 6 seeds) must still land at 5 of 6
or more. The gaps (see the README's Limits) are recorded, not held. A cell the committed table
does not have yet (the sweep grew) is reported, not held, until the table is regenerated.
This run's table goes to results/local/drop_sweep.md (ignored by git).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from wheelleg.sim import drop_sweep

#: the edge machine's telemetry codes (EdgeState::code, the order of EdgeState::ALL)
EDGE_CODES = {name: code for code, name in enumerate(("Ground", "Landed", "Push", "Tuck", "Brace", "Fall"))}

#: a cell that lands at this many seeds or more is a claim the sweep holds
LANDS = drop_sweep.LANDS


@pytest.mark.slow
def test_drop_sweep(request):
    root = Path(request.config.rootpath)
    claimed = drop_sweep.parse_markdown((root / "results" / "drop_sweep.md").read_text())
    landed = drop_sweep.sweep()
    out = root / "results" / "local" / "drop_sweep.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(drop_sweep.markdown(landed, len(drop_sweep.SEEDS), "pytest tests/sim/test_drop_robustness.py"))
    assert set(claimed) <= set(landed), "results/drop_sweep.md has cells the sweep no longer runs: rewrite it"
    short = {cell: n for cell, n in landed.items() if claimed.get(cell, 0) >= LANDS and n < LANDS}
    assert not short, f"claimed landing cells (>= {LANDS}/6 in results/drop_sweep.md) now below it: {short}"


def test_slow_roll_offs_drive_long_enough_to_reach_the_edge_at_speed():
    # At 0.2 m/s the base file's 2.2 s drive would end 0.44 m out, before the edge (0.6 m):
    # the drive is lengthened to DRIVE_M and everything after it moves with it.
    base = drop_sweep.load_scenario(drop_sweep.BASES["015"])
    slow = drop_sweep.at_speed(drop_sweep.BASES["015"], 0.2)
    drive = [c for c in slow.commands if c.fields.get("speed_m_s") == 0.2]
    stop = [c for c in slow.commands if c.fields.get("speed_m_s") == 0.0]
    assert drive and stop
    assert 0.2 * (stop[0].t_s - drive[0].t_s) == pytest.approx(drop_sweep.DRIVE_M)
    shift = slow.duration_s - base.duration_s
    assert shift > 0
    assert [c.window_s for c in slow.criteria] == [
        pytest.approx((c.window_s[0] + (shift if c.window_s[0] > drive[0].t_s else 0.0), c.window_s[1] + shift)) for c in base.criteria
    ]
    # At the base file's speed and faster nothing moves.
    for v in (0.5, 1.5):
        fast = drop_sweep.at_speed(drop_sweep.BASES["015"], v)
        assert fast.duration_s == base.duration_s
        assert [c.t_s for c in fast.commands] == [c.t_s for c in base.commands]


def test_a_cell_below_five_of_six_says_what_fails_and_how_close_the_robot_gets():
    # The 0.15 m curb at 0.5 m/s: the push spins the body onto the corner (s20b, a known
    # failure), so the table's notes name the criterion and the contact time the robot gets down to.
    cells = drop_sweep.sweep_cells(heights=("015",), speeds_m_s=(0.5,), seeds=(0,))
    cell = cells["015", 0.5]
    assert cell.passed == 0
    assert cell.failed.get("no body contact (curb edge or road)") == 1
    label, unit, lo, hi = cell.figures["body_contact_s"]
    assert unit == "s" and 0.0 < lo <= hi
    text = drop_sweep.markdown(drop_sweep.landed(cells), 1, "test", cells)
    assert "- 0.15 m at 0.5 m/s (0/1): fails: no body contact (curb edge or road) 1/1" in text
    assert f"{label} {lo:.3g} s" in text
    assert f"first body contact (seed 0): {drop_sweep.REAR_GEOM} " in text, "the notes name the mechanism"
    assert drop_sweep.parse_markdown(text) == {("015", 0.5): 0}, "the notes do not disturb the table"


def test_a_slow_roll_off_names_its_first_body_contact_and_a_clean_one_has_none():
    # Off 0.3 m at 0.3 m/s the rear bumper (the overhang 0.17 m behind the hips) falls onto the
    # platform's top before it has passed the edge: MuJoCo's first non-wheel contact says so.
    touch = drop_sweep.first_contact("030", 0.3, 0)
    assert touch is not None and touch.geom == drop_sweep.REAR_GEOM
    assert touch.from_edge_m < -drop_sweep.EDGE_BAND_M and abs(touch.below_top_m) < drop_sweep.EDGE_BAND_M, touch
    assert 0.1 < touch.after_liftoff_s < 0.4 and 0.25 < touch.liftoff_speed_m_s < 0.45, touch
    assert 0.1 < touch.rear_behind_edge_m < 0.2 and 0.15 < touch.rear_above_top_m < 0.3, touch
    assert "on the top" in touch.describe() and "before the edge" in touch.describe()
    # the 0.15 m curb at 1 m/s lands cleanly (its cell 6/6): nothing touches within the probe's second
    assert drop_sweep.first_contact("015", 1.0, 0) is None


@pytest.mark.parametrize(("height", "speed_m_s"), [("100", 0.7), ("050", 0.65)])
def test_a_push_softened_with_the_roll_off_speed_lands_the_long_fast_drops(height, speed_m_s):
    # edges (#17): with the full push at every speed of its window these cells landed 0/6 (the
    # push's nose-up spin ran on through the fall to 37-55 deg at touchdown); the push's stiffness
    # now falls with the roll-off speed toward the speed that clears the edge unaided
    # (EdgeConfig::push_full_speed_m_s), and they land 5-6/6.
    sc = drop_sweep.at_speed(drop_sweep.BASES[height], speed_m_s)
    results = [drop_sweep.run_scenario(sc, seed=s) for s in (0, 1)]
    assert all(r.passed for r in results), [[f.label for f in r.failures] for r in results]


@pytest.mark.parametrize("seed", [11])
def test_a_tuck_that_lands_on_nothing_flies_the_fall_braced(seed):
    # edges (#17): off 1 m at 0.5 m/s the rear bumper's graze on the edge's face in the tuck and
    # the legs' swing (12-45 N read as support on wheels in the air) "landed" the tuck 0.28 s
    # above the floor on every seed, and the balance law flew the rest of the fall: seeds 0, 9,
    # 11 of 0-11 failed (0: the bumper on the platform's face after the landing for 90 ms;
    # 11: fell). The body's free fall for EdgeConfig::relift_free_fall_s now puts it back in
    # the air, braced (EdgeState Landed -> Brace), before the real touchdown. (Seed 0 lands braced
    # too but then backs into the platform face: its known_failure note.)
    r = drop_sweep.run_scenario("s12_drop_100_v05", seed=seed)
    assert r.passed, [f.label for f in r.failures]
    # the flight ends braced: the touchdown comes in Brace, not in a false landing
    states = r.log.telemetry("edge_state")
    brace = EDGE_CODES["Brace"]
    landed = EDGE_CODES["Landed"]
    touchdown = [i for i in range(1, len(states)) if states[i - 1] == brace and states[i] == landed]
    assert touchdown, "never braced"
    z = r.log["truth_pos_m"][:, 2]
    assert z[touchdown[-1]] < z[0] - 0.6, f"the braced flight ended {z[0] - z[touchdown[-1]]:.2f} m down, not on the floor"


@pytest.mark.parametrize("name", ["s20c_curb_015_v02", "s20f_curb_015_v03", "s20g_curb_015_v04"])
def test_a_slow_roll_off_a_curb_steps_down_without_touching_it(name):
    # curbstep (#17): below the edge push's window a roll-off is a step down (EdgeMachine::
    # stepping_down): no push, whatever the speed estimate reads as the wheels tip over the corner
    # (0.4 m/s read 0.5: pushed, 40 deg nose-up), legs straight down and as long as they go, so the
    # rear shanks pass above the corner; the reach starts while the wheels tip over the corner
    # (EdgeConfig::tip_support_fraction), which lifts the body and throws it forward off it.
    # Before, the 0.15 m curb at 0.2, 0.3 and 0.4 m/s: 0/6 seeds without body contact; with the
    # step down 6/6. The controller without it fails the same run.
    import wheelleg

    r = drop_sweep.run_scenario(name, seed=0)
    assert r.passed, [f.label for f in r.failures]
    states = set(r.log.telemetry("edge_state").round().astype(int))
    assert EDGE_CODES["Fall"] in states and EDGE_CODES["Push"] not in states, states
    # the legs reached down before the touchdown: within 2 cm of the gain schedule's longest leg
    l0 = r.log.telemetry("l0_m_l")
    assert l0.max() >= wheelleg.L0_MAX_M - 0.02, l0.max()
    broken = drop_sweep.run_scenario(name, seed=0, controller=wheelleg.Controller(step_down=False))
    assert "no body contact (curb edge or road)" in [f.label for f in broken.failures]
