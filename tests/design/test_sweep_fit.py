"""Every sweep point controllable and stable; fitted f32 gains stable at 500 points."""

import numpy as np
import pytest

from lqr_design.export import f32_literal
from lqr_design.fit import eval_f32


def test_sweep_grid(design):
    sw = design.sweep
    assert len(sw.l0_m) == 50
    assert sw.l0_m[0] == pytest.approx(0.11) and sw.l0_m[-1] == pytest.approx(0.27)
    assert (sw.ctrb_margin > 1e-4).all()
    assert sw.closed_poles.real.max() < -1.5  # rad/s (discrete poles as ln z / h)
    assert (sw.closed_radius < 1.0).all() and sw.history == 1
    assert (sw.open_poles.real.max(axis=1) > 9.0).all()  # the upright robot is unstable


def test_fitted_gains_stable_and_close(design):
    fit = design.fit
    assert len(fit.check_l0_m) == 500
    assert np.log(fit.check_radius.max()) / design.config.delay.control_period_s < -1.5  # rad/s
    assert fit.worst_error_fraction < 0.01
    print(f"worst fit error {100 * fit.worst_error_fraction:.3f}% at K{fit.worst_index}")


def test_gains_sane_for_motors(design):
    k = eval_f32(design.fit.coeffs32, design.sweep.l0_m)
    # 0.1 rad of leg angle or body pitch: within the wheel (6 N·m) and virtual hip torque budget.
    assert np.abs(k[:, 0, 0]).max() * 0.1 < 6.0
    assert np.abs(k[:, 0, 4]).max() * 0.1 < 6.0
    assert np.abs(k[:, 1, 4]).max() * 0.1 < 12.0
    # Signs: θ > 0 (robot leaning forward over the wheel) drives the wheel forward.
    assert (k[:, 0, 0] < 0).all() and (k[:, 1, 4] > 0).all()
    # The history gains are a fraction of a command: the law leans on the state, not on its past.
    assert np.abs(k[:, :, 6:]).max() < 1.0


def test_fit_in_metres(design):
    """The polynomial variable is L0 in metres: the fit reproduces K at L0 = 0.18, not 0.2·L0."""
    i = int(np.argmin(np.abs(design.sweep.l0_m - 0.18)))
    l0 = design.sweep.l0_m[i]
    k = eval_f32(design.fit.coeffs32, np.array([l0]))[0]
    np.testing.assert_allclose(k, design.sweep.k[i], atol=0.01 * np.abs(design.sweep.k).max())


@pytest.mark.parametrize("v", [0.11, -9.972535, 1e-7, 123456.0, 0.0, 3.0])
def test_f32_literals_round_trip(v):
    s = f32_literal(v)
    assert "." in s and np.float32(s) == np.float32(v)
