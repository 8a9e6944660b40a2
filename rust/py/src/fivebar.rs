//! `FiveBar` and `LegPose` for Python, with vectorised `*_many` forms.
//!
//! The core computes in f32; the vectorised forms take any float array-like
//! and return float64 arrays holding those f32 results.

use crate::errors::{to_py, to_py_at};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayLike1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use wheelleg_core::gains::ROBOT;
use wheelleg_core::{FiveBar, LegPose};

/// Two float64 arrays, e.g. (φ1, φ4).
type ArrayPair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Link lengths of a five-bar leg (m); defaults are the seed robot's.
#[pyclass(name = "FiveBar", module = "wheelleg._native", frozen)]
#[derive(Clone, Copy)]
pub struct PyFiveBar {
    inner: FiveBar,
}

/// One pose of the leg from the forward kinematics.
#[pyclass(name = "LegPose", module = "wheelleg._native", frozen)]
#[derive(Clone, Copy)]
pub struct PyLegPose {
    inner: LegPose,
}

#[pymethods]
impl PyLegPose {
    /// Virtual leg length (m).
    #[getter]
    fn l0(&self) -> f32 {
        self.inner.l0_m
    }
    /// Virtual leg angle (rad), π/2 when perpendicular to AE.
    #[getter]
    fn phi0(&self) -> f32 {
        self.inner.phi0_rad
    }
    /// Rear hip angle φ1 (rad).
    #[getter]
    fn phi1(&self) -> f32 {
        self.inner.phi1_rad
    }
    /// Front hip angle φ4 (rad).
    #[getter]
    fn phi4(&self) -> f32 {
        self.inner.phi4_rad
    }
    /// Rear shank angle φ2 (rad).
    #[getter]
    fn phi2(&self) -> f32 {
        self.inner.phi2_rad
    }
    /// Front shank angle φ3 (rad).
    #[getter]
    fn phi3(&self) -> f32 {
        self.inner.phi3_rad
    }
    /// Rear knee B (x, y) in the leg frame (m).
    #[getter]
    fn b(&self) -> (f32, f32) {
        (self.inner.b.x_m, self.inner.b.y_m)
    }
    /// Front knee D (x, y) in the leg frame (m).
    #[getter]
    fn d(&self) -> (f32, f32) {
        (self.inner.d.x_m, self.inner.d.y_m)
    }
    /// Wheel axle C (x, y) in the leg frame (m).
    #[getter]
    fn c(&self) -> (f32, f32) {
        (self.inner.c.x_m, self.inner.c.y_m)
    }
    fn __repr__(&self) -> String {
        format!(
            "LegPose(l0={:.6} m, phi0={:.6} rad, phi1={:.6}, phi4={:.6}, c=({:.6}, {:.6}))",
            self.inner.l0_m,
            self.inner.phi0_rad,
            self.inner.phi1_rad,
            self.inner.phi4_rad,
            self.inner.c.x_m,
            self.inner.c.y_m
        )
    }
}

impl PyFiveBar {
    pub fn core(&self) -> FiveBar {
        self.inner
    }

    fn pose(&self, phi1: f32, phi4: f32) -> PyResult<LegPose> {
        self.inner.forward(phi1, phi4).map_err(to_py)
    }
}

/// Two equal-length 1-D arrays, or a `ValueError` naming them.
fn same_len<'a>(
    a: &'a PyArrayLike1<'_, f64, AllowTypeChange>,
    b: &'a PyArrayLike1<'_, f64, AllowTypeChange>,
    names: (&str, &str),
) -> PyResult<(&'a [f64], &'a [f64])> {
    let (a, b) = (a.as_slice()?, b.as_slice()?);
    if a.len() != b.len() {
        return Err(PyValueError::new_err(format!(
            "{} has {} elements but {} has {}",
            names.0,
            a.len(),
            names.1,
            b.len()
        )));
    }
    Ok((a, b))
}

