//! `wheelleg._native.Plant`: the emulated robot and its loop (crate wheelleg-sil) for
//! `wheelleg.sim.Simulation`, around the MjModel / MjData the Python `mujoco` package
//! compiled (so edits of the model before the first step keep working).
//!
//! The controller is the core's (`wheelleg.Controller`: no Python per period) or any
//! Python object with `step(frame, command, dt)` / `reset()`, called per period from the
//! same loop. The random streams are numpy's, asked for a block at a time.

// One unsafe call: handing the MjModel / MjData addresses of the Python objects to the plant.
#![allow(unsafe_code)]
// Fixed-size arrays (the layouts' lengths) indexed within their own lengths.
#![allow(clippy::indexing_slicing)]

use std::path::PathBuf;

use numpy::{IntoPyArray, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use wheelleg_sil::actuator::{Envelope, MotorConstants, MotorModel};
use wheelleg_sil::battery::BatteryModel;
use wheelleg_sil::bus::{WheelDrive, FRAMES};
use wheelleg_sil::imu::{ImuBiases, ImuModel};
use wheelleg_sil::layout::{self, COMMAND_LEN, DEVICES, IMU_OFFSET, MOTORS, PLANT_COLS, READINGS, TRUTH_COLS};
use wheelleg_sil::mujoco::{library_in, Mujoco, Physics};
use wheelleg_sil::plant::{
    LogRows, PeriodController, Plant, PlantConfig, PlantModels, Randomness, Readings, ThermalStart,
};
use wheelleg_sil::timing::TimingModel;
use wheelleg_sil::SilError;

use crate::controller::PyController;

pub(crate) fn to_py(e: SilError) -> PyErr {
    match e {
        SilError::Value(m) => PyValueError::new_err(m),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

fn get<'py, T: FromPyObject<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    let v = d.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("plant config has no {key:?}")))?;
    v.extract().map_err(|e| PyValueError::new_err(format!("plant config {key:?} = {v}: {e}")))
}

/// An optional config key: absent or None gives `default`.
fn get_or<'py, T: FromPyObject<'py>>(d: &Bound<'py, PyDict>, key: &str, default: T) -> PyResult<T> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => {
            v.extract().map_err(|e| PyValueError::new_err(format!("plant config {key:?} = {v}: {e}")))
        }
        _ => Ok(default),
    }
}

/// The imperfection models (wheelleg.sim.plant_model.PlantModel.config); absent keys: ideal.
fn models_of(config: &Bound<'_, PyDict>) -> PyResult<PlantModels> {
    let rows: Vec<[f64; 6]> = get_or(config, "motor_models", vec![])?;
    if !rows.is_empty() && rows.len() != MOTORS {
        return Err(PyValueError::new_err(format!(
            "plant config 'motor_models' needs {MOTORS} rows, got {}",
            rows.len()
        )));
    }
    let motors = core::array::from_fn(|m| {
        rows.get(m).map_or_else(MotorModel::default, |r| MotorModel {
            current_tau_s: r[0],
            strength: r[1],
            reading_gain: r[2],
            reading_offset_nm: r[3],
            encoder_offset_rad: r[4],
            backlash_rad: r[5],
        })
    });
    let consts: Vec<[f64; 3]> = get_or(config, "motor_constants", vec![])?;
    if !consts.is_empty() && consts.len() != MOTORS {
        return Err(PyValueError::new_err(format!(
            "plant config 'motor_constants' needs {MOTORS} rows, got {}",
            consts.len()
        )));
    }
    let constants = core::array::from_fn(|m| {
        consts.get(m).map_or_else(MotorConstants::default, |c| MotorConstants {
            torque_constant_nm_per_a: c[0],
            resistance_ohm: c[1],
            rotor_inertia_kgm2: c[2],
        })
    });
    let battery: Option<[f64; 5]> = get_or(config, "battery", None)?;
    let battery = battery.map(|b| BatteryModel {
        cells: b[0],
        open_circuit_v: b[1],
        resistance_ohm: b[2],
        capacity_ah: b[3],
        rated_v: b[4],
    });
    let start = |t: [f64; 2]| ThermalStart { start_c: t[0], ambient_c: t[1] };
    let hip_thermal = get_or::<Option<[f64; 2]>>(config, "hip_thermal", None)?.map(start);
    let wheel_thermal = get_or::<Option<[f64; 2]>>(config, "wheel_thermal", None)?.map(start);
    let timing = TimingModel {
        control_jitter_s: get_or(config, "control_jitter_s", 0.0)?,
        imu_jitter_s: get_or(config, "imu_jitter_s", 0.0)?,
        can_timing: get_or(config, "can_timing", false)?,
        expected_stuffing: get_or(config, "can_expected_stuffing", false)?,
        hip_divider: get_or(config, "can_hip_divider", None)?,
    };
    let imu = ImuModel {
        misalignment_rad: get_or(config, "imu_misalignment_rad", [0.0; 3])?,
        gyro_scale_error: get_or(config, "gyro_scale_error", 0.0)?,
        accel_scale_error: get_or(config, "accel_scale_error", 0.0)?,
        bias_walk: get_or(config, "imu_bias_walk", false)?,
    };
    Ok(PlantModels {
        motors,
        constants,
        latency_s: get_or(config, "latency_s", None)?,
        imu,
        battery,
        hip_thermal,
        wheel_thermal,
        timing,
    })
}

