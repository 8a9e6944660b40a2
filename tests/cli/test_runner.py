"""A run followed with a progress callback (the CLI's progress bars) is the same run, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.sim import load_scenario, run_scenario


def test_sliced_run_equals_run_scenario():
    sc = load_scenario("s09_low_friction")  # commands with ramps and a friction patch
    calls = []
    a = run_scenario(sc, seed=4)
    b = run_scenario(sc, seed=4, progress=lambda done, total: calls.append((done, total)), slice_s=0.1)
    assert a.log.names == b.log.names
    for name in a.log.names:
        np.testing.assert_array_equal(a.log[name], b.log[name], err_msg=name)
    assert [f.value for f in a.figures] == [f.value for f in b.figures]
    assert len(calls) >= 60 and calls[-1] == pytest.approx((sc.duration_s, sc.duration_s))
    assert all(d2 > d1 for (d1, _), (d2, _) in zip(calls, calls[1:]))


def test_followed_run_keeps_faults_remote_and_bus():
    """The scenario's bus, remote commands and faults are the same with a progress callback."""
    sc = load_scenario("s18_fault_remote_drop")
    a = run_scenario(sc, seed=1)
    b = run_scenario(sc, seed=1, progress=lambda done, total: None, slice_s=0.3)
    for name in ("tel_mode", "remote_link", "fault_injected", "torque_applied_nm"):
        np.testing.assert_array_equal(a.log[name], b.log[name], err_msg=name)
    assert a.passed and b.passed
