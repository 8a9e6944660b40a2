//! The gain schedule and robot constants for Python: the compiled-in ones
//! (`GAINS`, `ROBOT`) and a robot folder's, loaded at run time from the data
//! file `python -m lqr_design --data` writes (`robot.json`).

use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use wheelleg_core::fivebar::FiveBar;
use wheelleg_core::gains::{GAINS, ROBOT};
use wheelleg_core::robot::RobotParams;
use wheelleg_core::schedule::{GainTable, HISTORY_COLUMNS, INPUTS, STATES};

/// Name of the data file in a robot folder.
pub const DATA_FILE: &str = "robot.json";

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

/// The robot constants as (name, value) pairs, in `ROBOT`'s order.
fn robot_items(r: &RobotParams) -> [(&'static str, f32); 23] {
    let fb = r.five_bar;
    [
        ("l1_m", fb.l1_m),
        ("l2_m", fb.l2_m),
        ("l3_m", fb.l3_m),
        ("l4_m", fb.l4_m),
        ("l5_m", fb.l5_m),
        ("wheel_radius_m", r.wheel_radius_m),
        ("half_track_m", r.half_track_m),
        ("body_mass_kg", r.body_mass_kg),
        ("leg_mass_kg", r.leg_mass_kg),
        ("wheel_mass_kg", r.wheel_mass_kg),
        ("leg_mass_at_wheel_kg", r.leg_mass_at_wheel_kg),
        ("total_mass_kg", r.total_mass_kg),
        ("gravity_m_s2", r.gravity_m_s2),
        ("hip_stop_rad", r.hip_stop_rad),
        ("standing_l0_m", r.standing_l0_m),
        ("hip_torque_max_nm", r.hip_torque_max_nm),
        ("wheel_torque_max_nm", r.wheel_torque_max_nm),
        ("hip_inertia_kgm2", r.hip_inertia_kgm2),
        ("wheel_no_load_speed_rad_s", r.wheel_no_load_speed_rad_s),
        ("wheel_inertia_kgm2", r.wheel_inertia_kgm2),
        ("wheel_armature_kgm2", r.wheel_armature_kgm2),
        ("thigh_mass_kg", r.thigh_mass_kg),
        ("shank_mass_kg", r.shank_mass_kg),
    ]
}

/// The robot constants as a dict (the keys of `wheelleg.ROBOT`).
pub fn robot_dict<'py>(py: Python<'py>, r: &RobotParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in robot_items(r) {
        d.set_item(k, v)?;
    }
    Ok(d)
}

fn bad(source: &str, key: &str, what: impl core::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{source}: {key}: {what}"))
}

/// A mapping's entry, or an error naming the source and the key.
fn entry<'py>(source: &str, d: &Bound<'py, PyAny>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key).map_err(|_| bad(source, key, "missing"))
}

/// A finite number.
fn number(source: &str, d: &Bound<'_, PyAny>, key: &str) -> PyResult<f32> {
    let v: f32 = entry(source, d, key)?.extract().map_err(|_| bad(source, key, "must be a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(source, key, format!("must be finite, got {v}")))
    }
}

/// A finite number > 0.
fn positive(source: &str, d: &Bound<'_, PyAny>, key: &str) -> PyResult<f32> {
    let v = number(source, d, key)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(bad(source, key, format!("must be > 0, got {v}")))
    }
}

fn non_negative(source: &str, d: &Bound<'_, PyAny>, key: &str) -> PyResult<f32> {
    let v = number(source, d, key)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(bad(source, key, format!("must be >= 0, got {v}")))
    }
}

fn gain_table(source: &str, g: &Bound<'_, PyAny>) -> PyResult<GainTable> {
    let l0_min_m = positive(source, g, "l0_min_m")?;
    let l0_max_m = positive(source, g, "l0_max_m")?;
    if l0_max_m <= l0_min_m {
        return Err(bad(source, "gains.l0_max_m", format!("must exceed l0_min_m = {l0_min_m}, got {l0_max_m}")));
    }
    // dlqr: the discrete design's period and its gains on the controller's past inputs
    let period_s = positive(source, g, "period_s")?;
    let mut coeffs = [[[0.0f32; 4]; STATES]; INPUTS];
    cubic_rows(source, g, "coeffs", coeffs.as_flattened_mut())?;
    let mut history_coeffs = [[[0.0f32; 4]; HISTORY_COLUMNS]; INPUTS];
    cubic_rows(source, g, "history_coeffs", history_coeffs.as_flattened_mut())?;
    Ok(GainTable { l0_min_m, l0_max_m, period_s, coeffs, history_coeffs })
}