#[pymethods]
impl PyFiveBar {
    #[new]
    /// Link lengths L1..L5 (m); by default the robot's (`wheelleg.ROBOT`, generated from params.toml).
    #[pyo3(signature = (l1=ROBOT.five_bar.l1_m, l2=ROBOT.five_bar.l2_m, l3=ROBOT.five_bar.l3_m, l4=ROBOT.five_bar.l4_m, l5=ROBOT.five_bar.l5_m))]
    fn new(l1: f32, l2: f32, l3: f32, l4: f32, l5: f32) -> PyResult<Self> {
        Ok(PyFiveBar { inner: FiveBar::new(l1, l2, l3, l4, l5).map_err(to_py)? })
    }

    #[getter]
    fn l1(&self) -> f32 {
        self.inner.l1_m
    }
    #[getter]
    fn l2(&self) -> f32 {
        self.inner.l2_m
    }
    #[getter]
    fn l3(&self) -> f32 {
        self.inner.l3_m
    }
    #[getter]
    fn l4(&self) -> f32 {
        self.inner.l4_m
    }
    #[getter]
    fn l5(&self) -> f32 {
        self.inner.l5_m
    }

    fn __repr__(&self) -> String {
        let g = self.inner;
        format!("FiveBar(l1={}, l2={}, l3={}, l4={}, l5={})", g.l1_m, g.l2_m, g.l3_m, g.l4_m, g.l5_m)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    /// Forward kinematics (φ1, φ4) (rad) → `LegPose`.
    fn forward(&self, phi1: f32, phi4: f32) -> PyResult<PyLegPose> {
        Ok(PyLegPose { inner: self.pose(phi1, phi4)? })
    }

    /// Inverse kinematics (L0 (m), φ0 (rad)) → (φ1, φ4) (rad) on the working branch.
    fn inverse(&self, l0: f32, phi0: f32) -> PyResult<(f32, f32)> {
        self.inner.inverse(l0, phi0).map_err(to_py)
    }

    /// J = ∂(L0, φ0)/∂(φ1, φ4) as a 2×2 array (row 0 in m/rad, row 1 in rad/rad).
    fn jacobian<'py>(&self, py: Python<'py>, phi1: f32, phi4: f32) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let j = self.inner.jacobian(&self.pose(phi1, phi4)?).map_err(to_py)?;
        let [r0, r1] = j.to_array().map(|r| r.map(f64::from));
        Ok(PyArray2::from_vec2(py, &[r0.to_vec(), r1.to_vec()])?)
    }

    /// VMC: (F (N), Tp (N·m)) → hip torques (T1, T4) (N·m) = Jᵀ (F, Tp).
    fn joint_torques(&self, phi1: f32, phi4: f32, force: f32, torque: f32) -> PyResult<(f32, f32)> {
        self.inner.joint_torques(&self.pose(phi1, phi4)?, force, torque).map_err(to_py)
    }

    /// Inverse VMC: hip torques (T1, T4) (N·m) → (F (N), Tp (N·m)).
    fn virtual_forces(&self, phi1: f32, phi4: f32, t1: f32, t4: f32) -> PyResult<(f32, f32)> {
        self.inner.virtual_forces(&self.pose(phi1, phi4)?, t1, t4).map_err(to_py)
    }

    /// Joint rates (rad/s) → (L̇0 (m/s), φ̇0 (rad/s)).
    fn leg_velocity(&self, phi1: f32, phi4: f32, dphi1: f32, dphi4: f32) -> PyResult<(f32, f32)> {
        self.inner.leg_velocity(&self.pose(phi1, phi4)?, dphi1, dphi4).map_err(to_py)
    }

    /// Vectorised forward kinematics over arrays φ1, φ4 (rad).
    ///
    /// Returns a dict of arrays `l0`, `phi0`, `phi2`, `phi3`, `cx`, `cy`.
    /// With `strict=True` (default) the first bad pose raises `ValueError`
    /// naming its index; with `strict=False` bad poses give NaN and
    /// `ok[i] = False`.
    #[pyo3(signature = (phi1, phi4, strict=true))]
    fn forward_many<'py>(
        &self,
        py: Python<'py>,
        phi1: PyArrayLike1<'py, f64, AllowTypeChange>,
        phi4: PyArrayLike1<'py, f64, AllowTypeChange>,
        strict: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (p1, p4) = same_len(&phi1, &phi4, ("phi1", "phi4"))?;
        let n = p1.len();
        let mut cols: [Vec<f64>; 6] = core::array::from_fn(|_| Vec::with_capacity(n));
        let mut ok = Vec::with_capacity(n);
        for (i, (&a, &b)) in p1.iter().zip(p4).enumerate() {
            let vals = match self.inner.forward(a as f32, b as f32) {
                Ok(p) => {
                    ok.push(true);
                    [p.l0_m, p.phi0_rad, p.phi2_rad, p.phi3_rad, p.c.x_m, p.c.y_m].map(f64::from)
                }
                Err(e) if strict => return Err(to_py_at(e, i)),
                Err(_) => {
                    ok.push(false);
                    [f64::NAN; 6]
                }
            };
            for (col, v) in cols.iter_mut().zip(vals) {
                col.push(v);
            }
        }
        let out = PyDict::new(py);
        for (name, col) in ["l0", "phi0", "phi2", "phi3", "cx", "cy"].into_iter().zip(cols) {
            out.set_item(name, col.into_pyarray(py))?;
        }
        out.set_item("ok", ok.into_pyarray(py))?;
        Ok(out)
    }

    /// Vectorised inverse kinematics over arrays L0 (m), φ0 (rad);
    /// returns (φ1, φ4) arrays. `strict` as in `forward_many`.
    #[pyo3(signature = (l0, phi0, strict=true))]
    fn inverse_many<'py>(
        &self,
        py: Python<'py>,
        l0: PyArrayLike1<'py, f64, AllowTypeChange>,
        phi0: PyArrayLike1<'py, f64, AllowTypeChange>,
        strict: bool,
    ) -> PyResult<ArrayPair<'py>> {
        let (l, p) = same_len(&l0, &phi0, ("l0", "phi0"))?;
        let mut q1 = Vec::with_capacity(l.len());
        let mut q4 = Vec::with_capacity(l.len());
        for (i, (&a, &b)) in l.iter().zip(p).enumerate() {
            let (x, y) = match self.inner.inverse(a as f32, b as f32) {
                Ok((x, y)) => (f64::from(x), f64::from(y)),
                Err(e) if strict => return Err(to_py_at(e, i)),
                Err(_) => (f64::NAN, f64::NAN),
            };
            q1.push(x);
            q4.push(y);
        }
        Ok((q1.into_pyarray(py), q4.into_pyarray(py)))
    }

    /// Vectorised Jacobian: an (N, 2, 2) array for arrays φ1, φ4.
    #[pyo3(signature = (phi1, phi4, strict=true))]
    fn jacobian_many<'py>(
        &self,
        py: Python<'py>,
        phi1: PyArrayLike1<'py, f64, AllowTypeChange>,
        phi4: PyArrayLike1<'py, f64, AllowTypeChange>,
        strict: bool,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (p1, p4) = same_len(&phi1, &phi4, ("phi1", "phi4"))?;
        let mut flat = Vec::with_capacity(4 * p1.len());
        for (i, (&a, &b)) in p1.iter().zip(p4).enumerate() {
            let j = self.inner.forward(a as f32, b as f32).and_then(|p| self.inner.jacobian(&p));
            let m = match j {
                Ok(j) => j.to_array().map(|r| r.map(f64::from)),
                Err(e) if strict => return Err(to_py_at(e, i)),
                Err(_) => [[f64::NAN; 2]; 2],
            };
            flat.extend_from_slice(&[m[0][0], m[0][1], m[1][0], m[1][1]]);
        }
        let arr = flat.into_pyarray(py);
        arr.reshape([p1.len(), 2, 2])
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFiveBar>()?;
    m.add_class::<PyLegPose>()?;
    Ok(())
}
