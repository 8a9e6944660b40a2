"""Deliberately broken controllers that the scenario suite must catch (issue 13).

Each mutant is made through a documented knob of `wheelleg.Controller(...)` (or, for latency,
the scenario's plant knob `latency_periods`), never by patching files. Each names the scenario
and the criterion that kills it; the test runs that one scenario at seed 0 and asserts that the
named criterion fails (and so the scenario). A mutant nothing kills yet is a hole in the suite:
it is listed with `survives` (a strict xfail: the day a criterion catches it, the test says so).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import pytest

import wheelleg
from wheelleg.sim import load_scenario, run_scenario
from wheelleg.sim.plant_model import PlantModel


@dataclass(frozen=True)
class Mutant:
    name: str
    knobs: dict[str, Any]
    scenario: str
    criterion: str
    extra_latency_periods: int = 0
    #: why no criterion catches it yet (None: it must be killed)
    survives: str | None = None
    tags: tuple[str, ...] = field(default=())


MUTANTS = (
    Mutant("gains x 0.6", {"gain_scale": 0.6}, "s08b_sustained_push", "the push tips the body 2.3 deg or less"),
    Mutant("gains x 1.6", {"gain_scale": 1.6}, "s08b_sustained_push", "the push tips the body 1.75 deg or more"),
    Mutant("roll term's sign flipped", {"roll_gain_scale": -1.0}, "s07a_roll_slope", "body roll on the slope"),
    Mutant("no turning compensation", {"turn_compensation_scale": 0.0}, "s04d_turn_comp_vs_nocomp",
           "peak roll with compensation / without"),
    Mutant("no gravity feed-forward", {"gravity_feedforward_scale": 0.0}, "s11a_support_standing",
           "leg length error standing"),
    Mutant("support-force mass 20 % high", {"support_mass_scale": 1.2}, "s11a_support_standing",
           "F_N RMS error / static load"),
    # on bumps a wheel beside a loaded one must stay unloaded 12 ms to lift off (ContactConfig::
    # single_liftoff_debounce_s), which hides a 10 N threshold there too (s11c: 0 false positives
    # either way); a jump's crouch and landings unload both wheels: 11 false positives at seed 0
    Mutant("off-ground threshold 10 N", {"liftoff_n": 10.0}, "s13_jump_in_place", "off-ground false positives"),
    Mutant("no anti-split", {"split_gain_scale": 0.0}, "s04a_turn_90", "90 deg reached"),
    # dlqr (#17): the delay-aware gains hold the loop to 6.75 ms of latency, so 2 ms more (a period) is
    # no defect any more: the chatter at 0.11 m stays 0.0062 N·m (bound and nominal: the scenario file)
    Mutant("one period more latency", {}, "s05_leg_length", "hip torque chatter at 0.11 m", extra_latency_periods=1,
           survives="the delay-aware gains are designed for latency: one period more changes no criterion"),
    Mutant("roll term off", {"roll_gain_scale": 0.0}, "s07a_roll_slope", "body roll on the slope"),
    # x100 raises the Kalman gain from ~0.3 to ~0.9: the estimate follows the odometry's noise into the
    # speed loop (s02, the error's change per period at seeds 0-3: 0.00027 -> 0.00113 m/s); its RMS barely moves.
    Mutant("velocity process noise x 100", {"velocity_process_var_scale": 100.0}, "s02_balance_rest",
           "velocity estimate roughness"),
)  # fmt: skip


def _params():
    for m in MUTANTS:
        marks = [pytest.mark.xfail(strict=True, reason=f"survives: {m.survives}")] if m.survives else []
        yield pytest.param(m, id=m.name, marks=marks)


@pytest.mark.parametrize("mutant", list(_params()))
def test_mutant_is_killed(mutant: Mutant):
    sc = load_scenario(mutant.scenario)
    assert any(c.label == mutant.criterion for c in sc.criteria), f"{mutant.scenario} has no criterion {mutant.criterion!r}"
    if sc.known_failure_at(0):
        # the real controller fails this scenario on the default (typical) plant: judge the mutant on the
        # ideal plant, where the real controller passes it (plantreal2, #15)
        sc = dataclasses.replace(sc, plant_model=PlantModel.preset("ideal"))
    if mutant.extra_latency_periods and sc.plant_model.latency_s is not None:
        extra_s = mutant.extra_latency_periods / sc.control_hz  # latency as a time: that many periods more of it
        sc = dataclasses.replace(sc, plant_model=dataclasses.replace(sc.plant_model, latency_s=sc.plant_model.latency_s + extra_s))
    elif mutant.extra_latency_periods:
        sc = dataclasses.replace(sc, latency_periods=sc.latency_periods + mutant.extra_latency_periods)
    result = run_scenario(sc, seed=0, controller=wheelleg.Controller(**mutant.knobs))
    killed_by = {f.label for f in result.failures}
    print(f"{mutant.name}: killed by {mutant.scenario}: {sorted(killed_by)}")
    assert mutant.criterion in killed_by, (
        f"mutant {mutant.name!r} survives {mutant.scenario}'s {mutant.criterion!r} "
        f"({'; '.join(f'{f.label}={f.value_text()}' for f in result.figures if f.label == mutant.criterion)})"
    )


def test_the_knobs_default_to_the_designed_controller():
    """Controller() and Controller(all knobs neutral) are the same controller (same run)."""
    neutral = wheelleg.Controller(gain_scale=1.0, roll_gain_scale=1.0, split_gain_scale=1.0, turn_compensation_scale=1.0,
                                  gravity_feedforward_scale=1.0, support_mass_scale=1.0, liftoff_n=3.0,
                                  velocity_process_var_scale=1.0)  # fmt: skip
    a = run_scenario("s04a_turn_90", seed=0, controller=neutral)
    b = run_scenario("s04a_turn_90", seed=0)
    assert [f.value for f in a.figures] == [f.value for f in b.figures]


def test_bad_knobs_are_refused():
    with pytest.raises(ValueError, match="gain_scale"):
        wheelleg.Controller(gain_scale=float("nan"))
    with pytest.raises(ValueError, match="liftoff_n"):
        wheelleg.Controller(liftoff_n=20.0)
    with pytest.raises(ValueError, match="velocity_process_var_scale"):
        wheelleg.Controller(velocity_process_var_scale=0.0)
