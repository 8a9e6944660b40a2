//! `Controller`, `SensorFrame` and `Command` for Python.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use wheelleg_core::controller::{
    ChassisTelemetry, Command, Controller, ControllerConfig, ImuReading, LegTelemetry, MotorFeedback, SensorFrame,
    Telemetry, DEVICES, MOTORS,
};

/// Number of values in a flat sensor vector (see `SENSOR_LAYOUT`).
const FLAT_LEN: usize = 28;

/// Names of the flat sensor vector's entries, in order.
pub fn sensor_layout() -> Vec<String> {
    let mut names = Vec::with_capacity(FLAT_LEN);
    let motors = ["l_hip_a", "l_hip_e", "r_hip_a", "r_hip_e"];
    for q in ["angle_rad", "velocity_rad_s", "torque_nm"] {
        names.extend(motors.iter().map(|m| format!("{m}_{q}")));
    }
    for q in ["angle_rad", "velocity_rad_s", "torque_nm"] {
        names.extend(["l_wheel", "r_wheel"].iter().map(|m| format!("{m}_{q}")));
    }
    names.extend(["imu_qw", "imu_qx", "imu_qy", "imu_qz"].map(String::from));
    names.extend(["imu_gyro_x_rad_s", "imu_gyro_y_rad_s", "imu_gyro_z_rad_s"].map(String::from));
    names.extend(["imu_accel_x_m_s2", "imu_accel_y_m_s2", "imu_accel_z_m_s2"].map(String::from));
    names
}

/// Telemetry names: chassis fields, then left-leg fields `_l`, then right-leg `_r`.
pub fn telemetry_names() -> Vec<String> {
    let mut names: Vec<String> = ChassisTelemetry::NAMES.iter().map(|n| (*n).to_string()).collect();
    for suffix in ["l", "r"] {
        names.extend(LegTelemetry::NAMES.iter().map(|n| format!("{n}_{suffix}")));
    }
    names
}

fn fixed<const N: usize>(name: &str, v: Vec<f32>) -> PyResult<[f32; N]> {
    let len = v.len();
    v.try_into().map_err(|_| PyValueError::new_err(format!("{name} must have {N} elements, got {len}")))
}

fn frame_from_flat(values: &[f32], fresh: &[bool]) -> PyResult<SensorFrame> {
    if values.len() != FLAT_LEN {
        return Err(PyValueError::new_err(format!("sensor vector must have {FLAT_LEN} values, got {}", values.len())));
    }
    if fresh.len() != DEVICES {
        return Err(PyValueError::new_err(format!("fresh must have {DEVICES} flags, got {}", fresh.len())));
    }
    let mut f = SensorFrame::default();
    let v = |i: usize| values.get(i).copied().unwrap_or(f32::NAN);
    for m in 0..4 {
        if let Some(fb) = f.motors.get_mut(m) {
            *fb = MotorFeedback { angle_rad: v(m), velocity_rad_s: v(4 + m), torque_nm: v(8 + m) };
        }
    }
    for w in 0..2 {
        if let Some(fb) = f.motors.get_mut(4 + w) {
            *fb = MotorFeedback { angle_rad: v(12 + w), velocity_rad_s: v(14 + w), torque_nm: v(16 + w) };
        }
    }
    f.imu = ImuReading {
        quat_wxyz: [v(18), v(19), v(20), v(21)],
        gyro_rad_s: [v(22), v(23), v(24)],
        accel_m_s2: [v(25), v(26), v(27)],
    };
    for (d, s) in f.fresh.iter_mut().zip(fresh) {
        *d = *s;
    }
    Ok(f)
}

/// Everything the controller reads in one period, in the motors' own frames.
#[pyclass(name = "SensorFrame", module = "wheelleg._native")]
#[derive(Clone)]
pub struct PySensorFrame {
    inner: SensorFrame,
}

