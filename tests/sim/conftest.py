"""Scenario results collector: tests/sim/test_scenarios.py adds results; the session end writes results/scenarios.md."""

from __future__ import annotations

import datetime
from pathlib import Path

import pytest

_RESULTS_KEY = pytest.StashKey[list]()


def pytest_configure(config: pytest.Config) -> None:
    config.stash[_RESULTS_KEY] = []


@pytest.fixture
def record_scenario(request: pytest.FixtureRequest):
    """Call with a ScenarioResult to put it in the session's results table."""
    return request.config.stash[_RESULTS_KEY].append


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    results = session.config.stash.get(_RESULTS_KEY, [])
    if not results:
        return  # no scenario ran: leave the last table alone
    path = Path(session.config.rootpath) / "results" / "scenarios.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(results_markdown(results))


def results_markdown(results) -> str:
    now = datetime.datetime.now().isoformat(timespec="seconds")
    lines = [
        "# Scenario results",
        "",
        f"Written by `pytest tests/sim` at {now}. Truth figures from MuJoCo; "
        "IMU noise and one period of command latency as each scenario file says.",
        "",
        "| scenario | figure | window | measured | criterion | result |",
        "|---|---|---|---|---|---|",
    ]
    known = []
    for r in sorted(results, key=lambda r: r.scenario.name):
        name = r.scenario.name + (" (known failure)" if r.scenario.known_failure else "")
        if r.scenario.known_failure:
            known.append(r)
        for f in r.figures:
            verdict = "recorded" if f.passed is None else ("pass" if f.passed else "**FAIL**")
            cells = (name, f.label, f.window_text(), f.value_text(), f.criterion_text(), verdict)
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    passed = sum(r.passed for r in results)
    lines += ["", f"{passed} of {len(results)} scenarios pass (seed {results[0].seed})."]
    if known:
        lines += ["", "Known failures (the suite expects them to fail; strict: a pass is reported):", ""]
        lines += [f"- `{r.scenario.name}`: {r.scenario.known_failure}" for r in known]
    return "\n".join(lines) + "\n"
