"""Platform drops and curbs beyond the scenario files: every s12 platform height and every s20
curb height at roll-off speeds 0.2-1.5 m/s, several IMU-noise seeds each, judged by the criteria
of the height's scenario file (s12: lands and recovers; s20: also no body contact)
(`wheelleg sweep --markdown results/drop_sweep.md`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from wheelleg.sim.scenario import Check, CommandEvent, Scenario, ScenarioResult, load_scenario, run_scenario

#: height (cm, as in the scene names) -> the scenario file whose criteria judge it
BASES = {
    "010": "s20a_curb_010_v05",
    "015": "s20b_curb_015_v05",
    "030": "s12_drop_030_v05",
    "050": "s12_drop_050_v05",
    "100": "s12_drop_100_v05",
}
HEIGHTS = tuple(BASES)
SPEEDS_M_S = (0.2, 0.3, 0.4, 0.5, 0.6, 0.65, 0.7, 0.75, 0.8, 0.9, 1.0, 1.25, 1.5)
SEEDS = range(6)
#: Distance driven at the sweep's speed before the stop ramp (m): the base files drive 2.2 s at
#: 0.5 m/s; slower, the drive is lengthened (and everything after it shifted) so that the wheels
#: roll off the edge (0.6 m ahead) at the full speed rather than while stopping.
DRIVE_M = 1.1


def at_speed(name: str, speed_m_s: float) -> Scenario:
    """The scenario with its drive speed replaced; the stop ramp (and every event and window after
    the drive's start) moved later where the drive at that speed needs longer than the file's."""
    sc = load_scenario(name)
    drive = [c for c in sc.commands if c.fields.get("speed_m_s", 0.0) != 0.0]
    stop = [c for c in sc.commands if "speed_m_s" in c.fields and c.fields["speed_m_s"] == 0.0]
    start_s, stop_s = drive[0].t_s, stop[0].t_s
    shift_s = max(0.0, start_s + DRIVE_M / speed_m_s - stop_s)

    def later(t_s: float) -> float:
        return t_s + shift_s if t_s > start_s else t_s

    cmds = tuple(
        CommandEvent(later(c.t_s), {k: (speed_m_s if k == "speed_m_s" and v != 0.0 else v) for k, v in c.fields.items()}, c.ramp_s)
        for c in sc.commands
    )

    def window(c: Check) -> Check:
        return dataclasses.replace(c, window_s=(later(c.window_s[0]), later(c.window_s[1])))

    return dataclasses.replace(
        sc,
        commands=cmds,
        duration_s=sc.duration_s + shift_s,
        criteria=tuple(window(c) for c in sc.criteria),
        figures=tuple(window(c) for c in sc.figures),
        known_failure=None,
        name=f"{sc.name}@{speed_m_s:g}",
    )


#: A cell lands when at least this many of its seeds pass (the issue's 5 of 6).
LANDS = 5
#: Figures every cell below LANDS reports, the seeds' range of each: how close the robot gets.
CLOSEST = ("max_abs_pitch_deg", "body_contact_s")


@dataclasses.dataclass(frozen=True)
class Cell:
    """One (height, speed) of the sweep over its seeds: how many passed, which criteria failed
    on how many seeds, and each figure's (metric → label, unit, lowest, highest) over the seeds."""

    passed: int
    failed: dict[str, int]
    figures: dict[str, tuple[str, str, float, float]]

    @staticmethod
    def of(results: Sequence[ScenarioResult]) -> Cell:
        failed: dict[str, int] = {}
        for r in results:
            for f in r.failures:
                failed[f.label] = failed.get(f.label, 0) + 1
        figures: dict[str, tuple[str, str, float, float]] = {}
        for r in results:
            for f in r.figures:
                if f.error is None and f.unit != "bool":
                    label, unit, lo, hi = figures.get(f.check.metric, (f.label, f.unit, f.value, f.value))
                    figures[f.check.metric] = (label, unit, min(lo, f.value), max(hi, f.value))
        return Cell(sum(r.passed for r in results), failed, figures)

    def explanation(self, n_seeds: int) -> str:
        """What fails, on how many seeds, and the closest the robot gets (the seeds' range)."""
        fails = ", ".join(f"{label} {n}/{n_seeds}" for label, n in sorted(self.failed.items(), key=lambda kv: -kv[1]))
        shown = [m for m in CLOSEST if m in self.figures]
        near = "; ".join(f"{self.figures[m][0]} {_span(*self.figures[m][1:])}" for m in shown)
        return f"fails: {fails or 'nothing'}" + (f"; {near}" if near else "")


def _span(unit: str, lo: float, hi: float) -> str:
    u = "" if unit == "1" else f" {unit}"
    return f"{lo:.3g}{u}" if lo == hi else f"{lo:.3g}-{hi:.3g}{u}"


def sweep_cells(
    heights: Sequence[str] = HEIGHTS, speeds_m_s: Sequence[float] = SPEEDS_M_S, seeds: Sequence[int] = SEEDS
) -> dict[tuple[str, float], Cell]:
    """(height, speed) → the cell's runs over `seeds`, judged by the height's scenario file."""
    return {(h, v): Cell.of([run_scenario(at_speed(BASES[h], v), seed=s) for s in seeds]) for h in heights for v in speeds_m_s}


def landed(cells: dict[tuple[str, float], Cell]) -> dict[tuple[str, float], int]:
    """(height, speed) → how many seeds passed."""
    return {k: c.passed for k, c in cells.items()}


def sweep(
    heights: Sequence[str] = HEIGHTS, speeds_m_s: Sequence[float] = SPEEDS_M_S, seeds: Sequence[int] = SEEDS
) -> dict[tuple[str, float], int]:
    """(height, speed) → how many of the seeds pass every criterion of the height's scenario."""
    return landed(sweep_cells(heights, speeds_m_s, seeds))


def markdown(landed: dict[tuple[str, float], int], n_seeds: int, command: str, cells: dict[tuple[str, float], Cell] | None = None) -> str:
    heights = sorted({h for h, _ in landed})
    speeds = sorted({v for _, v in landed})
    lines = [
        "# Platform drops and curbs: roll-off speed x height x seed",
        "",
        f"Written by `{command}`. Runs of the s12 (platform) and s20 (curb, no body contact)",
        f"scenarios that pass all their criteria, of {n_seeds} IMU-noise seeds, per roll-off speed.",
        "",
        "| platform | " + " | ".join(f"{v:g} m/s" for v in speeds) + " |",
        "|---|" + "---|" * len(speeds),
    ]
    for h in heights:
        lines.append(f"| {int(h) / 100:.2f} m | " + " | ".join(f"{landed[h, v]}/{n_seeds}" for v in speeds) + " |")
    short = sorted(k for k in (cells or {}) if landed[k] * len(SEEDS) < LANDS * n_seeds)
    if cells and short:
        lines += [
            "",
            f"Cells below {LANDS}/{len(SEEDS)}: the criteria that fail (seeds) and the closest the robot gets (range over the seeds).",
            "",
        ]
        lines += [f"- {int(h) / 100:.2f} m at {v:g} m/s ({landed[h, v]}/{n_seeds}): {cells[h, v].explanation(n_seeds)}" for h, v in short]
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