#[pymethods]
impl PySensorFrame {
    #[new]
    #[pyo3(signature = (
        hip_angle_rad=vec![0.0; 4], hip_velocity_rad_s=vec![0.0; 4], hip_torque_nm=vec![0.0; 4],
        wheel_angle_rad=vec![0.0; 2], wheel_velocity_rad_s=vec![0.0; 2], wheel_torque_nm=vec![0.0; 2],
        imu_quat_wxyz=vec![1.0, 0.0, 0.0, 0.0], imu_gyro_rad_s=vec![0.0; 3], imu_accel_m_s2=vec![0.0, 0.0, 9.81],
        fresh=vec![true; 7],
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        hip_angle_rad: Vec<f32>,
        hip_velocity_rad_s: Vec<f32>,
        hip_torque_nm: Vec<f32>,
        wheel_angle_rad: Vec<f32>,
        wheel_velocity_rad_s: Vec<f32>,
        wheel_torque_nm: Vec<f32>,
        imu_quat_wxyz: Vec<f32>,
        imu_gyro_rad_s: Vec<f32>,
        imu_accel_m_s2: Vec<f32>,
        fresh: Vec<bool>,
    ) -> PyResult<Self> {
        let mut flat = Vec::with_capacity(FLAT_LEN);
        flat.extend(fixed::<4>("hip_angle_rad", hip_angle_rad)?);
        flat.extend(fixed::<4>("hip_velocity_rad_s", hip_velocity_rad_s)?);
        flat.extend(fixed::<4>("hip_torque_nm", hip_torque_nm)?);
        flat.extend(fixed::<2>("wheel_angle_rad", wheel_angle_rad)?);
        flat.extend(fixed::<2>("wheel_velocity_rad_s", wheel_velocity_rad_s)?);
        flat.extend(fixed::<2>("wheel_torque_nm", wheel_torque_nm)?);
        flat.extend(fixed::<4>("imu_quat_wxyz", imu_quat_wxyz)?);
        flat.extend(fixed::<3>("imu_gyro_rad_s", imu_gyro_rad_s)?);
        flat.extend(fixed::<3>("imu_accel_m_s2", imu_accel_m_s2)?);
        Ok(PySensorFrame { inner: frame_from_flat(&flat, &fresh)? })
    }

    /// A frame from a flat float vector in `SENSOR_LAYOUT` order and 7 freshness flags.
    #[staticmethod]
    fn from_flat(values: PyReadonlyArray1<'_, f32>, fresh: PyReadonlyArray1<'_, bool>) -> PyResult<Self> {
        Ok(PySensorFrame { inner: frame_from_flat(values.as_slice()?, fresh.as_slice()?)? })
    }

    /// The frame as a flat float32 vector in `SENSOR_LAYOUT` order.
    fn to_flat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        let f = &self.inner;
        let mut v = Vec::with_capacity(FLAT_LEN);
        for sel in
            [|m: &MotorFeedback| m.angle_rad, |m: &MotorFeedback| m.velocity_rad_s, |m: &MotorFeedback| m.torque_nm]
        {
            v.extend(f.motors.iter().take(4).map(sel));
        }
        for sel in
            [|m: &MotorFeedback| m.angle_rad, |m: &MotorFeedback| m.velocity_rad_s, |m: &MotorFeedback| m.torque_nm]
        {
            v.extend(f.motors.iter().skip(4).map(sel));
        }
        v.extend(f.imu.quat_wxyz);
        v.extend(f.imu.gyro_rad_s);
        v.extend(f.imu.accel_m_s2);
        v.into_pyarray(py)
    }

    /// Freshness flags: 6 motors then the IMU.
    #[getter]
    fn fresh(&self) -> Vec<bool> {
        self.inner.fresh.to_vec()
    }
}

