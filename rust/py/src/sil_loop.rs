//! The SIL closed loop, a whole run per call: MuJoCo's own step functions (from the
//! library the `mujoco` Python package has loaded), the ideal-bus plant of
//! `wheelleg.sim.plant` and the core controller.
//!
//! Why: the Python loop costs ~3.6× the physics it drives (a dozen numpy calls per
//! 2 ms period). `Simulation.run` takes this path whenever nothing needs Python per
//! period (the Rust controller, `bus="ideal"`, no faults, no remote); the Python
//! loop stays the reference, and tests/unit/test_native_loop.py holds the two to the
//! same log, value for value.
//!
//! What this module knows of MuJoCo's memory: the `mjModel*` / `mjData*` addresses
//! (`_address` of the Python objects), numpy views of mjData's arrays handed over by
//! Python (their pointers are fixed for the life of the mjData), and two offsets in
//! `mjData` (`ncon` and the `contact` pointer) that wheelleg.sim.native_loop finds
//! and checks at run time, so no struct layout is compiled in.

// FFI into libmujoco and raw reads/writes of mjData's arrays; every index used is
// checked against its array's length when the loop is built.
#![allow(unsafe_code)]
// Host-only code whose lengths are all checked on entry (`check_layout`, the shapes in
// `run`); an index past them would be a bug here, raised to Python as PanicException.
#![allow(clippy::indexing_slicing)]

use std::ffi::{c_int, c_void};

use libloading::Library;
use numpy::{PyArrayDyn, PyArrayMethods, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use wheelleg_core::controller::{Command, ImuReading, MotorFeedback, SensorFrame, Telemetry, MOTORS};

use crate::ahrs::PyAhrs;
use crate::controller::PyController;

/// Values per period in the `Readings.flat` layout of wheelleg.sim.plant: motor
/// angle, velocity, torque (6 each), IMU quaternion (4), gyro (3), accelerometer (3).
const READINGS: usize = 3 * MOTORS + 10;
/// IMU noise columns per period: gyro (3), accelerometer (3), attitude rotation vector (3).
const NOISE_COLS: usize = 9;
/// Truth columns written before mj_step2 (see `_TRUTH_LAYOUT` in wheelleg.sim.simulation).
const KINEMATIC_COLS: usize = 26;
/// Truth columns in all: the kinematic ones, two wheel normal forces, body contact
/// with ground-like surfaces, body contact with anything.
const TRUTH_COLS: usize = KINEMATIC_COLS + 4;
/// Command fields, in `COMMAND_FIELDS` order of wheelleg.sim.simulation.
const COMMAND_LEN: usize = 8;
/// |contact normal z| above which a body contact is ground-like (as the Python truth).
const GROUND_NORMAL_Z: f64 = 0.5;

// "C-unwind": with the Python bindings loaded, a MuJoCo fatal error (mju_error, e.g. its
// arena exhausted) throws a C++ exception; unwinding through these frames is then
// defined behaviour (it still ends the process: nothing between here and Python
// catches it, where the Python loop would raise mujoco.FatalError).
type Step = unsafe extern "C-unwind" fn(*const c_void, *mut c_void);
type ObjectVelocity = unsafe extern "C-unwind" fn(*const c_void, *const c_void, c_int, c_int, *mut f64, c_int);
type ContactForce = unsafe extern "C-unwind" fn(*const c_void, *const c_void, c_int, *mut f64);

/// The MuJoCo functions the loop calls, from the already-loaded libmujoco.
struct MjApi {
    step: Step,
    step1: Step,
    step2: Step,
    object_velocity: ObjectVelocity,
    contact_force: ContactForce,
    // keeps the symbols valid
    _lib: Library,
}

impl MjApi {
    fn load(path: &str) -> PyResult<MjApi> {
        let err = |e: libloading::Error| PyValueError::new_err(format!("cannot use MuJoCo library {path:?}: {e}"));
        // SAFETY: the library is the one the mujoco package already loaded (same file,
        // so dlopen returns the same instance and runs no new initialisers); the
        // signatures are those of mujoco.h, stable across MuJoCo 3 and 4.
        unsafe {
            let lib = Library::new(path).map_err(err)?;
            let step = *lib.get::<Step>(b"mj_step\0").map_err(err)?;
            let step1 = *lib.get::<Step>(b"mj_step1\0").map_err(err)?;
            let step2 = *lib.get::<Step>(b"mj_step2\0").map_err(err)?;
            let object_velocity = *lib.get::<ObjectVelocity>(b"mj_objectVelocity\0").map_err(err)?;
            let contact_force = *lib.get::<ContactForce>(b"mj_contactForce\0").map_err(err)?;
            Ok(MjApi { step, step1, step2, object_velocity, contact_force, _lib: lib })
        }
    }
}

/// A float64 array of MuJoCo's (a numpy view handed over by Python), by raw pointer.
struct View {
    ptr: *mut f64,
    len: usize,
    // keeps the numpy view, and through it the MjData/MjModel, alive
    _owner: Py<PyArrayDyn<f64>>,
}

impl View {
    fn new(arrays: &Bound<'_, PyDict>, name: &str) -> PyResult<View> {
        let obj = arrays.get_item(name)?.ok_or_else(|| PyValueError::new_err(format!("arrays has no {name:?}")))?;
        let arr = obj
            .downcast::<PyArrayDyn<f64>>()
            .map_err(|_| PyValueError::new_err(format!("arrays[{name:?}] must be a float64 numpy array")))?;
        if !arr.is_c_contiguous() {
            return Err(PyValueError::new_err(format!(
                "arrays[{name:?}] must be C-contiguous (a view of MuJoCo's buffer)"
            )));
        }
        Ok(View { ptr: arr.data(), len: arr.len(), _owner: arr.clone().unbind() })
    }

    /// Element i; NaN past the end (never reached: indices are checked at build time).
    #[inline]
    fn get(&self, i: usize) -> f64 {
        if i < self.len {
            // SAFETY: in bounds of the array the view covers, which lives as long as self.
            unsafe { self.ptr.add(i).read() }
        } else {
            f64::NAN
        }
    }

    #[inline]
    fn set(&self, i: usize, v: f64) {
        if i < self.len {
            // SAFETY: as in `get`; MuJoCo does not run while the loop writes.
            unsafe { self.ptr.add(i).write(v) }
        }
    }

    fn check(&self, name: &str, index: usize, width: usize) -> PyResult<usize> {
        if index + width > self.len {
            return Err(PyValueError::new_err(format!(
                "index {index} (+{width}) is past the end of {name} (length {})",
                self.len
            )));
        }
        Ok(index)
    }
}

/// Quantiser of one value: lo + clamp(floor((x − lo)/step + offset), raw_min, raw_max)·step,
/// in the order of operations of plant._Codec (so the results agree to the bit).
#[derive(Clone, Copy)]
struct Codec {
    lo: f64,
    step: f64,
    inv_step: f64,
    offset: f64,
    raw_min: f64,
    raw_max: f64,
}

impl Codec {
    #[inline]
    fn apply(&self, x: f64) -> f64 {
        let r = ((x - self.lo) * self.inv_step + self.offset).floor();
        let r = r.max(self.raw_min).min(self.raw_max);
        r * self.step + self.lo
    }
}

fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [aw, ax, ay, az] = a;
    let [bw, bx, by, bz] = b;
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// Unit quaternion of a rotation vector, rad (plant._small_rotation).
fn small_rotation(rx: f64, ry: f64, rz: f64) -> [f64; 4] {
    let angle = (rx * rx + ry * ry + rz * rz).sqrt();
    if angle < 1e-12 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let s = (0.5 * angle).sin() / angle;
    [(0.5 * angle).cos(), rx * s, ry * s, rz * s]
}

fn get<'py, T: FromPyObject<'py>>(layout: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    layout
        .get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("layout has no {key:?}")))?
        .extract()
        .map_err(|e| PyValueError::new_err(format!("layout[{key:?}]: {e}")))
}

