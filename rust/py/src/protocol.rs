//! The bus codecs (DBUS, CyberGear, C620) and the remote → command mapper
//! for Python. Every malformed frame or out-of-range value is a
//! `ValueError` whose message names the field and the value (the core's
//! `FrameError` text).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use wheelleg_core::protocol::c620::{self, C620Command, C620Feedback, EscGroup};
use wheelleg_core::protocol::cybergear::{
    self, CyberGearCommand, CyberGearFeedback, FaultFlags, MotionCommand, MotorMode,
};
use wheelleg_core::protocol::dbus::{self, RemoteState, Switch};
use wheelleg_core::protocol::{CanFrame, CanId, FrameError};
use wheelleg_core::remote_map::{RemoteMapConfig, RemoteMapper};

use crate::controller::PyCommand;

/// A `(can_id, data)` pair as Python sees a CAN frame.
type PyFrame<'py> = (u32, Bound<'py, PyBytes>);

fn frame_err(e: FrameError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn int_in<T: TryFrom<i64>>(name: &str, v: i64, min: i64, max: i64) -> PyResult<T> {
    if v < min || v > max {
        return Err(PyValueError::new_err(format!("{name} = {v} is outside [{min}, {max}]")));
    }
    T::try_from(v).map_err(|_| PyValueError::new_err(format!("{name} = {v} does not fit")))
}

fn to_py_frame<'py>(py: Python<'py>, f: &CanFrame) -> PyFrame<'py> {
    (f.id.raw(), PyBytes::new(py, f.payload()))
}

fn extended_frame(can_id: i64, data: &[u8]) -> PyResult<CanFrame> {
    let id = int_in::<u32>("can_id", can_id, 0, i64::from(wheelleg_core::protocol::can::MAX_EXTENDED_ID))?;
    CanFrame::new(CanId::Extended(id), data).map_err(frame_err)
}

fn standard_frame(can_id: i64, data: &[u8]) -> PyResult<CanFrame> {
    let id = int_in::<u16>("can_id", can_id, 0, i64::from(wheelleg_core::protocol::can::MAX_STANDARD_ID))?;
    CanFrame::new(CanId::Standard(id), data).map_err(frame_err)
}

// ---------------------------------------------------------------- DBUS

fn switch_from(name: &str, v: &Bound<'_, PyAny>) -> PyResult<Switch> {
    let s: String =
        v.extract().map_err(|_| PyValueError::new_err(format!("{name} must be 'up', 'middle' or 'down'")))?;
    match s.as_str() {
        "up" => Ok(Switch::Up),
        "middle" => Ok(Switch::Middle),
        "down" => Ok(Switch::Down),
        _ => Err(PyValueError::new_err(format!("{name} = '{s}' is not 'up', 'middle' or 'down'"))),
    }
}

fn extract_named<'py, T: FromPyObject<'py>>(name: &str, v: &Bound<'py, PyAny>, what: &str) -> PyResult<T> {
    v.extract().map_err(|_| PyValueError::new_err(format!("{name} must be {what}, got {v}")))
}

fn set_field(s: &mut RemoteState, key: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    let int16 = |v: &Bound<'_, PyAny>| -> PyResult<i16> {
        let x: i64 = extract_named(key, v, "an int")?;
        int_in(key, x, i64::from(i16::MIN), i64::from(i16::MAX))
    };
    match key {
        "right_x" => s.right_x = extract_named(key, v, "a float")?,
        "right_y" => s.right_y = extract_named(key, v, "a float")?,
        "left_x" => s.left_x = extract_named(key, v, "a float")?,
        "left_y" => s.left_y = extract_named(key, v, "a float")?,
        "switch_left" => s.switch_left = switch_from(key, v)?,
        "switch_right" => s.switch_right = switch_from(key, v)?,
        "mouse_x" => s.mouse_x = int16(v)?,
        "mouse_y" => s.mouse_y = int16(v)?,
        "mouse_z" => s.mouse_z = int16(v)?,
        "mouse_left" => s.mouse_left = extract_named(key, v, "a bool")?,
        "mouse_right" => s.mouse_right = extract_named(key, v, "a bool")?,
        "keys" => {
            let x: i64 = extract_named(key, v, "an int")?;
            s.keys = int_in(key, x, 0, i64::from(u16::MAX))?;
        }
        "dial" => s.dial = if v.is_none() { None } else { Some(extract_named(key, v, "a float or None")?) },
        _ => return Err(PyValueError::new_err(format!("unknown DBUS field '{key}'"))),
    }
    Ok(())
}