fn biases_of(b: [f64; 8]) -> ImuBiases {
    ImuBiases { gyro_rad_s: [b[0], b[1], b[2]], accel_m_s2: [b[3], b[4], b[5]], tilt_rad: [b[6], b[7]] }
}

/// numpy's generators behind the plant's streams (`imu_noise_block()`, `loss_block()`).
/// Holds no GIL: it takes it for the call (once per block of thousands of periods), so
/// the loop around the core controller can run with the GIL released.
pub(crate) struct PyRandom {
    obj: Py<PyAny>,
    pub(crate) err: Option<PyErr>,
}

impl PyRandom {
    /// The streams of `random` (wheelleg.sim.plant.RandomStreams); also used by gym.rs.
    pub(crate) fn new(random: &Bound<'_, PyAny>) -> PyRandom {
        PyRandom { obj: random.clone().unbind(), err: None }
    }

    fn block(&mut self, method: &str) -> Result<Vec<f64>, SilError> {
        let got = Python::with_gil(|py| {
            self.obj.bind(py).call_method0(method).and_then(|b| {
                let a: PyReadonlyArray2<'_, f64> = b.extract()?;
                Ok(a.as_array().iter().copied().collect::<Vec<f64>>())
            })
        });
        got.map_err(|e| {
            let msg = format!("{method}(): {e}");
            self.err = Some(e);
            SilError::Random(msg)
        })
    }
}

impl Randomness for PyRandom {
    fn imu_noise_block(&mut self) -> Result<Vec<f64>, SilError> {
        self.block("imu_noise_block")
    }

    fn loss_block(&mut self) -> Result<Vec<f64>, SilError> {
        self.block("loss_block")
    }

    fn imu_walk_block(&mut self) -> Result<Vec<f64>, SilError> {
        self.block("imu_walk_block")
    }

    fn timing_block(&mut self) -> Result<Vec<f64>, SilError> {
        self.block("timing_block")
    }
}

/// A Python controller: `step(frame_type(**readings), command_type(**command), dt)`.
struct PyPeriodController<'py> {
    obj: Bound<'py, PyAny>,
    frame_type: Bound<'py, PyAny>,
    command_type: Bound<'py, PyAny>,
    /// the command fields the command type takes
    accepts: Vec<bool>,
    ntel: usize,
    command: Option<([f64; COMMAND_LEN], Bound<'py, PyAny>)>,
    err: Option<PyErr>,
}

