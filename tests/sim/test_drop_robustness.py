"""Platform drops beyond the scenario files: every height at roll-off speeds 0.3-1.0 m/s,
six IMU-noise seeds each, judged by the s12 criteria. Writes results/drop_sweep.md.

The scenario suite runs seed 0 at 0.5 and 1.0 m/s; this shows how far that holds. The
floor asserted is what the controller is claimed to do (README, "Limits"): at the
scenario speeds at least 5 of 6 seeds land at every height; the table records the rest,
gaps included (0.3-0.4 m/s, and 0.7 m/s off the 1.0 m platform).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import wheelleg
from wheelleg.sim.scenario import CommandEvent, load_scenario, run_scenario

pytestmark = pytest.mark.skipif(not hasattr(wheelleg, "Controller"), reason="wheelleg.Controller not built")

HEIGHTS = ("030", "050", "100")
SPEEDS_M_S = (0.3, 0.4, 0.5, 0.6, 0.65, 0.7, 0.75, 0.8, 0.9, 1.0)
SEEDS = range(6)
#: (speed, least seeds of 6 that must land at every height)
FLOOR = {0.5: 5, 1.0: 5}


def at_speed(name: str, speed_m_s: float):
    """The s12 scenario with its drive speed replaced (the stop ramp kept)."""
    sc = load_scenario(name)
    cmds = tuple(
        CommandEvent(c.t_s, {k: (speed_m_s if k == "speed_m_s" and v != 0.0 else v) for k, v in c.fields.items()}, c.ramp_s)
        for c in sc.commands
    )
    return dataclasses.replace(sc, commands=cmds, known_failure=None, name=f"{sc.name}@{speed_m_s:g}")


@pytest.mark.slow
def test_drop_sweep(request):
    landed: dict[tuple[str, float], int] = {}
    for h in HEIGHTS:
        for v in SPEEDS_M_S:
            sc = at_speed(f"s12_drop_{h}_v05", v)
            landed[h, v] = sum(run_scenario(sc, seed=s).passed for s in SEEDS)
    lines = [
        "# Platform drops: roll-off speed x height x seed",
        "",
        "Written by `pytest tests/sim/test_drop_robustness.py`. Runs of the s12 scenarios that",
        f"pass all their criteria, of {len(SEEDS)} IMU-noise seeds, per roll-off speed.",
        "",
        "| platform | " + " | ".join(f"{v:g} m/s" for v in SPEEDS_M_S) + " |",
        "|---|" + "---|" * len(SPEEDS_M_S),
    ]
    for h in HEIGHTS:
        lines.append(f"| {int(h) / 100:.1f} m | " + " | ".join(f"{landed[h, v]}/{len(SEEDS)}" for v in SPEEDS_M_S) + " |")
    out = Path(request.config.rootpath) / "results" / "drop_sweep.md"
    out.write_text("\n".join(lines) + "\n")
    short = {(h, v): n for (h, v), n in landed.items() if v in FLOOR and n < FLOOR[v]}
    assert not short, f"drops below the floor {FLOOR} (landed of {len(SEEDS)}): {short}"
