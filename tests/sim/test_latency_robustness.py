"""Latency robustness of the shipped controller (#17 delay-aware gains): the nominal robot at 5.5 ms of
command latency (the default campaign draws 0.5-6 ms; the CAN frames come on top) stands up and
balances as it does at 1 ms, where the continuous gains of before (no sampling, no delay, no input
history) rock it at ~30 Hz and leave it lying past the stand-up bound."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

import wheelleg
from wheelleg.sim.scenario import load_scenario, run_scenario

pytest.importorskip("casadi")  # the design pipeline, for the gains of before
REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

LATENCY_S = 0.0055


@pytest.fixture(scope="module")
def continuous_robot_data() -> dict:
    """The compiled-in robot with the design of before: continuous LQR gains (cubic fits of the same
    Q, R over the same leg lengths), no input history."""
    from lqr_design import run_design
    from lqr_design.fit import fit_cubics
    from lqr_design.sweep import continuous_gains

    d = run_design()
    # before: Q's pitch weight was 1000 (config.toml says why it is 2000 for the sampled design)
    q = d.config.q.copy()
    q[4, 4] = 1000.0
    coeffs = fit_cubics(d.sweep.l0_m, continuous_gains(d.sweep.a, d.sweep.b, q, d.config.r)).astype(np.float32)
    gains = {
        "l0_min_m": wheelleg.L0_MIN_M,
        "l0_max_m": wheelleg.L0_MAX_M,
        "period_s": wheelleg.GAIN_PERIOD_S,
        "coeffs": coeffs.tolist(),
        "history_coeffs": np.zeros_like(wheelleg.GAIN_HISTORY_COEFFS).tolist(),
    }
    return {"gains": gains, "robot": dict(wheelleg.ROBOT)}


def _at_latency(name: str, latency_s: float):
    sc = load_scenario(name)
    return dataclasses.replace(sc, plant_model=dataclasses.replace(sc.plant_model, latency_s=latency_s))


def _figures(result) -> dict[str, float]:
    return {c.label: float(c.value) for c in result.criteria}


@pytest.mark.parametrize("name", ["s01_stand_up", "s02_balance_rest"])
def test_the_shipped_gains_hold_at_5_5_ms_where_the_continuous_ones_fail(name, continuous_robot_data):
    sc = _at_latency(name, LATENCY_S)
    shipped = run_scenario(sc, seed=0, controller=wheelleg.Controller())
    before = run_scenario(sc, seed=0, controller=wheelleg.Controller(robot=continuous_robot_data))
    print(f"{name} at {1e3 * LATENCY_S} ms: shipped {_figures(shipped)}; continuous gains {_figures(before)}")
    assert shipped.passed, _figures(shipped)
    assert not before.passed, _figures(before)
    if name == "s02_balance_rest":
        # the rocking: velocity-estimate roughness and pitch RMS as at 1 ms, not several times it
        f, b = _figures(shipped), _figures(before)
        assert b["velocity estimate roughness"] > 2.0 * f["velocity estimate roughness"]