impl<'py> PyPeriodController<'py> {
    fn command_obj(&mut self, c: &[f64; COMMAND_LEN]) -> PyResult<Bound<'py, PyAny>> {
        if let Some((values, obj)) = &self.command {
            #[allow(clippy::float_cmp)] // a cache key: the very same values
            let same = values == c;
            if same {
                return Ok(obj.clone());
            }
        }
        let py = self.obj.py();
        let kw = PyDict::new(py);
        for (i, name) in layout::COMMAND_FIELDS.iter().enumerate() {
            if self.accepts.get(i).copied().unwrap_or(false) {
                if layout::COMMAND_IS_BOOL[i] {
                    kw.set_item(name, c[i] != 0.0)?;
                } else {
                    kw.set_item(name, c[i])?;
                }
            }
        }
        let obj = self.command_type.call((), Some(&kw))?;
        self.command = Some((*c, obj.clone()));
        Ok(obj)
    }

    fn frame_obj(&self, r: &Readings) -> PyResult<Bound<'py, PyAny>> {
        let py = self.obj.py();
        let v = &r.values;
        let kw = PyDict::new(py);
        let names = ["angle_rad", "velocity_rad_s", "torque_nm"];
        for (q, name) in names.iter().enumerate() {
            kw.set_item(format!("hip_{name}"), v[q * MOTORS..q * MOTORS + layout::HIPS].to_vec())?;
            kw.set_item(format!("wheel_{name}"), v[q * MOTORS + layout::HIPS..(q + 1) * MOTORS].to_vec())?;
        }
        kw.set_item("imu_quat_wxyz", v[IMU_OFFSET..IMU_OFFSET + 4].to_vec())?;
        kw.set_item("imu_gyro_rad_s", v[IMU_OFFSET + 4..IMU_OFFSET + 7].to_vec())?;
        kw.set_item("imu_accel_m_s2", v[IMU_OFFSET + 7..IMU_OFFSET + 10].to_vec())?;
        kw.set_item("fresh", r.fresh.to_vec())?;
        self.frame_type.call((), Some(&kw))
    }

    fn call(
        &mut self,
        r: &Readings,
        c: &[f64; COMMAND_LEN],
        dt_s: f64,
        torques: &mut [f64; MOTORS],
        tel: &mut [f32],
    ) -> PyResult<()> {
        let frame = self.frame_obj(r)?;
        let command = self.command_obj(c)?;
        let out = self.obj.call_method1("step", (frame, command, dt_s))?;
        let (t, te): (Bound<'py, PyAny>, Bound<'py, PyAny>) = out.extract()?;
        let t: Vec<f64> = t.extract()?;
        let got: [f64; MOTORS] = t.as_slice().try_into().map_err(|_| {
            PyValueError::new_err(format!("the controller returned {} torques, need {MOTORS}", t.len()))
        })?;
        *torques = got;
        if self.ntel > 0 {
            let te: Vec<f32> = te.extract()?;
            if te.len() != self.ntel {
                return Err(PyValueError::new_err(format!(
                    "the controller returned {} telemetry values, its telemetry_names has {}",
                    te.len(),
                    self.ntel
                )));
            }
            tel.copy_from_slice(&te);
        }
        Ok(())
    }
}

impl PeriodController for PyPeriodController<'_> {
    fn telemetry_len(&self) -> usize {
        self.ntel
    }

    fn step(
        &mut self,
        r: &Readings,
        c: &[f64; COMMAND_LEN],
        dt_s: f64,
        torques: &mut [f64; MOTORS],
        tel: &mut [f32],
    ) -> Result<(), SilError> {
        self.call(r, c, dt_s, torques, tel).map_err(|e| {
            let msg = e.to_string();
            self.err = Some(e);
            SilError::Controller(msg)
        })
    }

    /// A Python controller that knows the body's acceleration says so through an optional
    /// `attitude_aid_m_s2()` (level heading frame, m/s²; `wheelleg.Controller` has it); one
    /// without the method, or whose method does not return three numbers, gives no aid.
    fn attitude_aid_m_s2(&self) -> [f32; 3] {
        if !self.obj.hasattr("attitude_aid_m_s2").unwrap_or(false) {
            return [0.0; 3];
        }
        self.obj.call_method0("attitude_aid_m_s2").and_then(|a| a.extract::<[f32; 3]>()).unwrap_or([0.0; 3])
    }
}

/// The emulated robot around one MjModel / MjData (see wheelleg.sim.Simulation).
#[pyclass(name = "Plant", module = "wheelleg._native")]
pub struct PyPlant {
    /// also stepped by gym.rs (a batch of plants, one period per call)
    pub(crate) inner: Plant,
    // keep the MuJoCo objects alive (Physics points into them)
    _model: PyObject,
    _data: PyObject,
}