fn fixed<const N: usize, T: Copy + Default>(key: &str, v: Vec<T>) -> PyResult<[T; N]> {
    let len = v.len();
    <[T; N]>::try_from(v).map_err(|_| PyValueError::new_err(format!("layout[{key:?}] needs {N} values, got {len}")))
}

fn codecs(layout: &Bound<'_, PyDict>, key: &str) -> PyResult<Vec<Codec>> {
    let rows: Vec<[f64; 5]> = get(layout, key)?;
    Ok(rows
        .into_iter()
        .map(|[lo, step, offset, raw_min, raw_max]| Codec { lo, step, inv_step: 1.0 / step, offset, raw_min, raw_max })
        .collect())
}

/// What the plant and the truth logger need of the model, resolved once.
struct Layout {
    qadr: [usize; MOTORS],
    dadr: [usize; MOTORS],
    act: [usize; MOTORS],
    sign: [f64; MOTORS],
    zero_rad: [f64; MOTORS],
    peak_nm: [f64; MOTORS],
    droop_nm_per_rad_s: [f64; MOTORS],
    no_load_rad_s: [f64; MOTORS],
    /// rows angle, speed, torque × 6 motors
    feedback: [[Codec; MOTORS]; 3],
    command: [Codec; MOTORS],
    quantise: bool,
    envelope: bool,
    quat_adr: usize,
    gyro_adr: usize,
    acc_adr: usize,
    root_q: usize,
    root_v: usize,
    wheel_body: [usize; 2],
    wheel_geom: [usize; 2],
    wheel_friction: [f64; 2],
    gap_b: [usize; 2],
    gap_d: [usize; 2],
    wheel_radius_m: f64,
    /// per geom: wheel side (0, 1) or -1
    geom_wheel_side: Vec<i32>,
    /// per geom: part of the robot
    geom_robot: Vec<bool>,
    obj_body: c_int,
    substeps: usize,
    period_s: f64,
    /// byte offsets in mjData of `int ncon` and of `mjContact* contact`
    ncon_offset: usize,
    contact_ptr_offset: usize,
    /// sizeof(mjContact) and the byte offsets of `geom[2]` and `frame[9]` in it
    contact_size: usize,
    contact_geom_offset: usize,
    contact_frame_offset: usize,
}

