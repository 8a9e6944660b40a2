//! The core's calibration routines and the flash record for Python: `HipCalibration`
//! (hip zeros on the mechanical stops), `LevelCalibration` (the IMU mounting on a level
//! floor), `TurnCalibration` (the gyro's scale on a turntable), `encode_config_record` /
//! `decode_config_record` (`config_store`). The SIL's
//! factory calibration (`wheelleg.sim.calibration`) drives them period by period
//! through the emulated robot, as the firmware does on the real one.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use wheelleg_core::calibration::{self, CalibrationConfig, CalibrationState, HipReading};
use wheelleg_core::config_store::{self, StoreStatus, StoredConfig};
use wheelleg_core::gyro_scale::{self, GyroScale, TurnConfig, TurnState};
use wheelleg_core::imu_mounting::{self, ImuMounting, LevelConfig, LevelState};

use crate::protocol::state_from_dicts;

fn remote_of(remote: Option<&Bound<'_, PyDict>>) -> PyResult<Option<wheelleg_core::protocol::dbus::RemoteState>> {
    remote.map(|d| state_from_dicts([Some(d), None])).transpose()
}

/// Hip zero calibration on the mechanical stops (rust/core/src/calibration.rs).
#[pyclass(name = "HipCalibration", module = "wheelleg._native")]
pub struct PyHipCalibration {
    inner: calibration::HipCalibration,
}

#[pymethods]
impl PyHipCalibration {
    /// `sign`: the hips' motor signs (MOTOR_SIGN[:4]); `set_zero`: send the CyberGear
    /// set-zero frame and read back ≈ 0 (the firmware), or record the reading on the stop.
    #[new]
    #[pyo3(signature = (sign, *, set_zero=false))]
    fn new(sign: [f32; 4], set_zero: bool) -> Self {
        let cfg = CalibrationConfig { set_zero, ..CalibrationConfig::DEFAULT };
        PyHipCalibration { inner: calibration::HipCalibration::new(cfg, sign) }
    }

    /// One period: the remote (a dict of DBUS fields, None: no remote), the hips' readings
    /// (motor frames: angle rad, speed rad/s, fresh; None for an offline hip), the chassis
    /// disabled, the period (s). Returns (hip torques (4,) N·m or None, set_zero, the zero
    /// offsets (4,) rad once when finished, else None).
    #[pyo3(signature = (remote, angle_rad, speed_rad_s, fresh, chassis_idle, dt_s))]
    #[allow(clippy::type_complexity)]
    fn update(
        &mut self,
        remote: Option<&Bound<'_, PyDict>>,
        angle_rad: [f32; 4],
        speed_rad_s: [f32; 4],
        fresh: [bool; 4],
        chassis_idle: bool,
        dt_s: f32,
    ) -> PyResult<(Option<[f32; 4]>, bool, Option<[f32; 4]>)> {
        let remote = remote_of(remote)?;
        let mut hips = [None; 4];
        for (h, ((&angle_rad, &speed_rad_s), &fresh)) in
            hips.iter_mut().zip(angle_rad.iter().zip(&speed_rad_s).zip(&fresh))
        {
            *h = Some(HipReading { angle_rad, speed_rad_s, fresh });
        }
        let out = self.inner.update(remote.as_ref(), &hips, chassis_idle, dt_s);
        Ok((out.hip_torque_nm, out.set_zero, out.finished))
    }

    /// Where the routine is: idle, armed, pushing, zeroing, verifying, done, failed.
    #[getter]
    fn state(&self) -> &'static str {
        match self.inner.state() {
            CalibrationState::Idle => "idle",
            CalibrationState::Armed { .. } => "armed",
            CalibrationState::Pushing { .. } => "pushing",
            CalibrationState::Zeroing => "zeroing",
            CalibrationState::Verifying { .. } => "verifying",
            CalibrationState::Done { .. } => "done",
            CalibrationState::Failed(_) => "failed",
        }
    }

    /// Why it failed (the core's error, as text), or None.
    #[getter]
    fn error(&self) -> Option<String> {
        match self.inner.state() {
            CalibrationState::Failed(e) => Some(format!("{e:?}")),
            _ => None,
        }
    }
}

