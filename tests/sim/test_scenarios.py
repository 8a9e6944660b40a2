"""The shipped scenarios, closed around the Rust controller; the session writes results/scenarios.md.

Each test prints its measured figures (run with -s to see them) and fails on any
criterion of its file. Scenarios of 10 s or more are marked slow.
"""

from __future__ import annotations

import pytest

import wheelleg
from wheelleg.sim import load_scenario, run_scenario, scenario_paths

SEED = 0
LONG_S = 10.0

pytestmark = pytest.mark.skipif(not hasattr(wheelleg, "Controller"), reason="wheelleg.Controller not built")


def _params():
    for path in scenario_paths():
        sc = load_scenario(path)
        marks = [pytest.mark.slow] if sc.duration_s >= LONG_S else []
        if sc.known_failure:
            # strict: the day it passes, the suite says so and the note must go
            marks.append(pytest.mark.xfail(strict=True, reason=sc.known_failure))
        yield pytest.param(path, id=sc.name, marks=marks)


@pytest.mark.parametrize("path", list(_params()))
def test_scenario(path, record_scenario):
    result = run_scenario(path, seed=SEED)
    record_scenario(result)
    print()
    print(result.report())
    failed = "; ".join(f"{f.label}: {f.value_text()} (needs {f.criterion_text()})" for f in result.failures)
    assert result.passed, f"{result.scenario.name}: {failed}"