/// The arrays of MuJoCo the loop reads and writes.
struct Arrays {
    qpos: View,
    qvel: View,
    ctrl: View,
    sensordata: View,
    xpos: View,
    xmat: View,
    site_xpos: View,
    geom_xpos: View,
    xfrc_applied: View,
    geom_friction: View,
}

/// The plant's state carried from period to period (owned by Python between runs).
struct PlantState<'a> {
    joint_command_nm: &'a mut [f64],
    joint_applied_nm: &'a mut [f64],
    /// latency line, oldest first, (L, 6) row-major
    delay: &'a mut [f64],
    readings: &'a mut [f64],
    ahrs_elapsed_s: f64,
    gyro_bias_rad_s: [f64; 3],
    accel_bias_m_s2: [f64; 3],
    quat_bias: [f64; 4],
}

/// One run of the closed loop (`run`), as Simulation.run would do it period by period.
#[pyclass(name = "SilLoop", module = "wheelleg._native", unsendable)]
pub struct PySilLoop {
    mj: MjApi,
    model: *const c_void,
    data: *mut c_void,
    layout: Layout,
    arrays: Arrays,
}

type Ramp = (usize, f64, f64, i64, i64);
type Force = (usize, [f64; 3], i64);

#[pymethods]
impl PySilLoop {
    /// library: path of the libmujoco the `mujoco` package loaded; model_address /
    /// data_address: `MjModel._address`, `MjData._address`; arrays: numpy views of
    /// qpos, qvel, ctrl, sensordata, xpos, xmat, site_xpos, geom_xpos, xfrc_applied
    /// (flattened) and the model's geom_friction; layout: ids, motor parameters and
    /// mjData offsets, as built by wheelleg.sim.native_loop.
    #[new]
    fn new(
        library: &str,
        model_address: usize,
        data_address: usize,
        arrays: &Bound<'_, PyDict>,
        layout: &Bound<'_, PyDict>,
    ) -> PyResult<Self> {
        if model_address == 0 || data_address == 0 {
            return Err(PyValueError::new_err("model_address and data_address must be MuJoCo object addresses, got 0"));
        }
        let mj = MjApi::load(library)?;
        let arrays = Arrays {
            qpos: View::new(arrays, "qpos")?,
            qvel: View::new(arrays, "qvel")?,
            ctrl: View::new(arrays, "ctrl")?,
            sensordata: View::new(arrays, "sensordata")?,
            xpos: View::new(arrays, "xpos")?,
            xmat: View::new(arrays, "xmat")?,
            site_xpos: View::new(arrays, "site_xpos")?,
            geom_xpos: View::new(arrays, "geom_xpos")?,
            xfrc_applied: View::new(arrays, "xfrc_applied")?,
            geom_friction: View::new(arrays, "geom_friction")?,
        };
        let fb = codecs(layout, "feedback_codec")?;
        let cmd = codecs(layout, "command_codec")?;
        if fb.len() != 3 * MOTORS || cmd.len() != MOTORS {
            return Err(PyValueError::new_err(format!(
                "feedback_codec needs {} rows and command_codec {MOTORS}, got {} and {}",
                3 * MOTORS,
                fb.len(),
                cmd.len()
            )));
        }
        let row = |r: usize| -> [Codec; MOTORS] {
            core::array::from_fn(|m| fb.get(r * MOTORS + m).copied().unwrap_or(fb[0]))
        };
        let l = Layout {
            qadr: fixed("qadr", get(layout, "qadr")?)?,
            dadr: fixed("dadr", get(layout, "dadr")?)?,
            act: fixed("act", get(layout, "act")?)?,
            sign: fixed("sign", get(layout, "sign")?)?,
            zero_rad: fixed("zero_rad", get(layout, "zero_rad")?)?,
            peak_nm: fixed("peak_nm", get(layout, "peak_nm")?)?,
            droop_nm_per_rad_s: fixed("droop_nm_per_rad_s", get(layout, "droop_nm_per_rad_s")?)?,
            no_load_rad_s: fixed("no_load_rad_s", get(layout, "no_load_rad_s")?)?,
            feedback: [row(0), row(1), row(2)],
            command: core::array::from_fn(|m| cmd.get(m).copied().unwrap_or(cmd[0])),
            quantise: get(layout, "quantise")?,
            envelope: get(layout, "envelope")?,
            quat_adr: get(layout, "quat_adr")?,
            gyro_adr: get(layout, "gyro_adr")?,
            acc_adr: get(layout, "acc_adr")?,
            root_q: get(layout, "root_q")?,
            root_v: get(layout, "root_v")?,
            wheel_body: fixed("wheel_body", get(layout, "wheel_body")?)?,
            wheel_geom: fixed("wheel_geom", get(layout, "wheel_geom")?)?,
            wheel_friction: fixed("wheel_friction", get(layout, "wheel_friction")?)?,
            gap_b: fixed("gap_b", get(layout, "gap_b")?)?,
            gap_d: fixed("gap_d", get(layout, "gap_d")?)?,
            wheel_radius_m: get(layout, "wheel_radius_m")?,
            geom_wheel_side: get(layout, "geom_wheel_side")?,
            geom_robot: get(layout, "geom_robot")?,
            obj_body: get(layout, "obj_body")?,
            substeps: get(layout, "substeps")?,
            period_s: get(layout, "period_s")?,
            ncon_offset: get(layout, "ncon_offset")?,
            contact_ptr_offset: get(layout, "contact_ptr_offset")?,
            contact_size: get(layout, "contact_size")?,
            contact_geom_offset: get(layout, "contact_geom_offset")?,
            contact_frame_offset: get(layout, "contact_frame_offset")?,
        };
        check_layout(&l, &arrays)?;
        Ok(PySilLoop {
            mj,
            model: model_address as *const c_void,
            data: data_address as *mut c_void,
            layout: l,
            arrays,
        })
    }