pub(crate) fn state_from_dicts(dicts: [Option<&Bound<'_, PyDict>>; 2]) -> PyResult<RemoteState> {
    let mut s = RemoteState::NEUTRAL;
    for d in dicts.into_iter().flatten() {
        for (k, v) in d.iter() {
            let key: String =
                k.extract().map_err(|_| PyValueError::new_err(format!("DBUS field names are str, got {k}")))?;
            set_field(&mut s, &key, &v)?;
        }
    }
    Ok(s)
}

fn state_to_dict<'py>(py: Python<'py>, s: &RemoteState) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("right_x", s.right_x)?;
    d.set_item("right_y", s.right_y)?;
    d.set_item("left_x", s.left_x)?;
    d.set_item("left_y", s.left_y)?;
    d.set_item("switch_left", s.switch_left.name())?;
    d.set_item("switch_right", s.switch_right.name())?;
    d.set_item("mouse_x", s.mouse_x)?;
    d.set_item("mouse_y", s.mouse_y)?;
    d.set_item("mouse_z", s.mouse_z)?;
    d.set_item("mouse_left", s.mouse_left)?;
    d.set_item("mouse_right", s.mouse_right)?;
    d.set_item("keys", s.keys)?;
    d.set_item("dial", s.dial)?;
    Ok(d)
}

/// The 18-byte DBUS frame of a remote state given as a dict and/or keywords
/// (missing fields: sticks centred, switches down, no mouse, keys or dial).
#[pyfunction]
#[pyo3(signature = (state=None, **fields))]
fn encode_dbus<'py>(
    py: Python<'py>,
    state: Option<&Bound<'py, PyDict>>,
    fields: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyBytes>> {
    let s = state_from_dicts([state, fields])?;
    let bytes = dbus::encode_dbus(&s).map_err(frame_err)?;
    Ok(PyBytes::new(py, &bytes))
}

/// The remote state of one 18-byte DBUS frame, as a dict.
#[pyfunction]
fn parse_dbus<'py>(py: Python<'py>, frame: &[u8]) -> PyResult<Bound<'py, PyDict>> {
    let s = dbus::parse_dbus(frame).map_err(frame_err)?;
    state_to_dict(py, &s)
}

/// The remote mapper's settings for `robot` (see `crate::gains::load_robot`), None: the compiled-in robot.
pub(crate) fn mapper_config(py: Python<'_>, robot: Option<&Bound<'_, PyAny>>) -> PyResult<RemoteMapConfig> {
    match robot {
        Some(r) if !r.is_none() => {
            let (params, gains) = crate::gains::load_robot(py, r)?;
            Ok(RemoteMapConfig::for_robot(&params, &gains))
        }
        _ => Ok(RemoteMapConfig::DEFAULT),
    }
}

/// Remote → Command, one `update` per control period (docs/remote.md).
#[pyclass(name = "RemoteMapper", module = "wheelleg._native")]
pub struct PyRemoteMapper {
    inner: RemoteMapper,
}

#[pymethods]
impl PyRemoteMapper {
    /// The mapper of `robot` (a robot folder, as `Controller(robot=...)`): its leg range and
    /// standing leg; None: the compiled-in robot's.
    #[new]
    #[pyo3(signature = (robot=None))]
    fn new(py: Python<'_>, robot: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        Ok(PyRemoteMapper { inner: RemoteMapper::new(mapper_config(py, robot)?) })
    }

    /// One period of `dt` s: `frame` is the latest DBUS frame while the
    /// remote is online, `None` while it is offline. A malformed frame raises
    /// `ValueError` and leaves the mapper unchanged.
    #[pyo3(signature = (frame, dt))]
    fn update(&mut self, frame: Option<&[u8]>, dt: f32) -> PyResult<PyCommand> {
        let state = frame.map(dbus::parse_dbus).transpose().map_err(frame_err)?;
        let c = self.inner.update(state.as_ref(), dt);
        Ok(PyCommand::from_core(&c))
    }