#[pymethods]
impl PyPlant {
    /// `model`, `data`: mujoco.MjModel / MjData; `config`: the emulation (keys of
    /// wheelleg_sil::plant::PlantConfig: envelopes, torque_constant_nm_per_a,
    /// max_current_a, quantise, envelope, latency_periods, codec_bus, ahrs, noisy,
    /// remote, substeps; optional, absent = ideal: motor_models (6 rows of current_tau_s,
    /// strength, reading_gain, reading_offset_nm, encoder_offset_rad, backlash_rad),
    /// motor_constants (6 rows of torque_constant_nm_per_a, resistance_ohm,
    /// rotor_inertia_kgm2), latency_s, imu_misalignment_rad, gyro_scale_error,
    /// accel_scale_error, imu_bias_walk, voltage_scale, battery (cells, open_circuit_v,
    /// resistance_ohm, capacity_ah, rated_v), hip_thermal and wheel_thermal (start_c, ambient_c),
    /// control_jitter_s, imu_jitter_s, can_timing, can_expected_stuffing, can_hip_divider);
    /// `biases`: gyro (3), accel (3), tilt (2).
    #[new]
    fn new(
        model: &Bound<'_, PyAny>,
        data: &Bound<'_, PyAny>,
        config: &Bound<'_, PyDict>,
        biases: [f64; 8],
    ) -> PyResult<Self> {
        let py = model.py();
        let mujoco = py.import("mujoco")?;
        let file: PathBuf = mujoco.getattr("__file__")?.extract()?;
        let dir = file.parent().map(PathBuf::from).unwrap_or_default();
        let mj = Mujoco::load(&library_in(&dir).map_err(to_py)?).map_err(to_py)?;
        let m: usize = model.getattr("_address")?.extract()?;
        let d: usize = data.getattr("_address")?.extract()?;
        // SAFETY: the addresses are those of the live MjModel / MjData objects, kept alive
        // by this object (`_model`, `_data`); mujoco never moves their structs.
        let physics = unsafe { Physics::new(mj, m, d) }.map_err(to_py)?;
        let env: Vec<[f64; 3]> = get(config, "envelopes")?;
        let envelopes: [Envelope; MOTORS] = core::array::from_fn(|i| {
            let e = env.get(i).copied().unwrap_or([0.0; 3]);
            Envelope { peak_torque_nm: e[0], speed_droop_nm_per_rad_s: e[1], no_load_speed_rad_s: e[2] }
        });
        if env.len() != MOTORS {
            return Err(PyValueError::new_err(format!(
                "plant config 'envelopes' needs {MOTORS} rows, got {}",
                env.len()
            )));
        }
        let voltage_scale: f64 = get_or(config, "voltage_scale", 1.0)?;
        #[allow(clippy::float_cmp)] // exactly rated: the parameter file's envelopes, bit for bit
        let envelopes = if voltage_scale == 1.0 { envelopes } else { envelopes.map(|e| e.at_voltage(voltage_scale)) };
        let cfg = PlantConfig {
            envelopes,
            wheel: WheelDrive {
                torque_constant_nm_per_a: get(config, "torque_constant_nm_per_a")?,
                max_current_a: get(config, "max_current_a")?,
            },
            quantise: get(config, "quantise")?,
            envelope: get(config, "envelope")?,
            latency_periods: get(config, "latency_periods")?,
            codec_bus: get(config, "codec_bus")?,
            ahrs: get(config, "ahrs")?,
            noisy: get(config, "noisy")?,
            remote: get(config, "remote")?,
            substeps: get(config, "substeps")?,
            models: models_of(config)?,
        };
        let inner = Plant::new(physics, cfg, biases_of(biases)).map_err(to_py)?;
        Ok(PyPlant { inner, _model: model.clone().unbind(), _data: data.clone().unbind() })
    }

    /// Back to power-up at the physics state in force (mjData already reset to a keyframe).
    fn reset(&mut self, biases: [f64; 8], command: [f64; COMMAND_LEN]) {
        self.inner.reset(biases_of(biases), command);
    }

    /// Sets command field `field` (index in COMMAND_FIELDS) now, or ramps it over `ramp_periods`.
    fn set_command_field(&mut self, field: usize, value: f64, ramp_periods: i64) -> PyResult<()> {
        self.inner.set_command_field(field, value, ramp_periods).map_err(to_py)
    }

    /// A world-frame force (N) on body `body` for `steps` physics steps.
    fn add_force(&mut self, body: usize, force_n: [f64; 3], steps: i64) -> PyResult<()> {
        self.inner.add_force(body, force_n, steps).map_err(to_py)
    }

    /// A friction band x0_m ≤ x ≤ x1_m for the wheels.
    fn add_friction_patch(&mut self, x0_m: f64, x1_m: f64, friction: f64) -> PyResult<()> {
        self.inner.add_friction_patch(x0_m, x1_m, friction).map_err(to_py)
    }

    /// Powers motor `motor` up or down.
    fn set_powered(&mut self, motor: usize, powered: bool) {
        self.inner.set_powered(motor, powered);
    }

    /// Stops or resumes device `device`'s feedback (6 motors, then the IMU).
    fn set_offline(&mut self, device: usize, offline: bool) {
        self.inner.set_offline(device, offline);
    }