    /// Runs `n` control periods from period `period0` / physics step `step0`.
    ///
    /// In/out state (updated in place): cmd (8,) command values; joint_command_nm,
    /// joint_applied_nm (6,); delay (L, 6) latency line, oldest first; readings (28,)
    /// the last sensor frame. noise: (n, 9) IMU noise rows already scaled, or None.
    /// Outputs (rows 0..n written): time (n,), truth (n, 30), sensor (n, 28),
    /// telemetry (n, Telemetry::LEN) float32, cmd_log (n, 8), torque_cmd (n, 6),
    /// torque_applied (n, 6, joint frame). Returns (ramps left, forces left,
    /// ahrs_elapsed_s).
    #[pyo3(signature = (controller, ahrs, n, period0, step0, cmd, ramps, forces, patches, noise, biases, ahrs_elapsed_s,
                        joint_command_nm, joint_applied_nm, delay, readings,
                        time, truth, sensor, telemetry, cmd_log, torque_cmd, torque_applied))]
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        controller: &mut PyController,
        mut ahrs: Option<PyRefMut<'_, PyAhrs>>,
        n: usize,
        period0: i64,
        step0: i64,
        mut cmd: PyReadwriteArray1<'_, f64>,
        ramps: Vec<Ramp>,
        forces: Vec<Force>,
        patches: Vec<(f64, f64, f64)>,
        noise: Option<PyReadwriteArray2<'_, f64>>,
        biases: [f64; 10],
        ahrs_elapsed_s: f64,
        mut joint_command_nm: PyReadwriteArray1<'_, f64>,
        mut joint_applied_nm: PyReadwriteArray1<'_, f64>,
        mut delay: PyReadwriteArray2<'_, f64>,
        mut readings: PyReadwriteArray1<'_, f64>,
        mut time: PyReadwriteArray1<'_, f64>,
        mut truth: PyReadwriteArray2<'_, f64>,
        mut sensor: PyReadwriteArray2<'_, f64>,
        mut telemetry: PyReadwriteArray2<'_, f32>,
        mut cmd_log: PyReadwriteArray2<'_, f64>,
        mut torque_cmd: PyReadwriteArray2<'_, f64>,
        mut torque_applied: PyReadwriteArray2<'_, f64>,
    ) -> PyResult<(Vec<Ramp>, Vec<Force>, f64)> {
        let shape_err = |what: &str, want: String, got: &[usize]| {
            PyValueError::new_err(format!("{what} must have shape {want}, got {got:?}"))
        };
        for (name, shape, cols) in [
            ("truth", truth.shape().to_vec(), TRUTH_COLS),
            ("sensor", sensor.shape().to_vec(), READINGS),
            ("cmd_log", cmd_log.shape().to_vec(), COMMAND_LEN),
            ("torque_cmd", torque_cmd.shape().to_vec(), MOTORS),
            ("torque_applied", torque_applied.shape().to_vec(), MOTORS),
        ] {
            if shape.first().copied().unwrap_or(0) < n || shape.get(1) != Some(&cols) {
                return Err(shape_err(name, format!("(≥{n}, {cols})"), &shape));
            }
        }
        let ts = telemetry.shape().to_vec();
        if ts.first().copied().unwrap_or(0) < n || ts.get(1) != Some(&Telemetry::LEN) {
            return Err(shape_err("telemetry", format!("(≥{n}, {})", Telemetry::LEN), &ts));
        }
        if time.len() < n {
            return Err(shape_err("time", format!("(≥{n},)"), &[time.len()]));
        }
        if cmd.len() != COMMAND_LEN || joint_command_nm.len() != MOTORS || joint_applied_nm.len() != MOTORS {
            return Err(PyValueError::new_err("cmd must have 8 values, joint_command_nm and joint_applied_nm 6"));
        }
        if readings.len() != READINGS || delay.shape().get(1).is_some_and(|&c| c != MOTORS) {
            return Err(PyValueError::new_err(format!(
                "readings must have {READINGS} values and delay 6 columns, got {} and {:?}",
                readings.len(),
                delay.shape()
            )));
        }
        let noise_rows = match &noise {
            Some(a) => {
                let s = a.shape();
                if s.first().copied().unwrap_or(0) < n || s.get(1) != Some(&NOISE_COLS) {
                    return Err(shape_err("noise", format!("(≥{n}, {NOISE_COLS})"), s));
                }
                Some(a.as_slice()?)
            }
            None => None,
        };
        for (x0, x1, mu) in &patches {
            if !(x1 > x0 && *mu > 0.0) {
                return Err(PyValueError::new_err(format!("bad friction patch [{x0}, {x1}] mu={mu}")));
            }
        }
        for (bid, _, _) in &forces {
            self.arrays.xfrc_applied.check("xfrc_applied", 6 * bid, 6)?;
        }
        let [gb0, gb1, gb2, ab0, ab1, ab2, qw, qx, qy, qz] = biases;
        let mut st = PlantState {
            joint_command_nm: joint_command_nm.as_slice_mut()?,
            joint_applied_nm: joint_applied_nm.as_slice_mut()?,
            delay: delay.as_slice_mut()?,
            readings: readings.as_slice_mut()?,
            ahrs_elapsed_s,
            gyro_bias_rad_s: [gb0, gb1, gb2],
            accel_bias_m_s2: [ab0, ab1, ab2],
            quat_bias: [qw, qx, qy, qz],
        };
        let cmd = cmd.as_slice_mut()?;
        let (time, truth, sensor) = (time.as_slice_mut()?, truth.as_slice_mut()?, sensor.as_slice_mut()?);
        let (telemetry, cmd_log) = (telemetry.as_slice_mut()?, cmd_log.as_slice_mut()?);
        let (torque_cmd, torque_applied) = (torque_cmd.as_slice_mut()?, torque_applied.as_slice_mut()?);
        let mut ramps = ramps;
        let mut forces = forces;
        let mut command = command_of(cmd);
        let dt_s = self.layout.period_s;
        let mut step = step0;
        let mut tel = [0.0f32; Telemetry::LEN];
        for k in 0..n {
            let period = period0 + k as i64;
            // SAFETY: model/data are the live MjModel/MjData whose arrays `self.arrays` views.
            unsafe { (self.mj.step1)(self.model, self.data) };
            if !patches.is_empty() {
                self.update_patches(&patches);
            }
            if !ramps.is_empty() {
                ramps = advance_ramps(ramps, cmd, period);
                command = command_of(cmd);
            }
            let noise_row = noise_rows.and_then(|r| r.get(k * NOISE_COLS..(k + 1) * NOISE_COLS));
            self.read(&mut st, noise_row, ahrs.as_deref_mut());
            time[k] = period as f64 * dt_s;
            let row = &mut truth[k * TRUTH_COLS..(k + 1) * TRUTH_COLS];
            self.truth_kinematics(row);
            sensor[k * READINGS..(k + 1) * READINGS].copy_from_slice(st.readings);
            let frame = frame_of(st.readings);
            let (act, t) = controller.inner.step(&frame, &command, dt_s as f32);
            t.write_to(&mut tel);
            controller.telemetry = tel;
            let torques: [f64; MOTORS] = act.torque_nm.map(f64::from);
            self.command(&mut st, &torques);
            torque_cmd[k * MOTORS..(k + 1) * MOTORS].copy_from_slice(&torques);
            telemetry[k * Telemetry::LEN..(k + 1) * Telemetry::LEN].copy_from_slice(&tel);
            cmd_log[k * COMMAND_LEN..(k + 1) * COMMAND_LEN].copy_from_slice(cmd);
            if !forces.is_empty() {
                forces = self.apply_forces(forces, step);
            }
            self.actuate(&mut st);
            torque_applied[k * MOTORS..(k + 1) * MOTORS].copy_from_slice(st.joint_applied_nm);
            // SAFETY: as above.
            unsafe { (self.mj.step2)(self.model, self.data) };
            self.truth_contacts(row);
            step += 1;
            for _ in 1..self.layout.substeps {
                if !forces.is_empty() {
                    forces = self.apply_forces(forces, step);
                }
                self.actuate(&mut st);
                // SAFETY: as above.
                unsafe { (self.mj.step)(self.model, self.data) };
                step += 1;
            }
        }
        Ok((ramps, forces, st.ahrs_elapsed_s))
    }
}

