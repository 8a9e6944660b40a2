"""The results table's arithmetic, and the committed table and README against each other."""

from __future__ import annotations

import math
import re
from pathlib import Path

from wheelleg.sim.results import LOOSE_MARGIN, FigureRow, margin, readme_figures, replace_readme_figures, worst

ROOT = Path(__file__).resolve().parents[2]


def _row(value: float, op: str | None = "<=", threshold: float | bool | None = 1.0, passed: bool | None = True) -> FigureRow:
    return FigureRow("f", "[0, 1] s", "m", op, threshold, f"{op} {threshold}", value, f"{value} m", passed, None)


def test_worst_is_the_seed_nearest_to_failing():
    rows = [_row(0.2), _row(0.5), _row(0.3)]
    assert worst(rows).value == 0.5
    assert worst([_row(2.0, ">="), _row(1.5, ">="), _row(3.0, ">=")]).value == 1.5
    failing = _row(0.1, passed=False)
    assert worst([_row(0.9), failing]) is failing


def test_margin():
    assert margin(_row(0.25, "<=", 1.0)) == 4.0
    assert margin(_row(3.0, ">=", 2.0)) == 1.5
    assert margin(_row(0.0, "<=", 0.0)) is None  # a count that must stay 0: no slack to measure
    assert margin(_row(0.0, "<=", 0.02)) == math.inf
    assert margin(_row(1.0, "==", True)) is None
    assert margin(_row(1.0, None, None, None)) is None


def _cells(line: str) -> list[str]:
    return [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]


def test_the_committed_table_has_criteria_that_bite():
    """At most 10 % of the `<=` criteria sit looser than 4x their worst seed, each with its reason."""
    rows = [_cells(ln) for ln in (ROOT / "results" / "scenarios.md").read_text().splitlines() if ln.startswith(("| s0", "| s1", "| demo"))]
    le = [r for r in rows if r[4].startswith("<=")]
    loose = []
    for r in le:
        m = r[5].split(" ", 1)
        if m[0] and (m[0] == "∞" or float(m[0]) > LOOSE_MARGIN):
            loose.append(r)
            assert len(m) == 2 and m[1].startswith("("), f"{r[0]}: {r[1]} is looser than {LOOSE_MARGIN}x without a reason"
    assert le and len(loose) <= 0.1 * len(le), f"{len(loose)} of {len(le)} `<=` criteria are loose"
    unmarked = [f"{r[0]}: {r[1]}" for r in rows if r[6] not in ("pass", "recorded") and "(known failure)" not in r[0]]
    assert not unmarked, f"the committed table fails criteria of scenarios not marked known_failure: {unmarked}"


def test_the_readme_quotes_the_committed_table():
    """The README's figures section is what `wheelleg suite --readme` makes of results/scenarios.md."""
    readme = (ROOT / "README.md").read_text()
    md = (ROOT / "results" / "scenarios.md").read_text()
    assert readme_figures(md) in readme, (
        "README.md's figures are stale: run wheelleg suite --seeds 4 --markdown results/scenarios.md --readme README.md"
    )
    assert replace_readme_figures(readme, md) == readme


def test_the_drop_sweep_table_reads_back():
    """The sweep test holds the committed table's cells: what `markdown` writes, `parse_markdown` reads."""
    from wheelleg.sim import drop_sweep

    landed = {(h, v): (i * 7 + j) % 7 for i, h in enumerate(drop_sweep.HEIGHTS) for j, v in enumerate(drop_sweep.SPEEDS_M_S)}
    text = drop_sweep.markdown(landed, 6, "test")
    assert drop_sweep.parse_markdown(text) == landed
    committed = drop_sweep.parse_markdown((ROOT / "results" / "drop_sweep.md").read_text())
    # the sweep may have grown (curbs, 0.2-1.5 m/s) before the table is regenerated; it never shrinks
    assert set(committed) <= set(landed)