/// `INPUTS` rows of cubic coefficients `[c0, c1, c2, c3]`, `dst.len() / INPUTS` columns each.
fn cubic_rows(source: &str, g: &Bound<'_, PyAny>, key: &str, dst: &mut [[f32; 4]]) -> PyResult<()> {
    let cols = dst.len() / INPUTS;
    let what = format!("must be {INPUTS}×{cols}×4 numbers");
    let full = format!("gains.{key}");
    let rows: Vec<Vec<Vec<f32>>> = entry(source, g, key)?.extract().map_err(|_| bad(source, &full, &what))?;
    let shape_ok = rows.len() == INPUTS && rows.iter().all(|r| r.len() == cols && r.iter().all(|c| c.len() == 4));
    if !shape_ok {
        return Err(bad(source, &full, &what));
    }
    for (d, src) in dst.iter_mut().flatten().zip(rows.iter().flatten().flatten()) {
        if !src.is_finite() {
            return Err(bad(source, &full, format!("must be finite, got {src}")));
        }
        *d = *src;
    }
    Ok(())
}

fn robot_params(source: &str, r: &Bound<'_, PyAny>) -> PyResult<RobotParams> {
    let p = |k: &str| positive(source, r, k);
    Ok(RobotParams {
        five_bar: FiveBar { l1_m: p("l1_m")?, l2_m: p("l2_m")?, l3_m: p("l3_m")?, l4_m: p("l4_m")?, l5_m: p("l5_m")? },
        wheel_radius_m: p("wheel_radius_m")?,
        half_track_m: p("half_track_m")?,
        body_mass_kg: p("body_mass_kg")?,
        leg_mass_kg: p("leg_mass_kg")?,
        wheel_mass_kg: p("wheel_mass_kg")?,
        leg_mass_at_wheel_kg: p("leg_mass_at_wheel_kg")?,
        total_mass_kg: p("total_mass_kg")?,
        gravity_m_s2: p("gravity_m_s2")?,
        hip_stop_rad: number(source, r, "hip_stop_rad")?,
        standing_l0_m: p("standing_l0_m")?,
        hip_torque_max_nm: p("hip_torque_max_nm")?,
        wheel_torque_max_nm: p("wheel_torque_max_nm")?,
        wheel_no_load_speed_rad_s: p("wheel_no_load_speed_rad_s")?,
        wheel_inertia_kgm2: p("wheel_inertia_kgm2")?,
        wheel_armature_kgm2: non_negative(source, r, "wheel_armature_kgm2")?,
        hip_inertia_kgm2: p("hip_inertia_kgm2")?,
        thigh_mass_kg: p("thigh_mass_kg")?,
        shank_mass_kg: p("shank_mass_kg")?,
    })
}

/// A robot's constants and gain table from `robot`: a robot folder (or its
/// `robot.json`) as a str or os.PathLike, an object with a `controller_data`
/// attribute (a loaded robot, wheelleg.robot_dir.RobotDir), or that data itself:
/// `{"gains": {"l0_min_m", "l0_max_m", "period_s", "coeffs", "history_coeffs"}, "robot": {the keys of ROBOT}}`.
pub fn load_robot(py: Python<'_>, robot: &Bound<'_, PyAny>) -> PyResult<(RobotParams, GainTable)> {
    let (source, data) = if robot.is_instance_of::<PyDict>() {
        ("robot data".to_string(), robot.clone())
    } else if robot.hasattr("controller_data")? {
        let data = robot.getattr("controller_data")?;
        (format!("{}", robot.str()?), data)
    } else {
        let path: std::path::PathBuf = py.import("os")?.call_method1("fspath", (robot,))?.extract()?;
        let file = if path.is_dir() { path.join(DATA_FILE) } else { path };
        let text = std::fs::read_to_string(&file).map_err(|e| {
            PyValueError::new_err(format!(
                "{}: cannot read the robot's data file ({e}); `wheelleg robot build DIR` writes it",
                file.display()
            ))
        })?;
        let data = py
            .import("json")?
            .call_method1("loads", (PyString::new(py, &text),))
            .map_err(|e| PyValueError::new_err(format!("{}: not JSON: {e}", file.display())))?;
        (file.display().to_string(), data)
    };
    let gains = gain_table(&source, &entry(&source, &data, "gains")?)?;
    let params = robot_params(&source, &entry(&source, &data, "robot")?)?;
    Ok((params, gains))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_function(wrap_pyfunction!(lqr_gain, m)?)?;
    m.add("L0_MIN_M", GAINS.l0_min_m)?;
    m.add("L0_MAX_M", GAINS.l0_max_m)?;
    let flat: Vec<f64> = GAINS.coeffs.iter().flatten().flatten().map(|v| f64::from(*v)).collect();
    let coeffs: Bound<'_, PyArray3<f64>> = flat.into_pyarray(py).reshape([2, 6, 4])?;
    m.add("GAIN_COEFFS", coeffs)?;
    // dlqr: the gains on the controller's past inputs and the period they were designed at
    let flat: Vec<f64> = GAINS.history_coeffs.iter().flatten().flatten().map(|v| f64::from(*v)).collect();
    let history: Bound<'_, PyArray3<f64>> = flat.into_pyarray(py).reshape([INPUTS, HISTORY_COLUMNS, 4])?;
    m.add("GAIN_HISTORY_COEFFS", history)?;
    m.add("GAIN_PERIOD_S", GAINS.period_s)?;
    m.add("ROBOT", robot_dict(py, &ROBOT)?)?;
    m.add("ROBOT_DATA_FILE", DATA_FILE)?;
    Ok(())
}