impl PySilLoop {
    /// plant.Plant.read on the ideal bus without faults.
    fn read(&self, st: &mut PlantState<'_>, noise: Option<&[f64]>, ahrs: Option<&mut PyAhrs>) {
        let (l, a) = (&self.layout, &self.arrays);
        st.ahrs_elapsed_s += l.period_s;
        for m in 0..MOTORS {
            let raw = [
                l.sign[m] * a.qpos.get(l.qadr[m]) + l.zero_rad[m],
                l.sign[m] * a.qvel.get(l.dadr[m]),
                l.sign[m] * st.joint_applied_nm[m],
            ];
            for (q, x) in raw.into_iter().enumerate() {
                st.readings[q * MOTORS + m] = if l.quantise { l.feedback[q][m].apply(x) } else { x };
            }
        }
        let s = &a.sensordata;
        let mut q = [s.get(l.quat_adr), s.get(l.quat_adr + 1), s.get(l.quat_adr + 2), s.get(l.quat_adr + 3)];
        let mut gyro = [s.get(l.gyro_adr), s.get(l.gyro_adr + 1), s.get(l.gyro_adr + 2)];
        let mut accel = [s.get(l.acc_adr), s.get(l.acc_adr + 1), s.get(l.acc_adr + 2)];
        // the Python plant's exact test: a drawn bias is never exactly the identity
        #[allow(clippy::float_cmp)]
        let tilted = st.quat_bias[0] != 1.0;
        if let Some(w) = noise {
            for i in 0..3 {
                gyro[i] += st.gyro_bias_rad_s[i] + w[i];
                accel[i] += st.accel_bias_m_s2[i] + w[3 + i];
            }
            q = quat_mul(quat_mul(q, st.quat_bias), small_rotation(w[6], w[7], w[8]));
        } else if tilted {
            q = quat_mul(q, st.quat_bias);
        }
        if let Some(ahrs) = ahrs {
            let g32 = gyro.map(|v| v as f32);
            let a32 = accel.map(|v| v as f32);
            q = ahrs.inner.update(g32, a32, st.ahrs_elapsed_s as f32).map(f64::from);
            st.ahrs_elapsed_s = 0.0;
            let bias = ahrs.inner.gyro_bias_rad_s();
            for i in 0..3 {
                gyro[i] -= f64::from(bias[i]);
            }
        }
        let imu = &mut st.readings[3 * MOTORS..];
        imu[..4].copy_from_slice(&q);
        imu[4..7].copy_from_slice(&gyro);
        imu[7..10].copy_from_slice(&accel);
    }

