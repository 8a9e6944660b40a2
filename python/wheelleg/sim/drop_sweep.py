"""Platform drops beyond the scenario files: every s12 height at roll-off speeds 0.3-1.0 m/s, several
IMU-noise seeds each, judged by the s12 criteria (`wheelleg sweep --markdown results/drop_sweep.md`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from wheelleg.sim.scenario import CommandEvent, Scenario, load_scenario, run_scenario

HEIGHTS = ("030", "050", "100")
SPEEDS_M_S = (0.3, 0.4, 0.5, 0.6, 0.65, 0.7, 0.75, 0.8, 0.9, 1.0)
SEEDS = range(6)


def at_speed(name: str, speed_m_s: float) -> Scenario:
    """The s12 scenario with its drive speed replaced (the stop ramp kept)."""
    sc = load_scenario(name)
    cmds = tuple(
        CommandEvent(c.t_s, {k: (speed_m_s if k == "speed_m_s" and v != 0.0 else v) for k, v in c.fields.items()}, c.ramp_s)
        for c in sc.commands
    )
    return dataclasses.replace(sc, commands=cmds, known_failure=None, name=f"{sc.name}@{speed_m_s:g}")


def sweep(
    heights: Sequence[str] = HEIGHTS, speeds_m_s: Sequence[float] = SPEEDS_M_S, seeds: Sequence[int] = SEEDS
) -> dict[tuple[str, float], int]:
    """(height, speed) → how many of the seeds pass every s12 criterion."""
    return {(h, v): sum(run_scenario(at_speed(f"s12_drop_{h}_v05", v), seed=s).passed for s in seeds) for h in heights for v in speeds_m_s}


def markdown(landed: dict[tuple[str, float], int], n_seeds: int, command: str) -> str:
    heights = sorted({h for h, _ in landed})
    speeds = sorted({v for _, v in landed})
    lines = [
        "# Platform drops: roll-off speed x height x seed",
        "",
        f"Written by `{command}`. Runs of the s12 scenarios that",
        f"pass all their criteria, of {n_seeds} IMU-noise seeds, per roll-off speed.",
        "",
        "| platform | " + " | ".join(f"{v:g} m/s" for v in speeds) + " |",
        "|---|" + "---|" * len(speeds),
    ]
    for h in heights:
        lines.append(f"| {int(h) / 100:.1f} m | " + " | ".join(f"{landed[h, v]}/{n_seeds}" for v in speeds) + " |")
    return "\n".join(lines) + "\n"


def parse_markdown(text: str) -> dict[tuple[str, float], int]:
    """The cells of a table `markdown` wrote: (height, speed) → seeds landed."""
    rows = [ln for ln in text.splitlines() if ln.startswith("| ")]
    speeds = [float(c.split()[0]) for c in rows[0].strip("| ").split(" | ")[1:]]
    out: dict[tuple[str, float], int] = {}
    for ln in rows[1:]:
        cells = ln.strip("| ").split(" | ")
        h = f"{round(float(cells[0].split()[0]) * 100):03d}"
        for v, c in zip(speeds, cells[1:]):
            out[h, v] = int(c.split("/")[0])
    return out