/// The IMU mounting's level calibration (rust/core/src/imu_mounting.rs).
#[pyclass(name = "LevelCalibration", module = "wheelleg._native")]
pub struct PyLevelCalibration {
    inner: imu_mounting::LevelCalibration,
}

#[pymethods]
impl PyLevelCalibration {
    /// `current_rotvec_rad`: the mounting the samples are already corrected by.
    #[new]
    #[pyo3(signature = (current_rotvec_rad=[0.0; 3]))]
    fn new(current_rotvec_rad: [f32; 3]) -> Self {
        let current = ImuMounting::from_rotvec(current_rotvec_rad);
        PyLevelCalibration { inner: imu_mounting::LevelCalibration::new(LevelConfig::DEFAULT, current) }
    }

    /// One period: the remote (dict or None), this period's IMU sample (gyro (3) rad/s and
    /// specific force (3) m/s², body frame as the frontend gives it; None: no sample), the
    /// chassis disabled, the period (s). Returns the mounting's rotation vector (3,) rad
    /// once, when accepted, else None.
    #[pyo3(signature = (remote, gyro_rad_s, accel_m_s2, chassis_idle, dt_s))]
    fn update(
        &mut self,
        remote: Option<&Bound<'_, PyDict>>,
        gyro_rad_s: Option<[f32; 3]>,
        accel_m_s2: Option<[f32; 3]>,
        chassis_idle: bool,
        dt_s: f32,
    ) -> PyResult<Option<[f32; 3]>> {
        let remote = remote_of(remote)?;
        let sample = gyro_rad_s.zip(accel_m_s2);
        Ok(self.inner.update(remote.as_ref(), sample, chassis_idle, dt_s).map(|m| m.rotvec_rad))
    }

    /// Where the routine is: idle, armed, settling, averaging, done, failed.
    #[getter]
    fn state(&self) -> &'static str {
        match self.inner.state() {
            LevelState::Idle => "idle",
            LevelState::Armed { .. } => "armed",
            LevelState::Settling { .. } => "settling",
            LevelState::Averaging { .. } => "averaging",
            LevelState::Done { .. } => "done",
            LevelState::Failed(_) => "failed",
        }
    }

    /// Why it failed (the core's error, as text), or None.
    #[getter]
    fn error(&self) -> Option<String> {
        match self.inner.state() {
            LevelState::Failed(e) => Some(format!("{e:?}")),
            _ => None,
        }
    }

    /// The accepted average: (samples, mean specific force (3) m/s², mean rate (3) rad/s,
    /// largest accelerometer std m/s²), or None before `done`.
    #[getter]
    fn average(&self) -> Option<(u32, [f32; 3], [f32; 3], f32)> {
        match self.inner.state() {
            LevelState::Done { average, .. } => {
                Some((average.n, average.accel_m_s2, average.gyro_rad_s, average.accel_std_m_s2()))
            }
            _ => None,
        }
    }
}

/// the gyro's body-z scale on a turntable (rust/core/src/gyro_scale.rs).
#[pyclass(name = "TurnCalibration", module = "wheelleg._native")]
pub struct PyTurnCalibration {
    inner: gyro_scale::TurnCalibration,
}

#[pymethods]
impl PyTurnCalibration {
    #[new]
    fn new() -> Self {
        PyTurnCalibration { inner: gyro_scale::TurnCalibration::new(TurnConfig::DEFAULT) }
    }

    /// One period: the remote (dict or None), this period's IMU sample (gyro (3) rad/s and
    /// specific force (3) m/s², body frame as the frontend's mounting makes it, before the
    /// scale correction; None: no sample), the chassis disabled, the period (s). Returns the
    /// body-z scale error once, when accepted, else None.
    #[pyo3(signature = (remote, gyro_rad_s, accel_m_s2, chassis_idle, dt_s))]
    fn update(
        &mut self,
        remote: Option<&Bound<'_, PyDict>>,
        gyro_rad_s: Option<[f32; 3]>,
        accel_m_s2: Option<[f32; 3]>,
        chassis_idle: bool,
        dt_s: f32,
    ) -> PyResult<Option<f32>> {
        let remote = remote_of(remote)?;
        let sample = gyro_rad_s.zip(accel_m_s2);
        Ok(self.inner.update(remote.as_ref(), sample, chassis_idle, dt_s).map(|s| s.z_error))
    }