    /// plant.Plant.command: quantise, motor → joint frame, latency line.
    fn command(&self, st: &mut PlantState<'_>, torques: &[f64; MOTORS]) {
        let l = &self.layout;
        let mut joint = [0.0; MOTORS];
        for m in 0..MOTORS {
            let tau = if torques[m].is_finite() { torques[m] } else { 0.0 };
            let tau = if l.quantise { l.command[m].apply(tau) } else { tau };
            joint[m] = l.sign[m] * tau;
        }
        let lines = st.delay.len() / MOTORS;
        if lines > 0 {
            let out: [f64; MOTORS] = core::array::from_fn(|m| st.delay[m]);
            st.delay.copy_within(MOTORS.., 0);
            st.delay[(lines - 1) * MOTORS..].copy_from_slice(&joint);
            // NaN: a command lost before the run (the Python path's marker): keep the last one
            joint = core::array::from_fn(|m| if out[m].is_nan() { st.joint_command_nm[m] } else { out[m] });
        }
        st.joint_command_nm.copy_from_slice(&joint);
    }

    /// plant.Plant.actuate: each motor's torque–speed envelope, then data.ctrl.
    fn actuate(&self, st: &mut PlantState<'_>) {
        let (l, a) = (&self.layout, &self.arrays);
        for m in 0..MOTORS {
            let tau = st.joint_command_nm[m];
            let out = if l.envelope {
                let w = a.qvel.get(l.dadr[m]);
                let mut cap = l.peak_nm[m];
                if tau * w > 0.0 {
                    let line = l.droop_nm_per_rad_s[m] * (l.no_load_rad_s[m] - w.abs());
                    cap = if line < 0.0 { 0.0 } else { line.min(cap) };
                }
                if tau > cap {
                    cap
                } else if tau < -cap {
                    -cap
                } else {
                    tau
                }
            } else {
                tau
            };
            st.joint_applied_nm[m] = out;
            a.ctrl.set(l.act[m], out);
        }
    }