/// What the operator asks for, SI units (see the stub for each field).
#[pyclass(name = "Command", module = "wheelleg._native", get_all, set_all)]
#[derive(Clone)]
pub struct PyCommand {
    enable: bool,
    speed_m_s: f32,
    yaw_rate_rad_s: f32,
    /// None: the standing leg length of the robot the controller stepping it is built for.
    leg_length_m: Option<f32>,
    pitch_rad: f32,
    roll_rad: f32,
    turn_compensation: bool,
    jump: bool,
}

impl PyCommand {
    /// The Python object of a core command (used by the remote mapper).
    pub(crate) fn from_core(c: &Command) -> PyCommand {
        PyCommand {
            enable: c.enable,
            speed_m_s: c.speed_m_s,
            yaw_rate_rad_s: c.yaw_rate_rad_s,
            leg_length_m: Some(c.leg_length_m),
            pitch_rad: c.pitch_rad,
            roll_rad: c.roll_rad,
            turn_compensation: c.turn_compensation,
            jump: c.jump,
        }
    }

    /// The core command, a leg length of None being `standing_l0_m` (m), the robot's.
    fn core(&self, standing_l0_m: f32) -> Command {
        Command {
            enable: self.enable,
            speed_m_s: self.speed_m_s,
            yaw_rate_rad_s: self.yaw_rate_rad_s,
            leg_length_m: self.leg_length_m.unwrap_or(standing_l0_m),
            pitch_rad: self.pitch_rad,
            roll_rad: self.roll_rad,
            turn_compensation: self.turn_compensation,
            jump: self.jump,
        }
    }
}

#[pymethods]
impl PyCommand {
    #[new]
    #[pyo3(signature = (enable=false, speed_m_s=0.0, yaw_rate_rad_s=0.0, leg_length_m=None, pitch_rad=0.0, roll_rad=0.0, turn_compensation=true, jump=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        enable: bool,
        speed_m_s: f32,
        yaw_rate_rad_s: f32,
        leg_length_m: Option<f32>,
        pitch_rad: f32,
        roll_rad: f32,
        turn_compensation: bool,
        jump: bool,
    ) -> Self {
        PyCommand { enable, speed_m_s, yaw_rate_rad_s, leg_length_m, pitch_rad, roll_rad, turn_compensation, jump }
    }

    fn __repr__(&self) -> String {
        format!(
            "Command(enable={}, speed_m_s={}, yaw_rate_rad_s={}, leg_length_m={}, pitch_rad={}, roll_rad={}, turn_compensation={}, jump={})",
            self.enable, self.speed_m_s, self.yaw_rate_rad_s, self.leg_length_m.map_or("None".to_string(), |l| l.to_string()), self.pitch_rad, self.roll_rad,
            self.turn_compensation, self.jump
        )
    }
}

/// The chassis controller of wheelleg-core, with the generated gains.
#[pyclass(name = "Controller", module = "wheelleg._native")]
pub struct PyController {
    pub(crate) inner: Controller,
    /// the telemetry of the last step
    pub(crate) telemetry: [f32; Telemetry::LEN],
}

type StepOut<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f32>>);

impl PyController {
    fn run<'py>(&mut self, py: Python<'py>, frame: &SensorFrame, command: &PyCommand, dt: f32) -> StepOut<'py> {
        let standing_l0_m = self.inner.config().robot.standing_l0_m;
        let (act, tel) = self.inner.step(frame, &command.core(standing_l0_m), dt);
        tel.write_to(&mut self.telemetry);
        let torques: [f64; MOTORS] = act.torque_nm.map(f64::from);
        (torques.to_vec().into_pyarray(py), self.telemetry.to_vec().into_pyarray(py))
    }
}

/// A finite factor, or a ValueError naming the argument.
fn finite(name: &str, v: f32) -> PyResult<f32> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!("Controller: {name} must be finite, got {v}")))
    }
}