    /// Where the routine is: idle, armed, bias, turning, done, failed.
    #[getter]
    fn state(&self) -> &'static str {
        match self.inner.state() {
            TurnState::Idle => "idle",
            TurnState::Armed { .. } => "armed",
            TurnState::Bias { .. } => "bias",
            TurnState::Turning { .. } => "turning",
            TurnState::Done(_) => "done",
            TurnState::Failed(_) => "failed",
        }
    }

    /// Why it failed (the core's error, as text), or None.
    #[getter]
    fn error(&self) -> Option<String> {
        match self.inner.state() {
            TurnState::Failed(e) => Some(format!("{e:?}")),
            _ => None,
        }
    }
}

/// The flash record (`config_store::encode`) of a calibration.
#[pyfunction]
#[pyo3(signature = (*, hip_zero_rad, hips_calibrated, imu_rotvec_rad, imu_calibrated, control_hz=500, gyro_scale_error=None))]
fn encode_config_record<'py>(
    py: Python<'py>,
    hip_zero_rad: [f32; 4],
    hips_calibrated: bool,
    imu_rotvec_rad: [f32; 3],
    imu_calibrated: bool,
    control_hz: u16,
    gyro_scale_error: Option<f32>,
) -> Bound<'py, PyBytes> {
    let stored = StoredConfig {
        hip_zero_rad,
        hips_calibrated,
        control_hz,
        imu_mounting: ImuMounting::from_rotvec(imu_rotvec_rad),
        imu_calibrated,
        gyro_scale: gyro_scale_error.map_or(GyroScale::NONE, GyroScale::new),
        gyro_calibrated: gyro_scale_error.is_some(),
    };
    PyBytes::new(py, &config_store::encode(&stored))
}

/// The config a record holds, as the firmware loads it at boot: a dict of hip_zero_rad,
/// hips_calibrated, imu_rotvec_rad, imu_calibrated, control_hz, gyro_scale_error (None: never
/// calibrated). ValueError naming the
/// reason for a record the firmware would reject.
pub(crate) fn load_record(record: &[u8]) -> PyResult<StoredConfig> {
    match config_store::load(record) {
        (c, StoreStatus::Loaded) => Ok(c),
        (_, StoreStatus::Empty) => Err(PyValueError::new_err("config record: erased (all 0xFF): never written")),
        (_, StoreStatus::Corrupt(e)) => Err(PyValueError::new_err(format!("config record rejected: {e:?}"))),
    }
}

/// The config in a record (`config_store::load`) as a dict.
#[pyfunction]
fn decode_config_record<'py>(py: Python<'py>, record: &[u8]) -> PyResult<Bound<'py, PyDict>> {
    let c = load_record(record)?;
    let d = PyDict::new(py);
    d.set_item("hip_zero_rad", c.hip_zero_rad)?;
    d.set_item("hips_calibrated", c.hips_calibrated)?;
    d.set_item("imu_rotvec_rad", c.imu_mounting.rotvec_rad)?;
    d.set_item("imu_calibrated", c.imu_calibrated)?;
    d.set_item("control_hz", c.control_hz)?;
    d.set_item("gyro_scale_error", c.gyro_calibrated.then_some(c.gyro_scale.z_error))?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyHipCalibration>()?;
    m.add_class::<PyLevelCalibration>()?;
    m.add_class::<PyTurnCalibration>()?;
    m.add_function(wrap_pyfunction!(encode_config_record, m)?)?;
    m.add_function(wrap_pyfunction!(decode_config_record, m)?)?;
    m.add("CONFIG_RECORD_LEN", config_store::RECORD_LEN)?;
    Ok(())
}