    fn update_patches(&self, patches: &[(f64, f64, f64)]) {
        let (l, a) = (&self.layout, &self.arrays);
        for (side, &g) in l.wheel_geom.iter().enumerate() {
            let x = a.geom_xpos.get(3 * g);
            let mut mu = l.wheel_friction[side];
            for &(x0, x1, f) in patches {
                if x0 <= x && x <= x1 {
                    mu = f;
                }
            }
            a.geom_friction.set(3 * g, mu);
        }
    }

    /// Simulation._apply_forces before a physics step: clear, drop the expired, add the rest.
    fn apply_forces(&self, forces: Vec<Force>, step: i64) -> Vec<Force> {
        let x = &self.arrays.xfrc_applied;
        for (bid, _, _) in &forces {
            for i in 0..3 {
                x.set(6 * bid + i, 0.0);
            }
        }
        let kept: Vec<Force> = forces.into_iter().filter(|f| f.2 > step).collect();
        for (bid, f, _) in &kept {
            for (i, fi) in f.iter().enumerate() {
                x.set(6 * bid + i, x.get(6 * bid + i) + fi);
            }
        }
        kept
    }

    /// Simulation._truth_kinematics.
    fn truth_kinematics(&self, row: &mut [f64]) {
        let (l, a) = (&self.layout, &self.arrays);
        let p = |i: usize| a.qpos.get(l.root_q + i);
        let (w, x, y, z) = (p(3), p(4), p(5), p(6));
        let vel: [f64; 6] = core::array::from_fn(|i| a.qvel.get(l.root_v + i));
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
        let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        let (hx, hy) = (yaw.cos(), yaw.sin());
        let head = [p(0), p(1), p(2), w, x, y, z, roll, pitch, yaw, -pitch];
        row[..11].copy_from_slice(&head);
        row[11..17].copy_from_slice(&vel);
        row[17] = hx * vel[0] + hy * vel[1];
        let mut v6 = [0.0f64; 6];
        for side in 0..2 {
            let b = l.wheel_body[side];
            // SAFETY: b < nbody (checked), v6 holds the 6 values MuJoCo writes.
            unsafe { (self.mj.object_velocity)(self.model, self.data, l.obj_body, b as c_int, v6.as_mut_ptr(), 0) };
            let [wx, wy, wz, vx, vy, _] = v6;
            // column 1 of the body's rotation: the wheel's axle (its y axis)
            let (ax, ay, az) = (a.xmat.get(9 * b + 1), a.xmat.get(9 * b + 4), a.xmat.get(9 * b + 7));
            let spin = wx * ax + wy * ay + wz * az;
            let fwd = hx * vx + hy * vy;
            row[18 + side] = fwd;
            row[20 + side] = fwd - spin * l.wheel_radius_m;
            let (sb, sd) = (3 * l.gap_b[side], 3 * l.gap_d[side]);
            let d: [f64; 3] = core::array::from_fn(|i| a.site_xpos.get(sb + i) - a.site_xpos.get(sd + i));
            row[22 + side] = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            row[24 + side] = a.xpos.get(3 * b + 2);
        }
    }

    /// Simulation._truth_contacts: wheel normal forces, ground-like body contact.
    fn truth_contacts(&self, row: &mut [f64]) {
        let l = &self.layout;
        row[KINEMATIC_COLS] = 0.0;
        row[KINEMATIC_COLS + 1] = 0.0;
        row[KINEMATIC_COLS + 2] = 0.0;
        row[KINEMATIC_COLS + 3] = 0.0;
        let base = self.data as *const u8;
        // SAFETY: the offsets were found and checked on this MuJoCo build by
        // native_loop.contact_layout; the contact array holds ncon entries.
        let (ncon, contacts) = unsafe {
            (
                (base.add(l.ncon_offset) as *const c_int).read_unaligned(),
                (base.add(l.contact_ptr_offset) as *const *const u8).read_unaligned(),
            )
        };
        if ncon <= 0 || contacts.is_null() {
            return;
        }
        let side_of = |g: c_int| usize::try_from(g).ok().and_then(|g| l.geom_wheel_side.get(g)).copied().unwrap_or(-1);
        let robot = |g: c_int| usize::try_from(g).ok().and_then(|g| l.geom_robot.get(g)).copied().unwrap_or(false);
        let mut force6 = [0.0f64; 6];
        for i in 0..ncon {
            // SAFETY: i < ncon; geom is int[2] and frame mjtNum[9] at the checked offsets.
            let (g1, g2, normal_z) = unsafe {
                let c = contacts.add(i as usize * l.contact_size);
                let g = c.add(l.contact_geom_offset) as *const c_int;
                let f = c.add(l.contact_frame_offset) as *const f64;
                (g.read_unaligned(), g.add(1).read_unaligned(), f.add(2).read_unaligned())
            };
            let side = side_of(g1).max(side_of(g2));
            if side >= 0 {
                // SAFETY: i < ncon, force6 holds the 6 values MuJoCo writes.
                unsafe { (self.mj.contact_force)(self.model, self.data, i, force6.as_mut_ptr()) };
                row[KINEMATIC_COLS + side as usize] += force6[0];
            } else if robot(g1) != robot(g2) {
                row[KINEMATIC_COLS + 3] = 1.0;
                if normal_z.abs() > GROUND_NORMAL_Z {
                    row[KINEMATIC_COLS + 2] = 1.0;
                }
            }
        }
    }
}

