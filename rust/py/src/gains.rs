//! The generated gain schedule and robot constants for Python.

use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use wheelleg_core::gains::{GAINS, ROBOT};

/// K(L0) as a 2×6 array (rows T, Tp; columns θ, θ̇, x, ẋ, φ, φ̇), u = −K (x − x_ref).
///
/// Outside [L0_MIN_M, L0_MAX_M] the schedule clamps, as the controller does;
/// with `strict=True` that raises `ValueError` instead.
#[pyfunction]
#[pyo3(signature = (l0, strict=false))]
fn lqr_gain<'py>(py: Python<'py>, l0: f32, strict: bool) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let g = GAINS.eval(l0);
    if strict && g.clamped {
        return Err(PyValueError::new_err(format!(
            "l0_m = {l0} is outside the gain schedule's range [{}, {}] m",
            GAINS.l0_min_m, GAINS.l0_max_m
        )));
    }
    let rows: Vec<Vec<f64>> = g.k.iter().map(|r| r.iter().map(|v| f64::from(*v)).collect()).collect();
    Ok(PyArray2::from_vec2(py, &rows)?)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_function(wrap_pyfunction!(lqr_gain, m)?)?;
    m.add("L0_MIN_M", GAINS.l0_min_m)?;
    m.add("L0_MAX_M", GAINS.l0_max_m)?;
    let flat: Vec<f64> = GAINS.coeffs.iter().flatten().flatten().map(|v| f64::from(*v)).collect();
    let coeffs: Bound<'_, PyArray3<f64>> = flat.into_pyarray(py).reshape([2, 6, 4])?;
    m.add("GAIN_COEFFS", coeffs)?;
    let robot = PyDict::new(py);
    let fb = ROBOT.five_bar;
    for (k, v) in [
        ("l1_m", fb.l1_m),
        ("l2_m", fb.l2_m),
        ("l3_m", fb.l3_m),
        ("l4_m", fb.l4_m),
        ("l5_m", fb.l5_m),
        ("wheel_radius_m", ROBOT.wheel_radius_m),
        ("half_track_m", ROBOT.half_track_m),
        ("body_mass_kg", ROBOT.body_mass_kg),
        ("leg_mass_kg", ROBOT.leg_mass_kg),
        ("wheel_mass_kg", ROBOT.wheel_mass_kg),
        ("leg_mass_at_wheel_kg", ROBOT.leg_mass_at_wheel_kg),
        ("total_mass_kg", ROBOT.total_mass_kg),
        ("gravity_m_s2", ROBOT.gravity_m_s2),
        ("hip_stop_rad", ROBOT.hip_stop_rad),
        ("standing_l0_m", ROBOT.standing_l0_m),
        ("hip_torque_max_nm", ROBOT.hip_torque_max_nm),
        ("wheel_torque_max_nm", ROBOT.wheel_torque_max_nm),
        ("wheel_no_load_speed_rad_s", ROBOT.wheel_no_load_speed_rad_s),
    ] {
        robot.set_item(k, v)?;
    }
    m.add("ROBOT", robot)?;
    Ok(())
}
