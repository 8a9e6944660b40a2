//! The Mahony attitude filter (`wheelleg_core::ahrs`) for Python.

use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLike2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use wheelleg_core::ahrs::{Ahrs, AhrsConfig};

use crate::errors::to_py;

fn vec3(name: &str, v: &[f32]) -> PyResult<[f32; 3]> {
    <[f32; 3]>::try_from(v).map_err(|_| PyValueError::new_err(format!("{name} needs 3 values, got {}", v.len())))
}

/// Mahony attitude filter: gyro (rad/s) + accelerometer (m/s²) → quaternion body → world.
#[pyclass(name = "Ahrs", module = "wheelleg._native")]
pub struct PyAhrs {
    pub(crate) inner: Ahrs,
}

#[pymethods]
impl PyAhrs {
    /// The defaults are `AhrsConfig::DEFAULT` (literals here for the signature;
    /// tests/unit/test_ahrs_sil.py checks that they agree).
    #[new]
    #[pyo3(signature = (
        kp_per_s=1.0,
        ki_per_s2=0.2,
        warmup_kp_per_s=10.0,
        warmup_s=1.0,
        gravity_m_s2=9.81,
        accel_norm_tolerance=0.1,
        accel_rejection_rad=0.034906585,
        recovery_s=10.0,
        gyro_bias_max_rad_s=0.05,
        gyro_max_rad_s=40.0,
        dt_max_s=0.05,
        aid_halving_m_s2=2.0,
        quat_wxyz=None,
        settled=false,
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        kp_per_s: f32,
        ki_per_s2: f32,
        warmup_kp_per_s: f32,
        warmup_s: f32,
        gravity_m_s2: f32,
        accel_norm_tolerance: f32,
        accel_rejection_rad: f32,
        recovery_s: f32,
        gyro_bias_max_rad_s: f32,
        gyro_max_rad_s: f32,
        dt_max_s: f32,
        aid_halving_m_s2: f32,
        quat_wxyz: Option<Vec<f32>>,
        settled: bool,
    ) -> PyResult<Self> {
        let config = AhrsConfig {
            kp_per_s,
            ki_per_s2,
            warmup_kp_per_s,
            warmup_s,
            gravity_m_s2,
            accel_norm_tolerance,
            accel_rejection_rad,
            recovery_s,
            gyro_bias_max_rad_s,
            gyro_max_rad_s,
            dt_max_s,
            aid_halving_m_s2,
        };
        config.check().map_err(to_py)?;
        let inner = match quat_wxyz {
            None => Ahrs::new(config),
            Some(q) => {
                let q = <[f32; 4]>::try_from(q.as_slice())
                    .map_err(|_| PyValueError::new_err(format!("quat_wxyz needs 4 values, got {}", q.len())))?;
                if settled {
                    Ahrs::settled(config, q)
                } else {
                    Ahrs::from_quat(config, q)
                }
            }
        };
        Ok(PyAhrs { inner })
    }

    /// One sample; returns the quaternion (w, x, y, z).
    fn update(&mut self, gyro_rad_s: Vec<f32>, accel_m_s2: Vec<f32>, dt: f32) -> PyResult<(f32, f32, f32, f32)> {
        let g = vec3("gyro_rad_s", &gyro_rad_s)?;
        let a = vec3("accel_m_s2", &accel_m_s2)?;
        let [w, x, y, z] = self.inner.update(g, a, dt);
        Ok((w, x, y, z))
    }

    /// Runs the filter over (n, 3) arrays of samples `dt` apart; returns the (n, 4) quaternions.
    fn update_many<'py>(
        &mut self,
        py: Python<'py>,
        gyro_rad_s: PyArrayLike2<'py, f64, AllowTypeChange>,
        accel_m_s2: PyArrayLike2<'py, f64, AllowTypeChange>,
        dt: f32,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (g, a) = (gyro_rad_s.as_array(), accel_m_s2.as_array());
        if g.ncols() != 3 || a.ncols() != 3 || g.nrows() != a.nrows() {
            return Err(PyValueError::new_err(format!(
                "gyro_rad_s and accel_m_s2 must both be (n, 3), got {:?} and {:?}",
                g.shape(),
                a.shape()
            )));
        }
        let mut out = Vec::with_capacity(4 * g.nrows());
        for (gr, ar) in g.rows().into_iter().zip(a.rows()) {
            let gv: [f32; 3] = core::array::from_fn(|i| gr.get(i).copied().unwrap_or(f64::NAN) as f32);
            let av: [f32; 3] = core::array::from_fn(|i| ar.get(i).copied().unwrap_or(f64::NAN) as f32);
            out.extend(self.inner.update(gv, av, dt).map(f64::from));
        }
        out.into_pyarray(py).reshape([g.nrows(), 4])
    }

    /// Back to the power-up state: no attitude, no bias.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The current attitude (w, x, y, z).
    #[getter]
    fn quat_wxyz(&self) -> (f32, f32, f32, f32) {
        let [w, x, y, z] = self.inner.quat_wxyz();
        (w, x, y, z)
    }

    /// Estimated gyro bias (rad/s), body frame.
    #[getter]
    fn gyro_bias_rad_s(&self) -> (f32, f32, f32) {
        let [x, y, z] = self.inner.gyro_bias_rad_s();
        (x, y, z)
    }

    #[getter]
    fn initialised(&self) -> bool {
        self.inner.status().initialised
    }

    #[getter]
    fn warming_up(&self) -> bool {
        self.inner.status().warming_up
    }

    #[getter]
    fn accel_used(&self) -> bool {
        self.inner.status().accel_used
    }

    #[getter]
    fn recovering(&self) -> bool {
        self.inner.status().recovering
    }

    /// The configuration as a dict of the constructor's keyword arguments.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config_dict(py, self.inner.config())
    }

    /// `AhrsConfig::DEFAULT` of the core, keyed like the constructor's arguments.
    #[staticmethod]
    fn default_config(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        config_dict(py, &AhrsConfig::DEFAULT)
    }
}

fn config_dict<'py>(py: Python<'py>, c: &AhrsConfig) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("kp_per_s", c.kp_per_s),
        ("ki_per_s2", c.ki_per_s2),
        ("warmup_kp_per_s", c.warmup_kp_per_s),
        ("warmup_s", c.warmup_s),
        ("gravity_m_s2", c.gravity_m_s2),
        ("accel_norm_tolerance", c.accel_norm_tolerance),
        ("accel_rejection_rad", c.accel_rejection_rad),
        ("recovery_s", c.recovery_s),
        ("gyro_bias_max_rad_s", c.gyro_bias_max_rad_s),
        ("gyro_max_rad_s", c.gyro_max_rad_s),
        ("dt_max_s", c.dt_max_s),
        ("aid_halving_m_s2", c.aid_halving_m_s2),
    ] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyAhrs>()
}