    /// The firmware's IMU mounting correction (rotation vector, rad: the level calibration
    /// of its config record), in force from the next `reset`.
    fn set_imu_correction(&mut self, rotvec_rad: [f32; 3]) {
        self.inner.set_imu_correction(wheelleg_core::imu_mounting::ImuMounting::from_rotvec(rotvec_rad));
    }

    /// the firmware's gyro scale correction (the body-z scale error of the
    /// turntable calibration in its config record), in force from the next `reset`.
    fn set_gyro_scale(&mut self, z_error: f32) {
        self.inner.set_gyro_scale(wheelleg_core::gyro_scale::GyroScale::new(z_error));
    }

    /// The IMU repeats its last reading but reports it as fresh.
    fn set_imu_stuck(&mut self, stuck: bool) {
        self.inner.set_imu_stuck(stuck);
    }

    /// Frame loss with `probability` on "can1" (wheels), "can2" (hips) or "both".
    fn set_can_loss(&mut self, probability: f64, bus: &str) -> PyResult<()> {
        let b = match bus {
            "can1" => Some(1),
            "can2" => Some(2),
            "both" => None,
            _ => return Err(PyValueError::new_err(format!("bus must be can1, can2 or both, got {bus:?}"))),
        };
        self.inner.set_can_loss(probability, b).map_err(to_py)
    }

    /// What the remote sends from now (a dict of encode_dbus's fields).
    fn set_remote(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let s = crate::protocol::state_from_dicts([Some(state), None])?;
        self.inner.set_remote_state(s).map_err(to_py)
    }

    /// The firmware's remote mapper for `robot` (a robot folder, as `Controller(robot=...)`):
    /// its leg range and standing leg (issue 20); the compiled-in robot's until called.
    fn set_remote_robot(&mut self, py: Python<'_>, robot: &Bound<'_, PyAny>) -> PyResult<()> {
        let cfg = crate::protocol::mapper_config(py, Some(robot))?;
        self.inner.remote_mut().map_err(to_py)?.set_mapper_config(cfg);
        Ok(())
    }

    /// The remote's receiver sends frames (True) or not.
    fn set_remote_online(&mut self, online: bool) -> PyResult<()> {
        self.inner.remote_mut().map_err(to_py)?.online = online;
        Ok(())
    }

    /// Runs `n` periods around `controller` (wheelleg.Controller, or a Python object with
    /// step/reset called with `frame_type` / `command_type` objects); `random` serves the
    /// noise and loss blocks; returns the log's arrays by group.
    #[pyo3(signature = (n, controller, random, frame_type, command_type, accepts, ntel))]
    #[allow(clippy::too_many_arguments)]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        n: usize,
        controller: &Bound<'py, PyAny>,
        random: &Bound<'py, PyAny>,
        frame_type: &Bound<'py, PyAny>,
        command_type: &Bound<'py, PyAny>,
        accepts: Vec<bool>,
        ntel: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut rnd = PyRandom { obj: random.clone().unbind(), err: None };
        let log = if let Ok(mut core) = controller.downcast::<PyController>().map(|c| c.borrow_mut()) {
            // no Python per period: other Python threads (a viewer, a UI) run meanwhile
            let (plant, ctrl, r) = (&mut self.inner, &mut core.inner, &mut rnd);
            let got = py.allow_threads(move || plant.run(n, ctrl, r));
            if let Ok(l) = &got {
                if let Some(last) = l.telemetry.chunks(core.telemetry.len()).last() {
                    if last.len() == core.telemetry.len() {
                        core.telemetry.copy_from_slice(last);
                    }
                }
            }
            got.map_err(|e| rnd.err.take().unwrap_or_else(|| to_py(e)))?
        } else {
            let mut c = PyPeriodController {
                obj: controller.clone(),
                frame_type: frame_type.clone(),
                command_type: command_type.clone(),
                accepts,
                ntel,
                command: None,
                err: None,
            };
            let got = self.inner.run(n, &mut c, &mut rnd);
            got.map_err(|e| c.err.take().or_else(|| rnd.err.take()).unwrap_or_else(|| to_py(e)))?
        };
        log_dict(py, log)
    }

    /// Control periods since reset.
    #[getter]
    fn period(&self) -> i64 {
        self.inner.period()
    }

    /// Physics steps since reset.
    #[getter]
    fn physics_step(&self) -> i64 {
        self.inner.physics_step()
    }

    /// The command in force (COMMAND_FIELDS order).
    #[getter]
    fn command(&self) -> Vec<f64> {
        self.inner.command().to_vec()
    }

    /// Frames lost since reset: feedback (6 motors), commands (4 hips, 1 C620 frame).
    #[getter]
    fn frames_lost(&self) -> Vec<u64> {
        self.inner.frames_lost.to_vec()
    }

    /// Frames the loaded bus dropped since reset (bus timing; CAN_FRAMES order).
    #[getter]
    fn frames_dropped(&self) -> Vec<u64> {
        self.inner.frames_dropped().to_vec()
    }

    /// Each hip is commanded every this many periods (bus timing: the firmware's schedule
    /// unless the plant model's can_hip_divider sets it).
    #[getter]
    fn hip_divider(&self) -> u32 {
        self.inner.hip_divider()
    }

    /// Measured load of CAN1 and CAN2 since reset, 0..1 (0 without bus timing).
    #[getter]
    fn bus_load(&self) -> [f64; 2] {
        self.inner.bus_load()
    }

    /// MuJoCo flagged a bad qacc since the last reset.
    #[getter]
    fn diverged(&self) -> bool {
        self.inner.diverged()
    }

    /// The control period, s.
    #[getter]
    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    /// Each motor's envelope in force: peak torque N·m, droop N·m per rad/s, no-load speed rad/s.
    #[getter]
    fn envelopes(&self) -> Vec<[f64; 3]> {
        self.inner
            .envelopes()
            .iter()
            .map(|e| [e.peak_torque_nm, e.speed_droop_nm_per_rad_s, e.no_load_speed_rad_s])
            .collect()
    }
}