    /// The settings of `robot`'s mapper (None: the compiled-in robot's, `RemoteMapConfig::DEFAULT`;
    /// SI units) as a dict: the set-point ranges a campaign's random commands must stay within.
    #[staticmethod]
    #[pyo3(signature = (robot=None))]
    fn config_dict<'py>(py: Python<'py>, robot: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyDict>> {
        let c = mapper_config(py, robot)?;
        let d = PyDict::new(py);
        d.set_item("deadband", c.deadband)?;
        d.set_item("max_speed_m_s", c.max_speed_m_s)?;
        d.set_item("max_yaw_rate_rad_s", c.max_yaw_rate_rad_s)?;
        d.set_item("leg_rate_m_s", c.leg_rate_m_s)?;
        d.set_item("leg_min_m", c.leg_min_m)?;
        d.set_item("leg_max_m", c.leg_max_m)?;
        d.set_item("leg_start_m", c.leg_start_m)?;
        d.set_item("max_pitch_rad", c.max_pitch_rad)?;
        d.set_item("max_roll_rad", c.max_roll_rad)?;
        Ok(d)
    }

    /// Back to the power-up state: released and disarmed.
    fn reset(&mut self) {
        self.inner = RemoteMapper::new(*self.inner.config());
    }

    /// Link state: online, holding or released.
    #[getter]
    fn link(&self) -> &'static str {
        self.inner.link().name()
    }

    /// `True` once the right switch was seen down.
    #[getter]
    fn armed(&self) -> bool {
        self.inner.armed()
    }
}

// ---------------------------------------------------------------- CyberGear

/// Type-1 motion frame for a CyberGear: `(can_id, data)`.
#[pyfunction]
#[pyo3(signature = (motor_id, torque_nm, angle_rad=0.0, speed_rad_s=0.0, kp_nm_per_rad=0.0, kd_nm_s_per_rad=0.0))]
fn encode_motion(
    py: Python<'_>,
    motor_id: i64,
    torque_nm: f32,
    angle_rad: f32,
    speed_rad_s: f32,
    kp_nm_per_rad: f32,
    kd_nm_s_per_rad: f32,
) -> PyResult<PyFrame<'_>> {
    let motor_id = int_in("motor_id", motor_id, 0, i64::from(cybergear::MAX_MOTOR_ID))?;
    let cmd = MotionCommand { motor_id, torque_nm, angle_rad, speed_rad_s, kp_nm_per_rad, kd_nm_s_per_rad };
    let f = cybergear::encode_command(&CyberGearCommand::Motion(cmd)).map_err(frame_err)?;
    Ok(to_py_frame(py, &f))
}

/// A host → CyberGear command frame as a dict (`type`: motion, enable, stop, set_zero).
#[pyfunction]
fn decode_cybergear_command<'py>(py: Python<'py>, can_id: i64, data: &[u8]) -> PyResult<Bound<'py, PyDict>> {
    let cmd = cybergear::decode_command(&extended_frame(can_id, data)?).map_err(frame_err)?;
    let d = PyDict::new(py);
    d.set_item("motor_id", cmd.motor_id())?;
    match cmd {
        CyberGearCommand::Motion(m) => {
            d.set_item("type", "motion")?;
            d.set_item("torque_nm", m.torque_nm)?;
            d.set_item("angle_rad", m.angle_rad)?;
            d.set_item("speed_rad_s", m.speed_rad_s)?;
            d.set_item("kp_nm_per_rad", m.kp_nm_per_rad)?;
            d.set_item("kd_nm_s_per_rad", m.kd_nm_s_per_rad)?;
        }
        CyberGearCommand::Enable { host_id, .. } => {
            d.set_item("type", "enable")?;
            d.set_item("host_id", host_id)?;
        }
        CyberGearCommand::Stop { host_id, clear_fault, .. } => {
            d.set_item("type", "stop")?;
            d.set_item("host_id", host_id)?;
            d.set_item("clear_fault", clear_fault)?;
        }
        CyberGearCommand::SetMechanicalZero { host_id, .. } => {
            d.set_item("type", "set_zero")?;
            d.set_item("host_id", host_id)?;
        }
    }
    Ok(d)
}