/// Simulation._advance_ramps: linear ramps of command fields; the finished ones are dropped.
fn advance_ramps(ramps: Vec<Ramp>, cmd: &mut [f64], period: i64) -> Vec<Ramp> {
    let mut keep = Vec::with_capacity(ramps.len());
    for r @ (i, v0, v1, k0, k1) in ramps {
        let frac = ((period - k0) as f64 / (k1 - k0) as f64).min(1.0);
        if let Some(c) = cmd.get_mut(i) {
            *c = v0 + frac * (v1 - v0);
        }
        if frac < 1.0 {
            keep.push(r);
        }
    }
    keep
}

/// The core Command of the values in COMMAND_FIELDS order (as Simulation._build_command).
fn command_of(c: &[f64]) -> Command {
    let v = |i: usize| c.get(i).copied().unwrap_or(0.0);
    Command {
        enable: v(0) != 0.0,
        jump: v(1) != 0.0,
        speed_m_s: v(2) as f32,
        yaw_rate_rad_s: v(3) as f32,
        leg_length_m: v(4) as f32,
        pitch_rad: v(5) as f32,
        roll_rad: v(6) as f32,
        turn_compensation: v(7) != 0.0,
    }
}

/// The SensorFrame of a `Readings.flat` vector, every device fresh (what step_flat builds).
fn frame_of(r: &[f64]) -> SensorFrame {
    let v = |i: usize| r.get(i).copied().unwrap_or(f64::NAN) as f32;
    let mut f = SensorFrame::default();
    for (m, fb) in f.motors.iter_mut().enumerate() {
        *fb = MotorFeedback { angle_rad: v(m), velocity_rad_s: v(MOTORS + m), torque_nm: v(2 * MOTORS + m) };
    }
    let i = 3 * MOTORS;
    f.imu = ImuReading {
        quat_wxyz: [v(i), v(i + 1), v(i + 2), v(i + 3)],
        gyro_rad_s: [v(i + 4), v(i + 5), v(i + 6)],
        accel_m_s2: [v(i + 7), v(i + 8), v(i + 9)],
    };
    f.fresh = [true; wheelleg_core::controller::DEVICES];
    f
}

fn check_layout(l: &Layout, a: &Arrays) -> PyResult<()> {
    for m in 0..MOTORS {
        a.qpos.check("qpos", l.qadr[m], 1)?;
        a.qvel.check("qvel", l.dadr[m], 1)?;
        a.ctrl.check("ctrl", l.act[m], 1)?;
    }
    a.sensordata.check("sensordata", l.quat_adr, 4)?;
    a.sensordata.check("sensordata", l.gyro_adr, 3)?;
    a.sensordata.check("sensordata", l.acc_adr, 3)?;
    a.qpos.check("qpos", l.root_q, 7)?;
    a.qvel.check("qvel", l.root_v, 6)?;
    for s in 0..2 {
        a.xpos.check("xpos", 3 * l.wheel_body[s], 3)?;
        a.xmat.check("xmat", 9 * l.wheel_body[s], 9)?;
        a.geom_xpos.check("geom_xpos", 3 * l.wheel_geom[s], 3)?;
        a.geom_friction.check("geom_friction", 3 * l.wheel_geom[s], 3)?;
        a.site_xpos.check("site_xpos", 3 * l.gap_b[s], 3)?;
        a.site_xpos.check("site_xpos", 3 * l.gap_d[s], 3)?;
    }
    let ngeom = a.geom_xpos.len / 3;
    if l.geom_wheel_side.len() != ngeom || l.geom_robot.len() != ngeom {
        return Err(PyValueError::new_err(format!(
            "geom_wheel_side and geom_robot need one entry per geom ({ngeom}), got {} and {}",
            l.geom_wheel_side.len(),
            l.geom_robot.len()
        )));
    }
    if l.substeps == 0 || !(l.period_s > 0.0) {
        return Err(PyValueError::new_err(format!(
            "substeps must be ≥ 1 and period_s > 0, got {} and {}",
            l.substeps, l.period_s
        )));
    }
    if l.contact_size == 0 || l.contact_geom_offset + 8 > l.contact_size || l.contact_frame_offset + 72 > l.contact_size
    {
        return Err(PyValueError::new_err(format!(
            "contact layout is inconsistent: size {}, geom at {}, frame at {}",
            l.contact_size, l.contact_geom_offset, l.contact_frame_offset
        )));
    }
    Ok(())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySilLoop>()
}
