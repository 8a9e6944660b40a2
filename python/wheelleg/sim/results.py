"""Scenario results over several seeds: the worst value of every figure, each criterion's margin, the table.

A run is reduced to a `RunSummary` (picklable, no log) so that worker processes can hand it
back; `results_markdown` folds the runs of every scenario over its seeds. A criterion's
margin is how far its threshold sits from the worst value the seeds reached: threshold /
worst for `<=`, worst / threshold for `>=` (1 means it just holds). The suite's rule
(issue 13): a criterion bites when its margin is at most 4; a looser one says why
(`loose_because` in the scenario file).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from wheelleg.sim.scenario import FigureResult, ScenarioResult

#: Above this margin a `<=`/`>=` criterion counts as loose (it needs a stated reason).
LOOSE_MARGIN = 4.0


@dataclass(frozen=True)
class FigureRow:
    label: str
    window: str
    unit: str
    op: str | None
    threshold: float | bool | None
    criterion: str
    value: float
    text: str
    passed: bool | None
    loose_because: str | None


@dataclass(frozen=True)
class RunSummary:
    name: str
    seed: int
    passed: bool
    known_failure: str | None
    wall_s: float
    sim_s: float
    rows: tuple[FigureRow, ...]

    @property
    def failures(self) -> list[str]:
        return [f"{r.label}: {r.text} (needs {r.criterion})" for r in self.rows if r.passed is False]


def _row(f: FigureResult) -> FigureRow:
    return FigureRow(
        f.label, f.window_text(), f.unit, f.check.op, f.check.threshold, f.criterion_text(), f.value, f.value_text(),
        f.passed, f.check.loose_because,
    )  # fmt: skip


def summarize(r: ScenarioResult) -> RunSummary:
    """The figures of one run without its log."""
    sc = r.scenario
    return RunSummary(
        sc.name, r.seed, r.passed, sc.known_failure_at(r.seed), r.wall_time_s, sc.duration_s, tuple(_row(f) for f in r.figures)
    )


def worst(rows: Sequence[FigureRow]) -> FigureRow:
    """The row of the seed that comes closest to failing (or fails): max for `<=`, min for `>=`."""
    first = rows[0]
    if any(r.passed is False for r in rows):
        return next(r for r in rows if r.passed is False)
    if first.op == "<=":
        return max(rows, key=lambda r: r.value)
    if first.op == ">=":
        return min(rows, key=lambda r: r.value)
    return first


def margin(row: FigureRow) -> float | None:
    """threshold / worst (`<=`) or worst / threshold (`>=`); None for booleans, recorded figures
    and a zero bound met exactly (a count that must stay 0 has no slack to measure)."""
    if row.op not in ("<=", ">=") or isinstance(row.threshold, bool) or row.threshold is None:
        return None
    t, v = float(row.threshold), row.value
    if not math.isfinite(v):
        return None
    if row.op == "<=":
        if v <= 0.0:
            return None if t == 0.0 else math.inf
        return t / v
    return v / t if t > 0.0 else None


def _range_text(rows: Sequence[FigureRow]) -> str:
    values = [r.value for r in rows if math.isfinite(r.value)]
    if len(values) < len(rows) or rows[0].unit == "bool" or min(values) == max(values):
        return worst(rows).text
    lo, hi = min(values), max(values)
    unit = "" if rows[0].unit == "1" else f" {rows[0].unit}"
    return f"{lo:.4g} – {hi:.4g}{unit}"


def fold(runs: Sequence[RunSummary]) -> dict[str, list[list[FigureRow]]]:
    """Scenario name → per figure, its rows over the seeds (in file order)."""
    by_name: dict[str, list[RunSummary]] = {}
    for r in runs:
        by_name.setdefault(r.name, []).append(r)
    return {name: [list(rows) for rows in zip(*(r.rows for r in rs))] for name, rs in sorted(by_name.items())}


def margin_stats(runs: Sequence[RunSummary]) -> tuple[int, int, list[str]]:
    """(`<=` criteria, how many of them are looser than LOOSE_MARGIN, their names)."""
    total, loose = 0, []
    for name, figures in fold(runs).items():
        for rows in figures:
            w = worst(rows)
            if w.op != "<=":
                continue
            total += 1
            m = margin(w)
            if m is not None and m > LOOSE_MARGIN:
                loose.append(f"{name}: {w.label}")
    return total, len(loose), loose


def results_markdown(runs: Sequence[RunSummary], command: str) -> str:
    """The results table: per figure the worst value over the seeds (recorded figures: their range)."""
    seeds = sorted({r.seed for r in runs})
    lines = [
        "# Scenario results",
        "",
        f"Written by `{command}`. Truth figures from MuJoCo; IMU noise and one period of command",
        f"latency as each scenario file says. Every scenario ran at IMU-noise seeds {', '.join(map(str, seeds))};",
        "`measured` is the worst seed's value for a criterion, the range over the seeds for a recorded figure.",
        "`margin` is threshold / worst (`<=`) or worst / threshold (`>=`).",
        "",
        "| scenario | figure | window | measured | criterion | margin | result |",
        "|---|---|---|---|---|---|---|",
    ]
    folded = fold(runs)
    known = {r.name: r.known_failure for r in runs if r.known_failure}
    for name, figures in folded.items():
        shown = name + (" (known failure)" if name in known else "")
        for rows in figures:
            w = worst(rows)
            verdict = "recorded" if w.passed is None else ("pass" if w.passed else "**FAIL**")
            m = margin(w)
            mtext = "" if m is None else ("∞" if math.isinf(m) else f"{m:.2f}")
            if w.loose_because and m is not None and m > LOOSE_MARGIN:
                mtext += f" ({w.loose_because})"
            measured = w.text if w.passed is not None else _range_text(rows)
            cells = (shown, w.label, w.window, measured, w.criterion, mtext, verdict)
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    n_sc = len(folded)
    passed = sum(all(r.passed for r in runs if r.name == n) for n in folded)
    total, n_loose, _ = margin_stats(runs)
    lines += [
        "",
        f"{passed} of {n_sc} scenarios pass at every seed ({len(runs)} runs). {n_loose} of {total} `<=` criteria sit "
        f"looser than {LOOSE_MARGIN:g}× their worst value, each with its reason beside its margin.",
    ]
    if known:
        lines += ["", "Known failures (the suite expects them to fail; strict: a pass is reported):", ""]
        lines += [f"- `{n}`: {why}" for n, why in sorted(known.items())]
    return "\n".join(lines) + "\n"


# -- the README's figures, quoted from the committed table ----------------------------------------
#: Markers of the README section `readme_figures` writes.
README_BEGIN = "<!-- figures:begin -->"
README_END = "<!-- figures:end -->"

#: (capability, text): `{scenario|figure label}` is replaced by that row's `measured` cell.
README_ROWS = (
    ("stand-up from lying", "balanced in {s01_stand_up|balanced within 1.5 s}, pitch overshoot {s01_stand_up|pitch overshoot}"),
    ("balance 10 s", "\\|pitch\\| {s02_balance_rest||pitch|}, drift {s02_balance_rest|drift}, pitch RMS about the mean "
     "{s02_balance_rest|pitch RMS about the mean}, the accelerometer bias's tilt {s02_balance_rest|bias-induced tilt |mean pitch|}"),
    ("drive 0 → 1.5 m/s → 0", "speed error {s03_drive|steady speed error}, \\|pitch\\| {s03_drive||pitch|}, "
     "stops {s03_drive|stops within 0.25 m of the command's end} past the command's end"),
    ("leg length 0.11 → 0.27 → 0.11 m", "\\|pitch\\| {s05_leg_length||pitch| during the sweep}; hip torque chatter at 0.11 m "
     "{s05_leg_length|hip torque chatter at 0.11 m} (period-to-period RMS)"),
    ("turns", "90° in {s04a_turn_90|90 deg reached}, at rest {s04a_turn_90|at rest within 0.5 deg of 90 deg (the requirement: 5)} "
     "from 90°; 3 rad/s at 1 m/s: peak roll {s04d_turn_comp_vs_nocomp|body roll, turn with compensation} with turning "
     "compensation, {s04d_turn_comp_vs_nocomp|body roll, turn without compensation} without (ratio at worst "
     "{s04d_turn_comp_vs_nocomp|peak roll with compensation / without})"),
    ("pushes", "5.5 N·s forward and back (70 % of the largest survived): moved {s08a_push|the forward push moves it 0.5 m or more (0.79-0.80 m)}, "
     "recovers; 10 N for 3 s: tips {s08b_sustained_push|the push tips the body 1.75 deg or more}, back within "
     "{s08b_sustained_push|back within 0.14 m of the start}"),
    ("low friction (μ = 0.2), 1.5 m/s step", "velocity estimate RMS error {s09_low_friction|velocity estimate error RMS} against truth, "
     "slip flagged, stays up"),
    ("support force F_N vs MuJoCo", "RMS error {s11a_support_standing|F_N RMS error / static load} (standing), "
     "{s11b_support_driving|F_N RMS error / static load} (driving), {s11c_support_bumps|F_N RMS error / static load} "
     "(bump field) of the static wheel load"),
    ("drops off the 1.0 m platform at 1 m/s", "lift-off seen in {s12_drop_100_v10|lift-off detection latency}, "
     "\\|pitch\\| peak {s12_drop_100_v10||pitch| peak}, lands and balances"),
    ("jumps", "five in a row, {s13_jump_in_place|jump 1: wheel clearance} (worst) under the wheels on the first, lift-off seen in "
     "{s13_jump_in_place|lift-off detection latency}, landings within {s13_jump_in_place|landings: |pitch| peak} of level and "
     "{s13_jump_in_place|jumps in place: drift} of the start; torque asked beyond the motors' torque–speed envelope (the "
     "thrust asks for peak torque at speed): {s13_jump_in_place|samples commanded beyond the torque-speed envelope} (samples of 6 motors)"),
    ("device faults (codec-routed bus)", "hip motor silent: `Fault` in {s16a_fault_hip_offline|Fault within 20 ms + 2 periods}, "
     "wheels ≤ {s16a_fault_hip_offline|no wheel runs away (truth spin)}, balancing again "
     "{s16a_fault_hip_offline|re-armed: balancing again after enable is cycled} after `enable` is cycled; IMU frozen: "
     "{s17a_fault_imu_freeze|Fault within 10 ms + 2 periods}; IMU stuck but \"fresh\": "
     "{s17b_fault_imu_stuck|Fault within 6 ms (stuck check) + 10 ms (timeout) + 2 periods}"),
    ("CAN frame loss 5 % / 20 %", "no `Fault` (5 %: through a 12 ms burst of total loss too), \\|pitch\\| while driving "
     "{s19a_can_loss_05||pitch| while driving (s19c: the same drive without loss)} / "
     "{s19b_can_loss_20||pitch| while driving (s19c: the same drive without loss)} ({s19c_drive_codec||pitch|} without loss)"),
)  # fmt: skip


def parse_results(md: str) -> dict[tuple[str, str], str]:
    """(scenario, figure label) → the `measured` cell of a table `results_markdown` wrote."""
    import re

    out: dict[tuple[str, str], str] = {}
    for line in md.splitlines():
        if not line.startswith("| ") or line.startswith(("| scenario ", "|---")):
            continue
        cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        out[cells[0].removesuffix(" (known failure)"), cells[1]] = cells[3]
    return out


def readme_figures(md: str) -> str:
    """The README's figures section (markers included) from the results table's text."""
    import re

    cells = parse_results(md)

    def quote(m: re.Match[str]) -> str:
        scenario, label = m.group(1).split("|", 1)
        if (scenario, label) not in cells:
            raise KeyError(f"README_ROWS quotes {scenario} / {label!r}, which the results table does not have")
        return cells[scenario, label].replace("|", "\\|")

    seeds = re.search(r"IMU-noise seeds ([0-9, ]+);", md)
    rows = [f"| {cap} | {re.sub(r'{([^{}]+)}', quote, text)} |" for cap, text in README_ROWS]
    return "\n".join([
        README_BEGIN,
        f"Scenario figures, the worst of IMU-noise seeds {seeds.group(1) if seeds else '?'} "
        "([results/scenarios.md](results/scenarios.md); this section is generated by `wheelleg suite --readme`):",
        "",
        "| capability | measured |",
        "|---|---|",
        *rows,
        README_END,
    ])  # fmt: skip


def replace_readme_figures(readme: str, md: str) -> str:
    """`readme` with its marked figures section rewritten from the results table `md`."""
    i, j = readme.find(README_BEGIN), readme.find(README_END)
    if i < 0 or j < i:
        raise ValueError(f"the README has no section between {README_BEGIN!r} and {README_END!r}")
    return readme[:i] + readme_figures(md) + readme[j + len(README_END) :]