/// A CyberGear type-2 feedback frame as a dict.
#[pyfunction]
fn decode_cybergear_feedback<'py>(py: Python<'py>, can_id: i64, data: &[u8]) -> PyResult<Bound<'py, PyDict>> {
    let fb = cybergear::decode_feedback(&extended_frame(can_id, data)?).map_err(frame_err)?;
    let d = PyDict::new(py);
    d.set_item("motor_id", fb.motor_id)?;
    d.set_item("host_id", fb.host_id)?;
    d.set_item("mode", fb.mode.name())?;
    d.set_item("faults", fb.faults.bits)?;
    d.set_item("angle_rad", fb.angle_rad)?;
    d.set_item("speed_rad_s", fb.speed_rad_s)?;
    d.set_item("torque_nm", fb.torque_nm)?;
    d.set_item("temperature_c", fb.temperature_c)?;
    Ok(d)
}

/// A CyberGear type-2 feedback frame (what the motor sends): `(can_id, data)`.
#[pyfunction]
#[pyo3(signature = (motor_id, host_id, angle_rad, speed_rad_s, torque_nm, temperature_c=25.0, mode="run", faults=0))]
#[allow(clippy::too_many_arguments)]
fn encode_cybergear_feedback<'py>(
    py: Python<'py>,
    motor_id: i64,
    host_id: i64,
    angle_rad: f32,
    speed_rad_s: f32,
    torque_nm: f32,
    temperature_c: f32,
    mode: &str,
    faults: i64,
) -> PyResult<PyFrame<'py>> {
    let mode = match mode {
        "reset" => MotorMode::Reset,
        "calibration" => MotorMode::Calibration,
        "run" => MotorMode::Run,
        _ => return Err(PyValueError::new_err(format!("mode = '{mode}' is not 'reset', 'calibration' or 'run'"))),
    };
    let fb = CyberGearFeedback {
        motor_id: int_in("motor_id", motor_id, 0, i64::from(cybergear::MAX_MOTOR_ID))?,
        host_id: int_in("host_id", host_id, 0, 0xFF)?,
        mode,
        faults: FaultFlags { bits: int_in("faults", faults, 0, 0x3F)? },
        angle_rad,
        speed_rad_s,
        torque_nm,
        temperature_c,
    };
    let f = cybergear::encode_feedback(&fb).map_err(frame_err)?;
    Ok(to_py_frame(py, &f))
}

// ---------------------------------------------------------------- C620

fn group_from(group: i64) -> PyResult<EscGroup> {
    match group {
        1 => Ok(EscGroup::Esc1To4),
        2 => Ok(EscGroup::Esc5To8),
        _ => Err(PyValueError::new_err(format!("group = {group} is not 1 (ESCs 1-4) or 2 (ESCs 5-8)"))),
    }
}

/// The C620 current command of four ESCs: `(can_id, data)`; group 1 = ESCs
/// 1–4 (id 0x200), 2 = ESCs 5–8 (id 0x1FF); currents in A, ±20.
#[pyfunction]
fn encode_c620_currents(py: Python<'_>, group: i64, currents_a: Vec<f32>) -> PyResult<PyFrame<'_>> {
    let n = currents_a.len();
    let current_a: [f32; 4] =
        currents_a.try_into().map_err(|_| PyValueError::new_err(format!("currents_a must have 4 values, got {n}")))?;
    let f = c620::encode_command(&C620Command { group: group_from(group)?, current_a }).map_err(frame_err)?;
    Ok(to_py_frame(py, &f))
}

/// A C620 current command frame as a dict: `group` (1 or 2), `currents_a`.
#[pyfunction]
fn decode_c620_currents<'py>(py: Python<'py>, can_id: i64, data: &[u8]) -> PyResult<Bound<'py, PyDict>> {
    let cmd = c620::decode_command(&standard_frame(can_id, data)?).map_err(frame_err)?;
    let d = PyDict::new(py);
    d.set_item("group", if cmd.group == EscGroup::Esc1To4 { 1 } else { 2 })?;
    d.set_item("currents_a", cmd.current_a.to_vec())?;
    Ok(d)
}

