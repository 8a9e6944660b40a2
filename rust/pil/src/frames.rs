//! The recorded PIL input (rust/pil/record_frames.py writes it) and the
//! replay shared by the emulated target and the host comparison.
//!
//! Format, little endian: header `b"WLPIL\x02\0\0"`, `u32` steps, `u32`
//! record bytes (140); each record 28 × `f32` sensors (`SENSOR_LAYOUT`
//! order), `u8` fresh bits (bit d = device d), `u8` flags (bit 0 enable,
//! 1 turn compensation, 2 jump, 3 a new segment: reset the controller before
//! this step), 2 zero bytes, 6 × `f32`: speed (m/s), yaw rate (rad/s), leg
//! length (m), pitch (rad), roll (rad), dt (s).

use wheelleg_core::controller::{
    ActuatorCommand, Command, Controller, ImuReading, MotorFeedback, SensorFrame, Telemetry,
};

/// The recording, embedded in the binary.
pub static RECORDING: &[u8] = include_bytes!("../frames/sil_modes_500hz.bin");

/// Header magic.
pub const MAGIC: [u8; 8] = *b"WLPIL\x02\0\0";
/// Bytes per record.
pub const RECORD_LEN: usize = 140;
/// Sensor values per record.
const SENSORS: usize = 28;

/// One period of the recording.
#[derive(Clone, Copy, Debug)]
pub struct Record {
    /// What the controller read.
    pub frame: SensorFrame,
    /// What it was asked.
    pub command: Command,
    /// The period (s).
    pub dt_s: f32,
    /// First record of a segment: the replay starts a fresh controller.
    pub reset: bool,
}

/// Why the recording cannot be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordingError {
    /// Shorter than its header.
    Header,
    /// The magic is not [`MAGIC`].
    Magic,
    /// The record size is not [`RECORD_LEN`].
    RecordLen(u32),
    /// Fewer bytes than the header's step count needs.
    Truncated,
}

fn f32_at(b: &[u8], i: usize) -> f32 {
    let mut w = [0u8; 4];
    if let Some(s) = b.get(4 * i..4 * i + 4) {
        w.copy_from_slice(s);
    }
    f32::from_le_bytes(w)
}

fn u32_at(b: &[u8], offset: usize) -> u32 {
    let mut w = [0u8; 4];
    if let Some(s) = b.get(offset..offset + 4) {
        w.copy_from_slice(s);
    }
    u32::from_le_bytes(w)
}

/// The records of `bytes`.
pub fn records(bytes: &[u8]) -> Result<impl Iterator<Item = Record> + '_, RecordingError> {
    let header = bytes.get(..16).ok_or(RecordingError::Header)?;
    if header.get(..8) != Some(&MAGIC[..]) {
        return Err(RecordingError::Magic);
    }
    let steps = u32_at(header, 8) as usize;
    let len = u32_at(header, 12);
    if len as usize != RECORD_LEN {
        return Err(RecordingError::RecordLen(len));
    }
    let body = bytes.get(16..16 + steps * RECORD_LEN).ok_or(RecordingError::Truncated)?;
    Ok(body.chunks_exact(RECORD_LEN).map(parse))
}

fn parse(r: &[u8]) -> Record {
    let v = |i: usize| f32_at(r, i);
    let mut frame = SensorFrame::default();
    for (m, fb) in frame.motors.iter_mut().enumerate() {
        // Hips: angle 0..4, speed 4..8, torque 8..12; wheels 12..14, 14..16, 16..18.
        let (a, s, t) = if m < 4 { (m, 4 + m, 8 + m) } else { (8 + m, 10 + m, 12 + m) };
        *fb = MotorFeedback { angle_rad: v(a), velocity_rad_s: v(s), torque_nm: v(t) };
    }
    frame.imu = ImuReading {
        quat_wxyz: [v(18), v(19), v(20), v(21)],
        gyro_rad_s: [v(22), v(23), v(24)],
        accel_m_s2: [v(25), v(26), v(27)],
    };
    let fresh = r.get(4 * SENSORS).copied().unwrap_or(0);
    for (d, f) in frame.fresh.iter_mut().enumerate() {
        *f = fresh & (1 << d) != 0;
    }
    let flags = r.get(4 * SENSORS + 1).copied().unwrap_or(0);
    let c = SENSORS + 1; // f32 index of the first command value
    let command = Command {
        enable: flags & 1 != 0,
        turn_compensation: flags & 2 != 0,
        jump: flags & 4 != 0,
        speed_m_s: v(c),
        yaw_rate_rad_s: v(c + 1),
        leg_length_m: v(c + 2),
        pitch_rad: v(c + 3),
        roll_rad: v(c + 4),
    };
    Record { frame, command, dt_s: v(c + 5), reset: flags & 8 != 0 }
}

/// Outputs of one step: six motor torques (N·m), then the telemetry vector.
pub const OUTPUTS: usize = 6 + Telemetry::LEN;

/// A fresh controller if the record starts a segment (the robot's boot: not a
/// control period, so the instruction count leaves it out).
pub fn begin(controller: &mut Controller, r: &Record) {
    if r.reset {
        *controller = Controller::default();
    }
}

/// One controller step of a record (after [`begin`]), flattened into
/// [`OUTPUTS`] values.
pub fn step(controller: &mut Controller, r: &Record) -> [f32; OUTPUTS] {
    let (ActuatorCommand { torque_nm }, tel) = controller.step(&r.frame, &r.command, r.dt_s);
    let mut out = [0.0f32; OUTPUTS];
    for (o, t) in out.iter_mut().zip(torque_nm) {
        *o = t;
    }
    if let Some(rest) = out.get_mut(6..) {
        tel.write_to(rest);
    }
    out
}
