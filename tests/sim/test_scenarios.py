"""The shipped scenarios, closed around the Rust controller, each at SEEDS IMU-noise seeds.

Each test prints its measured figures (run with -s to see them) and fails on any
criterion of its file. Scenarios of 10 s or more are marked slow. The session's table
goes to results/local/scenarios.md (see conftest.py).
"""

from __future__ import annotations

import pytest

from wheelleg.sim import load_scenario, run_scenario, scenario_paths

#: every criterion must hold at each of these IMU-noise seeds
SEEDS = range(4)
LONG_S = 10.0


def _params():
    for path in scenario_paths():
        sc = load_scenario(path)
        slow = [pytest.mark.slow] if sc.duration_s >= LONG_S else []
        for seed in SEEDS:
            marks = list(slow)
            note = sc.known_failure_at(seed)
            if note:
                # strict: the day it passes, the suite says so and the note must go
                marks.append(pytest.mark.xfail(strict=True, reason=note))
            yield pytest.param(path, seed, id=f"{sc.name}-seed{seed}", marks=marks)


@pytest.mark.parametrize(("path", "seed"), list(_params()))
def test_scenario(path, seed, record_scenario):
    result = run_scenario(path, seed=seed)
    record_scenario(result)
    print()
    print(result.report())
    failed = "; ".join(f"{f.label}: {f.value_text()} (needs {f.criterion_text()})" for f in result.failures)
    assert result.passed, f"{result.scenario.name} (seed {seed}): {failed}"
