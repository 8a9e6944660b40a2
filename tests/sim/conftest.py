"""Scenario results collector: tests/sim/test_scenarios.py adds results; the session end writes
results/local/scenarios.md (ignored by git: tests write no tracked file). The committed table,
results/scenarios.md, is written by `wheelleg suite --seeds 4 --markdown results/scenarios.md`."""

from __future__ import annotations

from pathlib import Path

import pytest

from wheelleg.sim.results import results_markdown, summarize

_RESULTS_KEY = pytest.StashKey[list]()
#: where the session's table goes (in .gitignore)
LOCAL_RESULTS = Path("results") / "local"


def pytest_configure(config: pytest.Config) -> None:
    config.stash[_RESULTS_KEY] = []


@pytest.fixture
def record_scenario(request: pytest.FixtureRequest):
    """Call with a ScenarioResult to put it in the session's results table."""
    return lambda result: request.config.stash[_RESULTS_KEY].append(summarize(result))


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    results = session.config.stash.get(_RESULTS_KEY, [])
    if not results:
        return
    path = Path(session.config.rootpath) / LOCAL_RESULTS / "scenarios.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(results_markdown(results, "pytest tests/sim/test_scenarios.py"))
