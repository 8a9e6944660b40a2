"""Torque–speed envelopes: public figures, shape, and agreement with the MJCF ctrlrange."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg import model as wm
from wheelleg import motors

RPM = 2 * np.pi / 60


def test_public_figures():
    assert motors.CYBERGEAR.peak_torque_nm == 12.0
    assert motors.CYBERGEAR.rated_torque_nm == 4.0
    assert motors.CYBERGEAR.no_load_speed_rad_s == pytest.approx(296 * RPM)
    assert motors.M3508.peak_torque_nm == pytest.approx(6.0)
    assert motors.M3508.rated_torque_nm == 3.0
    assert motors.M3508.no_load_speed_rad_s == pytest.approx(482 * RPM)


@pytest.mark.parametrize("spec", [motors.CYBERGEAR, motors.M3508])
def test_envelope_shape(spec):
    # standstill and braking: full peak either way
    assert spec.limit(100.0, 0.0) == spec.peak_torque_nm
    assert spec.limit(-100.0, 0.0) == -spec.peak_torque_nm
    assert spec.limit(-100.0, 0.9 * spec.no_load_speed_rad_s) == -spec.peak_torque_nm
    # rated point and no-load point lie on the envelope
    assert spec.limit(100.0, spec.rated_speed_rad_s) == pytest.approx(spec.rated_torque_nm)
    assert spec.limit(-100.0, -spec.rated_speed_rad_s) == pytest.approx(-spec.rated_torque_nm)
    assert spec.limit(100.0, spec.no_load_speed_rad_s) == pytest.approx(0.0, abs=1e-12)
    assert spec.limit(100.0, 2 * spec.no_load_speed_rad_s) == 0.0
    # below the corner the peak is available; small commands pass unchanged
    assert spec.limit(100.0, 0.99 * spec.corner_speed_rad_s) == spec.peak_torque_nm
    assert spec.limit(0.5, 0.5 * spec.no_load_speed_rad_s) == 0.5
    # vectorised
    out = spec.limit(np.full(3, 100.0), np.array([0.0, spec.rated_speed_rad_s, spec.no_load_speed_rad_s]))
    np.testing.assert_allclose(out, [spec.peak_torque_nm, spec.rated_torque_nm, 0.0], atol=1e-12)


def test_ctrlrange_is_peak_torque(scene_model):
    m = scene_model
    for name, spec in motors.ACTUATOR_MOTORS.items():
        np.testing.assert_allclose(m.actuator_ctrlrange[m.actuator(name).id], [-spec.peak_torque_nm, spec.peak_torque_nm])
    p = wm.params()["motor"]
    for key, spec in (("hip", motors.CYBERGEAR), ("wheel", motors.M3508)):
        assert p[key]["peak_torque_nm"] == pytest.approx(spec.peak_torque_nm)
        assert p[key]["rated_torque_nm"] == pytest.approx(spec.rated_torque_nm)
        assert p[key]["rated_speed_rad_s"] == pytest.approx(spec.rated_speed_rad_s, abs=1e-3)
        assert p[key]["no_load_speed_rad_s"] == pytest.approx(spec.no_load_speed_rad_s, abs=1e-3)
