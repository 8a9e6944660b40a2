"""`wheelleg bench`: criterion parsing, the ratio table, and the step figures on this machine."""

from __future__ import annotations

import math

import pytest

from wheelleg import bench

CRITERION = """
controller/baseline: copy the inputs
                        time:   [46.192 ns 50.144 ns 54.475 ns]
controller/Controller::step
                        time:   [942.99 ns 990.02 ns 1.0374 µs]
fivebar/forward + jacobian
                        time:   [1.2 µs 1.5 µs 1.7 µs]
"""


def test_parse_criterion_medians_in_ns():
    t = bench.parse_criterion(CRITERION)
    assert t == {
        "controller/baseline: copy the inputs": pytest.approx(50.144),
        "controller/Controller::step": pytest.approx(990.02),
        "fivebar/forward + jacobian": pytest.approx(1500.0),
    }


def test_table_shows_ratio_and_skips():
    figs = [bench.Figure("a", 300.0, "ns", "b", 100.0), bench.Figure("c", math.nan, "ms", "d", math.nan, "skipped: why")]
    text = bench.table(figs).splitlines()
    assert "| a | 300.0 ns | b | 100.0 ns | 3.00× |  |" == text[2]
    assert "skipped: why" in text[3] and "—" in text[3]
    assert "nproc" in bench.machine()


def test_step_figures_are_measured():
    ref, pyo3 = bench.bench_step(quick=True)
    assert 100.0 < ref.baseline < 1e6  # the core's step via step_flat, ns
    assert ref.value > ref.baseline  # numpy per-leg arithmetic is slower than the compiled core
    assert pyo3.value > pyo3.baseline  # building a SensorFrame from lists costs more than a flat vector