fn log_dict(py: Python<'_>, l: LogRows) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let n = l.n;
    let ntel = l.telemetry.len().checked_div(n).unwrap_or(0);
    d.set_item("time_s", l.time_s.into_pyarray(py))?;
    d.set_item("truth", l.truth.into_pyarray(py).reshape([n, TRUTH_COLS])?)?;
    d.set_item("sensor", l.sensor.into_pyarray(py).reshape([n, READINGS])?)?;
    d.set_item("sensor_fresh", l.fresh.into_pyarray(py).reshape([n, DEVICES])?)?;
    d.set_item("telemetry", l.telemetry.into_pyarray(py).reshape([n, ntel])?)?;
    d.set_item("command", l.command.into_pyarray(py).reshape([n, COMMAND_LEN])?)?;
    d.set_item("torque_cmd_nm", l.torque_cmd_nm.into_pyarray(py).reshape([n, MOTORS])?)?;
    d.set_item("torque_applied_nm", l.torque_applied_nm.into_pyarray(py).reshape([n, MOTORS])?)?;
    d.set_item("remote_link", l.remote_link.into_pyarray(py))?;
    d.set_item("plant", l.plant.into_pyarray(py).reshape([n, PLANT_COLS])?)?;
    Ok(d)
}

fn columns<'py>(py: Python<'py>, cols: &[(&str, usize)]) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, cols.iter().map(|&(n, w)| (n, w)))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<PyPlant>()?;
    m.add("MOTOR_JOINTS", PyTuple::new(py, layout::MOTOR_JOINTS)?)?;
    m.add("MOTOR_SIGN", PyTuple::new(py, layout::MOTOR_SIGN)?)?;
    m.add("MOTOR_ZERO_RAD", PyTuple::new(py, layout::MOTOR_ZERO_RAD)?)?;
    m.add("SENSOR_COLUMNS", columns(py, &layout::SENSOR_COLUMNS)?)?;
    m.add("TRUTH_COLUMNS", columns(py, &layout::TRUTH_COLUMNS)?)?;
    m.add("PLANT_COLUMNS", columns(py, &layout::PLANT_COLUMNS)?)?;
    m.add("TIMING_COLS", wheelleg_sil::timing::TIMING_COLS)?;
    m.add("COMMAND_FIELDS", PyTuple::new(py, layout::COMMAND_FIELDS)?)?;
    m.add("CAN_FRAMES", FRAMES)?;
    m.add("IMU_NOISE_COLS", wheelleg_sil::imu::NOISE_COLS)?;
    m.add("IMU_WALK_COLS", wheelleg_sil::imu::WALK_COLS)?;
    m.add("MUJOCO_VERSION_HEADER", wheelleg_sil::mujoco_sys::mjVERSION_HEADER)?;
    m.add("DBUS_PERIOD_S", wheelleg_sil::remote::DBUS_PERIOD_S)?;
    m.add("REMOTE_TIMEOUT_S", wheelleg_sil::remote::REMOTE_TIMEOUT_S)?;
    Ok(())
}