/// A C620 feedback frame as a dict, with the M3508 output speed (rotor / 3591·187⁻¹)
/// and torque (0.3 N·m/A × current) added.
#[pyfunction]
fn decode_c620_feedback<'py>(py: Python<'py>, can_id: i64, data: &[u8]) -> PyResult<Bound<'py, PyDict>> {
    let fb = c620::decode_feedback(&standard_frame(can_id, data)?).map_err(frame_err)?;
    let d = PyDict::new(py);
    d.set_item("esc_id", fb.esc_id)?;
    d.set_item("rotor_angle_rad", fb.rotor_angle_rad)?;
    d.set_item("rotor_speed_rad_s", fb.rotor_speed_rad_s)?;
    d.set_item("current_a", fb.current_a)?;
    d.set_item("temperature_c", fb.temperature_c)?;
    d.set_item("output_speed_rad_s", fb.rotor_speed_rad_s / c620::M3508_GEAR_RATIO)?;
    d.set_item("output_torque_nm", fb.current_a * c620::M3508_TORQUE_CONSTANT_NM_PER_A)?;
    Ok(d)
}

/// A C620 feedback frame (what the ESC sends): `(can_id, data)`.
#[pyfunction]
#[pyo3(signature = (esc_id, rotor_angle_rad, rotor_speed_rad_s, current_a, temperature_c=25))]
fn encode_c620_feedback(
    py: Python<'_>,
    esc_id: i64,
    rotor_angle_rad: f32,
    rotor_speed_rad_s: f32,
    current_a: f32,
    temperature_c: i64,
) -> PyResult<PyFrame<'_>> {
    let fb = C620Feedback {
        esc_id: int_in("esc_id", esc_id, 1, 8)?,
        rotor_angle_rad,
        rotor_speed_rad_s,
        current_a,
        temperature_c: int_in("temperature_c", temperature_c, 0, 255)?,
    };
    let f = c620::encode_feedback(&fb).map_err(frame_err)?;
    Ok(to_py_frame(py, &f))
}

/// Multi-turn M3508 output angle from C620 feedback (`c620::WheelOdometer`): a
/// speed-aided turn count that stays right through lost frames.
#[pyclass(name = "WheelOdometer", module = "wheelleg._native")]
#[derive(Default)]
pub struct PyWheelOdometer {
    inner: c620::WheelOdometer,
}

#[pymethods]
impl PyWheelOdometer {
    #[new]
    fn new() -> Self {
        PyWheelOdometer::default()
    }

    /// One control period of `dt_s` s with this period's C620 feedback frame
    /// (`(can_id, data)`), or None when none arrived; returns the output angle (rad)
    /// since the first frame.
    #[pyo3(signature = (frame, dt_s))]
    fn update(&mut self, frame: Option<(i64, Vec<u8>)>, dt_s: f32) -> PyResult<f32> {
        let fb = match frame {
            Some((can_id, data)) => Some(c620::decode_feedback(&standard_frame(can_id, &data)?).map_err(frame_err)?),
            None => None,
        };
        Ok(self.inner.update(fb.as_ref(), dt_s))
    }

    /// Output-shaft angle (rad) since the first frame.
    #[getter]
    fn output_rad(&self) -> f32 {
        self.inner.output_rad()
    }

    /// Whole rotor turns counted since the first frame.
    #[getter]
    fn rotor_turns(&self) -> i32 {
        self.inner.rotor_turns()
    }

    /// Back to no frame seen.
    fn reset(&mut self) {
        self.inner.reset();
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyWheelOdometer>()?;
    m.add_function(wrap_pyfunction!(encode_dbus, m)?)?;
    m.add_function(wrap_pyfunction!(parse_dbus, m)?)?;
    m.add_class::<PyRemoteMapper>()?;
    m.add_function(wrap_pyfunction!(encode_motion, m)?)?;
    m.add_function(wrap_pyfunction!(decode_cybergear_command, m)?)?;
    m.add_function(wrap_pyfunction!(decode_cybergear_feedback, m)?)?;
    m.add_function(wrap_pyfunction!(encode_cybergear_feedback, m)?)?;
    m.add_function(wrap_pyfunction!(encode_c620_currents, m)?)?;
    m.add_function(wrap_pyfunction!(decode_c620_currents, m)?)?;
    m.add_function(wrap_pyfunction!(decode_c620_feedback, m)?)?;
    m.add_function(wrap_pyfunction!(encode_c620_feedback, m)?)?;
    Ok(())
}