#[pymethods]
impl PyController {
    /// The default configuration, changed by the knobs (robustness studies, the suite's mutants).
    #[new]
    #[pyo3(signature = (*, robot=None, gain_scale=1.0, roll_gain_scale=1.0, split_gain_scale=1.0, turn_compensation_scale=1.0,
        gravity_feedforward_scale=1.0, support_mass_scale=1.0, liftoff_n=None, velocity_process_var_scale=1.0,
        attitude_aid=true, governor=true, sit_down=true, traction=true, flight_pitch_hold=true, one_wheel_odometry=true,
        step_down=true,
        flight_odometry=true, rolled_crouch=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        robot: Option<&Bound<'_, PyAny>>,
        gain_scale: f32,
        roll_gain_scale: f32,
        split_gain_scale: f32,
        turn_compensation_scale: f32,
        gravity_feedforward_scale: f32,
        support_mass_scale: f32,
        liftoff_n: Option<f32>,
        velocity_process_var_scale: f32,
        attitude_aid: bool,
        governor: bool,
        sit_down: bool,
        traction: bool,
        flight_pitch_hold: bool,
        one_wheel_odometry: bool,
        step_down: bool,
        flight_odometry: bool,
        rolled_crouch: Option<bool>,
    ) -> PyResult<Self> {
        // The robot's constants and gains: a robot folder's (run time), else the compiled-in ones.
        let mut cfg = match robot {
            Some(r) if !r.is_none() => {
                let (params, gains) = crate::gains::load_robot(py, r)?;
                ControllerConfig::for_robot(params, gains)
            }
            _ => ControllerConfig::default(),
        };
        cfg.gains = cfg.gains.scaled(finite("gain_scale", gain_scale)?);
        cfg.roll_pid = cfg.roll_pid.scaled(finite("roll_gain_scale", roll_gain_scale)?);
        cfg.split_pid = cfg.split_pid.scaled(finite("split_gain_scale", split_gain_scale)?);
        cfg.turn_compensation_scale = finite("turn_compensation_scale", turn_compensation_scale)?;
        cfg.gravity_feedforward_scale = finite("gravity_feedforward_scale", gravity_feedforward_scale)?;
        cfg.contact.mass_scale = finite("support_mass_scale", support_mass_scale)?;
        if let Some(f) = liftoff_n {
            if !(f.is_finite() && f >= 0.0 && f < cfg.contact.touchdown_n) {
                return Err(PyValueError::new_err(format!(
                    "Controller: liftoff_n must be in [0, touchdown_n = {} N), got {f}",
                    cfg.contact.touchdown_n
                )));
            }
            // contact (#17): the threshold after a jump's landing keeps its ratio to this one
            let after_landing = cfg.contact.recover_liftoff_n / cfg.contact.liftoff_n;
            cfg.contact.recover_liftoff_n = (f * after_landing).min(cfg.contact.touchdown_n);
            cfg.contact.liftoff_n = f;
        }
        let q = finite("velocity_process_var_scale", velocity_process_var_scale)?;
        if q <= 0.0 {
            return Err(PyValueError::new_err(format!("Controller: velocity_process_var_scale must be > 0, got {q}")));
        }
        cfg.estimator.process_var *= q;
        cfg.attitude_aid.enabled = attitude_aid; // attitude aid: off gives the unaided AHRS
        cfg.governor.enabled = governor;
        cfg.sitdown.enabled = sit_down;
        cfg.traction.enabled = traction; // bumps (#17): off, wheel torques beyond the floor's grip pass
        cfg.estimator.one_wheel_odometry = one_wheel_odometry; // drift2 (#17): off, the mean of both wheels
        cfg.edge.step_down = step_down; // curbstep (#17): off, a slow roll-off falls as a fast one
        cfg.estimator.flight_odometry = flight_odometry; // flightodo (#17): off, the thrust-start speed held
                                                         // sidedrift (#17): True rolls the crouch toward the light side (jump_roll.rs), False crouches level;
                                                         // None keeps the configuration's (rolled, see JumpRollConfig's Default)
        match rolled_crouch {
            Some(true) => cfg.jump_roll = wheelleg_core::controller::jump_roll::JumpRollConfig::ROLLED,
            Some(false) => cfg.jump_roll.roll_per_imbalance_rad = 0.0,
            None => {}
        }
        if !flight_pitch_hold {
            // drift2 (#17): off, a jump's flight neither spins the wheels nor swings the legs against the pitch
            cfg.jump.flight_pitch_kp_nm_rad = 0.0;
            cfg.jump.flight_pitch_kd_nm_s_rad = 0.0;
            cfg.jump.flight_pitch_leg_gain = 0.0;
        }
        Ok(PyController { inner: Controller::new(cfg), telemetry: [0.0; Telemetry::LEN] })
    }

    /// One control period: (motor torques (6,) N·m in motor frames, telemetry (N,) float32).
    fn step<'py>(&mut self, py: Python<'py>, sensors: &PySensorFrame, command: &PyCommand, dt: f32) -> StepOut<'py> {
        self.run(py, &sensors.inner, command, dt)
    }

    /// `step` from a flat float32 sensor vector (`SENSOR_LAYOUT`) and 7 bool flags.
    fn step_flat<'py>(
        &mut self,
        py: Python<'py>,
        values: PyReadonlyArray1<'py, f32>,
        fresh: PyReadonlyArray1<'py, bool>,
        command: &PyCommand,
        dt: f32,
    ) -> PyResult<StepOut<'py>> {
        let frame = frame_from_flat(values.as_slice()?, fresh.as_slice()?)?;
        Ok(self.run(py, &frame, command, dt))
    }

    /// Back to `Disabled` with fresh filters and integrators.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// Loads a calibration record (the flash record `config_store`, e.g.
    /// `wheelleg.sim.calibration.RobotCalibration.record`) as the firmware does at boot:
    /// its hip zero offsets become the motor map's; the controller restarts (`Disabled`).
    /// ValueError for a record the firmware would reject.
    fn apply_config_record(&mut self, record: &[u8]) -> PyResult<()> {
        let stored = crate::calibration::load_record(record)?;
        let mut cfg = *self.inner.config();
        cfg.motors = stored.apply(cfg.motors);
        self.inner = Controller::new(cfg);
        Ok(())
    }

    /// The hips' zero offsets in force (rad, motor frames: the reading on the "lying" stop).
    #[getter]
    fn hip_zero_rad(&self) -> [f32; 4] {
        let z = self.inner.config().motors.zero_rad;
        [z[0], z[1], z[2], z[3]]
    }

    /// The body acceleration this period's estimates know (m/s², gravity excluded, level
    /// heading frame: forward, left, up), for the next sample's attitude filter; the SIL
    /// asks a Python controller for it after each step.
    fn attitude_aid_m_s2(&self) -> (f32, f32, f32) {
        let [x, y, z] = self.inner.attitude_aid_m_s2();
        (x, y, z)
    }

    /// The robot constants this controller runs with (the keys of `ROBOT`).
    #[getter]
    fn robot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::gains::robot_dict(py, &self.inner.config().robot)
    }

    /// The leg-length range of its gain schedule (m): (shortest, longest).
    #[getter]
    fn l0_range_m(&self) -> (f32, f32) {
        let g = self.inner.config().gains;
        (g.l0_min_m, g.l0_max_m)
    }

    /// Current mode name: Disabled, StandUp, Balance, Fallen or Fault.
    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.mode().name()
    }

    /// Current jump phase: Idle, Crouch, Thrust, Retract, Land, Recover or Cooldown.
    #[getter]
    fn jump_state(&self) -> &'static str {
        self.inner.jump_state().name()
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySensorFrame>()?;
    m.add_class::<PyCommand>()?;
    m.add_class::<PyController>()?;
    m.add("TELEMETRY_NAMES", PyTuple::new(m.py(), telemetry_names())?)?;
    m.add("SENSOR_LAYOUT", PyTuple::new(m.py(), sensor_layout())?)?;
    Ok(())
}
