//! Xiaomi CyberGear micromotor (hip joints A and E, CAN2, 1 Mbit/s, 29-bit
//! extended ids).
//!
//! Source: the CyberGear instruction manual §4 "Driver communication
//! protocol" (public English translation: `belovictor/cybergear-docs`,
//! `instructionmanual/instructionmanual.md`). The 29-bit id is
//!
//! | bits 28..24        | bits 23..8  | bits 7..0      |
//! |--------------------|-------------|----------------|
//! | communication type | data area 2 | target address |
//!
//! and the frames used here are:
//!
//! | type | name            | id bits 23..8                           | id bits 7..0 | data (big-endian u16s)                         |
//! |------|-----------------|-----------------------------------------|--------------|------------------------------------------------|
//! | 1    | motion control  | torque, 0..65535 ↔ −12..12 N·m          | motor id     | angle ±4π rad, speed ±30 rad/s, Kp 0..500, Kd 0..5 |
//! | 2    | feedback        | 23..22 mode, 21..16 faults, 15..8 motor | host id      | angle ±4π, speed ±30, torque ±12, temp °C × 10 |
//! | 3    | enable          | 15..8 host id                           | motor id     | zeros                                          |
//! | 4    | stop            | 15..8 host id                           | motor id     | byte 0 = 1: also clear faults                  |
//! | 6    | set mech. zero  | 15..8 host id                           | motor id     | byte 0 = 1                                     |
//!
//! Quantisation: `x ∈ [min, max] ↔ round((x − min)/(max − min)·65535)`. The
//! manual's C sample truncates instead of rounding and uses ±12.5 rad for the
//! angle where its table says ±4π; this codec follows the table (±4π) and
//! rounds, so 0 N·m is `0x8000` — the id `0x0180_007F` that a public Rust
//! CyberGear driver's test expects for "torque 0 to motor 0x7F".
//!
//! Encoders reject out-of-range inputs ([`FrameError::OutOfRange`]); use
//! [`MotionCommand::clamped`] to saturate explicitly.

use super::{check_field, check_range, dequantize_u16, quantize_u16, CanFrame, CanId, FrameError};
use core::f32::consts::PI;

/// Angle range of the motion-control and feedback frames: ±4π rad.
pub const ANGLE_MAX_RAD: f32 = 4.0 * PI;
/// Speed range: ±30 rad/s.
pub const SPEED_MAX_RAD_S: f32 = 30.0;
/// Torque range: ±12 N·m.
pub const TORQUE_MAX_NM: f32 = 12.0;
/// Position gain range: 0..500 (N·m/rad).
pub const KP_MAX_NM_PER_RAD: f32 = 500.0;
/// Damping gain range: 0..5 (N·m·s/rad).
pub const KD_MAX_NM_S_PER_RAD: f32 = 5.0;
/// Largest feedback temperature accepted (°C); anything hotter is a corrupt
/// frame (the motor's own over-temperature fault is at 80 °C).
pub const TEMPERATURE_MAX_C: f32 = 200.0;
/// Largest motor CAN id (the factory default is 0x7F).
pub const MAX_MOTOR_ID: u8 = 0x7F;
/// Factory-default motor CAN id.
pub const DEFAULT_MOTOR_ID: u8 = 0x7F;

/// Communication type, id bits 28..24.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum CommType {
    /// 0: get device id.
    GetDeviceId = 0,
    /// 1: motion-control command (torque + PD target).
    MotionControl = 1,
    /// 2: feedback from the motor.
    Feedback = 2,
    /// 3: enable (start running).
    Enable = 3,
    /// 4: stop, optionally clearing faults.
    Stop = 4,
    /// 6: set the current position as mechanical zero (lost on power-off).
    SetMechanicalZero = 6,
}

impl CommType {
    /// The type for a raw 5-bit value, if this codec knows it.
    pub fn from_raw(raw: u8) -> Option<Self> {
        match raw {
            0 => Some(CommType::GetDeviceId),
            1 => Some(CommType::MotionControl),
            2 => Some(CommType::Feedback),
            3 => Some(CommType::Enable),
            4 => Some(CommType::Stop),
            6 => Some(CommType::SetMechanicalZero),
            _ => None,
        }
    }
}

/// The three fields of a CyberGear 29-bit id.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CyberGearId {
    /// Communication type, 0..=31 (bits 28..24).
    pub comm_type: u8,
    /// Data area 2 (bits 23..8): torque for type 1, host id (low byte) for
    /// types 3/4/6, status + motor id for type 2.
    pub data: u16,
    /// Target address (bits 7..0): motor id, or host id in feedback.
    pub target: u8,
}

impl CyberGearId {
    /// Packs into an extended CAN id; `comm_type` must fit 5 bits.
    pub fn to_can_id(&self) -> Result<CanId, FrameError> {
        check_field("cybergear comm_type", i32::from(self.comm_type), 0, 31)?;
        Ok(CanId::Extended((u32::from(self.comm_type) << 24) | (u32::from(self.data) << 8) | u32::from(self.target)))
    }

    /// Splits a CAN id; it must be a valid extended id.
    pub fn from_can_id(id: CanId) -> Result<Self, FrameError> {
        match id {
            CanId::Extended(raw) if raw <= super::can::MAX_EXTENDED_ID => Ok(CyberGearId {
                comm_type: ((raw >> 24) & 0x1F) as u8,
                data: ((raw >> 8) & 0xFFFF) as u16,
                target: (raw & 0xFF) as u8,
            }),
            CanId::Extended(raw) => Err(FrameError::Id { frame: "cybergear", id: raw }),
            CanId::Standard(_) => Err(FrameError::IdKind { frame: "cybergear", expected_extended: true }),
        }
    }
}

/// Type 1 motion-control command: the motor applies
/// `τ = torque + kp·(angle − θ) + kd·(speed − ω)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionCommand {
    /// Target motor CAN id, 0..=0x7F.
    pub motor_id: u8,
    /// Feed-forward torque (N·m), ±12.
    pub torque_nm: f32,
    /// Target angle (rad), ±4π.
    pub angle_rad: f32,
    /// Target speed (rad/s), ±30.
    pub speed_rad_s: f32,
    /// Position gain (N·m/rad), 0..500.
    pub kp_nm_per_rad: f32,
    /// Damping gain (N·m·s/rad), 0..5.
    pub kd_nm_s_per_rad: f32,
}

impl MotionCommand {
    /// A pure-torque command (kp = kd = 0), the one the balance controller
    /// sends.
    pub fn torque(motor_id: u8, torque_nm: f32) -> Self {
        MotionCommand {
            motor_id,
            torque_nm,
            angle_rad: 0.0,
            speed_rad_s: 0.0,
            kp_nm_per_rad: 0.0,
            kd_nm_s_per_rad: 0.0,
        }
    }

    /// The command saturated into the encodable ranges, and whether anything
    /// was changed. If any field is NaN/±inf the result is a limp command
    /// (all zero: no torque, no gains) and the flag is set.
    pub fn clamped(&self) -> (Self, bool) {
        let fields = [self.torque_nm, self.angle_rad, self.speed_rad_s, self.kp_nm_per_rad, self.kd_nm_s_per_rad];
        if fields.iter().any(|x| !x.is_finite()) {
            return (MotionCommand::torque(self.motor_id, 0.0), true);
        }
        let out = MotionCommand {
            motor_id: self.motor_id,
            torque_nm: self.torque_nm.clamp(-TORQUE_MAX_NM, TORQUE_MAX_NM),
            angle_rad: self.angle_rad.clamp(-ANGLE_MAX_RAD, ANGLE_MAX_RAD),
            speed_rad_s: self.speed_rad_s.clamp(-SPEED_MAX_RAD_S, SPEED_MAX_RAD_S),
            kp_nm_per_rad: self.kp_nm_per_rad.clamp(0.0, KP_MAX_NM_PER_RAD),
            kd_nm_s_per_rad: self.kd_nm_s_per_rad.clamp(0.0, KD_MAX_NM_S_PER_RAD),
        };
        let changed = out != *self;
        (out, changed)
    }
}

/// A host → motor command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CyberGearCommand {
    /// Type 1.
    Motion(MotionCommand),
    /// Type 3: start running.
    Enable {
        /// Host (controller) CAN id.
        host_id: u8,
        /// Motor CAN id, 0..=0x7F.
        motor_id: u8,
    },
    /// Type 4: stop running; with `clear_fault` also clears latched faults.
    Stop {
        /// Host CAN id.
        host_id: u8,
        /// Motor CAN id, 0..=0x7F.
        motor_id: u8,
        /// Data byte 0 = 1: clear faults.
        clear_fault: bool,
    },
    /// Type 6: the current position becomes the mechanical zero.
    SetMechanicalZero {
        /// Host CAN id.
        host_id: u8,
        /// Motor CAN id, 0..=0x7F.
        motor_id: u8,
    },
}

impl CyberGearCommand {
    /// Target motor id.
    pub fn motor_id(&self) -> u8 {
        match *self {
            CyberGearCommand::Motion(m) => m.motor_id,
            CyberGearCommand::Enable { motor_id, .. }
            | CyberGearCommand::Stop { motor_id, .. }
            | CyberGearCommand::SetMechanicalZero { motor_id, .. } => motor_id,
        }
    }
}

/// Motor state reported in feedback id bits 23..22.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum MotorMode {
    /// 0: reset (not running).
    Reset = 0,
    /// 1: calibrating.
    Calibration = 1,
    /// 2: running.
    Run = 2,
}

impl MotorMode {
    /// Short name for logs.
    pub fn name(&self) -> &'static str {
        match self {
            MotorMode::Reset => "reset",
            MotorMode::Calibration => "calibration",
            MotorMode::Run => "run",
        }
    }
}

/// Fault bits of the feedback id (bits 21..16), 1 = fault present.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FaultFlags {
    /// The six bits, bit 0 = id bit 16.
    pub bits: u8,
}

impl FaultFlags {
    /// Id bit 16: under-voltage.
    pub const UNDER_VOLTAGE: u8 = 1 << 0;
    /// Id bit 17: over-current.
    pub const OVER_CURRENT: u8 = 1 << 1;
    /// Id bit 18: over-temperature.
    pub const OVER_TEMPERATURE: u8 = 1 << 2;
    /// Id bit 19: magnetic encoder fault.
    pub const MAGNETIC_ENCODER: u8 = 1 << 3;
    /// Id bit 20: HALL encoder fault.
    pub const HALL_ENCODER: u8 = 1 << 4;
    /// Id bit 21: not calibrated.
    pub const NOT_CALIBRATED: u8 = 1 << 5;

    /// `true` if any fault bit is set.
    pub fn any(&self) -> bool {
        self.bits & 0x3F != 0
    }

    /// `true` if the given flag (one of the constants) is set.
    pub fn has(&self, flag: u8) -> bool {
        self.bits & flag != 0
    }
}

/// Type 2 feedback, motor → host.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CyberGearFeedback {
    /// Motor CAN id (id bits 15..8).
    pub motor_id: u8,
    /// Host CAN id (id bits 7..0).
    pub host_id: u8,
    /// Motor state.
    pub mode: MotorMode,
    /// Latched faults.
    pub faults: FaultFlags,
    /// Output-shaft angle (rad), ±4π, from the motor's mechanical zero.
    pub angle_rad: f32,
    /// Output-shaft speed (rad/s), ±30.
    pub speed_rad_s: f32,
    /// Output torque (N·m), ±12.
    pub torque_nm: f32,
    /// Winding temperature (°C), 0.1 °C resolution.
    pub temperature_c: f32,
}

impl CyberGearFeedback {
    /// The shaft reading in the motor's own frame, as the controller gets it (the firmware
    /// and the SIL plant's codec bus alike).
    pub fn motor_feedback(&self) -> crate::controller::MotorFeedback {
        crate::controller::MotorFeedback {
            angle_rad: self.angle_rad,
            velocity_rad_s: self.speed_rad_s,
            torque_nm: self.torque_nm,
        }
    }
}

fn check_motor_id(motor_id: u8) -> Result<(), FrameError> {
    check_field("cybergear motor_id", i32::from(motor_id), 0, i32::from(MAX_MOTOR_ID))
}

fn be(hi: u8, lo: u8) -> u16 {
    u16::from_be_bytes([hi, lo])
}

/// Encodes a host → motor command.
pub fn encode_command(cmd: &CyberGearCommand) -> Result<CanFrame, FrameError> {
    check_motor_id(cmd.motor_id())?;
    let (id, data) = match *cmd {
        CyberGearCommand::Motion(m) => {
            let torque = check_range("torque_nm", m.torque_nm, -TORQUE_MAX_NM, TORQUE_MAX_NM)?;
            let angle = check_range("angle_rad", m.angle_rad, -ANGLE_MAX_RAD, ANGLE_MAX_RAD)?;
            let speed = check_range("speed_rad_s", m.speed_rad_s, -SPEED_MAX_RAD_S, SPEED_MAX_RAD_S)?;
            let kp = check_range("kp_nm_per_rad", m.kp_nm_per_rad, 0.0, KP_MAX_NM_PER_RAD)?;
            let kd = check_range("kd_nm_s_per_rad", m.kd_nm_s_per_rad, 0.0, KD_MAX_NM_S_PER_RAD)?;
            let [a0, a1] = quantize_u16(angle, -ANGLE_MAX_RAD, ANGLE_MAX_RAD).to_be_bytes();
            let [s0, s1] = quantize_u16(speed, -SPEED_MAX_RAD_S, SPEED_MAX_RAD_S).to_be_bytes();
            let [p0, p1] = quantize_u16(kp, 0.0, KP_MAX_NM_PER_RAD).to_be_bytes();
            let [d0, d1] = quantize_u16(kd, 0.0, KD_MAX_NM_S_PER_RAD).to_be_bytes();
            let id = CyberGearId {
                comm_type: CommType::MotionControl as u8,
                data: quantize_u16(torque, -TORQUE_MAX_NM, TORQUE_MAX_NM),
                target: m.motor_id,
            };
            (id, [a0, a1, s0, s1, p0, p1, d0, d1])
        }
        CyberGearCommand::Enable { host_id, motor_id } => {
            (CyberGearId { comm_type: CommType::Enable as u8, data: u16::from(host_id), target: motor_id }, [0; 8])
        }
        CyberGearCommand::Stop { host_id, motor_id, clear_fault } => (
            CyberGearId { comm_type: CommType::Stop as u8, data: u16::from(host_id), target: motor_id },
            [u8::from(clear_fault), 0, 0, 0, 0, 0, 0, 0],
        ),
        CyberGearCommand::SetMechanicalZero { host_id, motor_id } => (
            CyberGearId { comm_type: CommType::SetMechanicalZero as u8, data: u16::from(host_id), target: motor_id },
            [1, 0, 0, 0, 0, 0, 0, 0],
        ),
    };
    CanFrame::with_data(id.to_can_id()?, data)
}

/// Decodes a host → motor command (what the SIL plant receives).
///
/// Rejects: non-extended or invalid ids, `len` ≠ 8, communication types
/// other than 1/3/4/6, motor ids > 0x7F, a host id wider than 8 bits in
/// types 3/4/6, and data bytes other than the manual's (zeros; byte 0 ∈ {0, 1}
/// for stop; byte 0 = 1 for set-zero).
pub fn decode_command(frame: &CanFrame) -> Result<CyberGearCommand, FrameError> {
    let id = CyberGearId::from_can_id(frame.id)?;
    let data = frame.data8("cybergear command")?;
    check_motor_id(id.target)?;
    let motor_id = id.target;
    let host_id = || -> Result<u8, FrameError> {
        check_field("cybergear host_id", i32::from(id.data), 0, 0xFF)?;
        Ok((id.data & 0xFF) as u8)
    };
    let [b0, b1, b2, b3, b4, b5, b6, b7] = data;
    let rest_zero = |field: &'static str| -> Result<(), FrameError> {
        for b in [b1, b2, b3, b4, b5, b6, b7] {
            check_field(field, i32::from(b), 0, 0)?;
        }
        Ok(())
    };
    match CommType::from_raw(id.comm_type) {
        Some(CommType::MotionControl) => Ok(CyberGearCommand::Motion(MotionCommand {
            motor_id,
            torque_nm: dequantize_u16(id.data, -TORQUE_MAX_NM, TORQUE_MAX_NM),
            angle_rad: dequantize_u16(be(b0, b1), -ANGLE_MAX_RAD, ANGLE_MAX_RAD),
            speed_rad_s: dequantize_u16(be(b2, b3), -SPEED_MAX_RAD_S, SPEED_MAX_RAD_S),
            kp_nm_per_rad: dequantize_u16(be(b4, b5), 0.0, KP_MAX_NM_PER_RAD),
            kd_nm_s_per_rad: dequantize_u16(be(b6, b7), 0.0, KD_MAX_NM_S_PER_RAD),
        })),
        Some(CommType::Enable) => {
            let host_id = host_id()?;
            check_field("cybergear enable data", i32::from(b0), 0, 0)?;
            rest_zero("cybergear enable data")?;
            Ok(CyberGearCommand::Enable { host_id, motor_id })
        }
        Some(CommType::Stop) => {
            let host_id = host_id()?;
            check_field("cybergear stop byte0", i32::from(b0), 0, 1)?;
            rest_zero("cybergear stop data")?;
            Ok(CyberGearCommand::Stop { host_id, motor_id, clear_fault: b0 == 1 })
        }
        Some(CommType::SetMechanicalZero) => {
            let host_id = host_id()?;
            check_field("cybergear set_zero byte0", i32::from(b0), 1, 1)?;
            rest_zero("cybergear set_zero data")?;
            Ok(CyberGearCommand::SetMechanicalZero { host_id, motor_id })
        }
        Some(CommType::GetDeviceId) | Some(CommType::Feedback) | None => Err(FrameError::FieldOutOfRange {
            field: "cybergear command comm_type",
            value: i32::from(id.comm_type),
            min: 1,
            max: 6,
        }),
    }
}

/// Encodes motor → host feedback (what the SIL plant sends).
pub fn encode_feedback(fb: &CyberGearFeedback) -> Result<CanFrame, FrameError> {
    check_motor_id(fb.motor_id)?;
    check_field("cybergear faults", i32::from(fb.faults.bits), 0, 0x3F)?;
    let angle = check_range("angle_rad", fb.angle_rad, -ANGLE_MAX_RAD, ANGLE_MAX_RAD)?;
    let speed = check_range("speed_rad_s", fb.speed_rad_s, -SPEED_MAX_RAD_S, SPEED_MAX_RAD_S)?;
    let torque = check_range("torque_nm", fb.torque_nm, -TORQUE_MAX_NM, TORQUE_MAX_NM)?;
    let temp = check_range("temperature_c", fb.temperature_c, 0.0, TEMPERATURE_MAX_C)?;
    let data2 = (u16::from(fb.mode as u8) << 14) | (u16::from(fb.faults.bits) << 8) | u16::from(fb.motor_id);
    let id = CyberGearId { comm_type: CommType::Feedback as u8, data: data2, target: fb.host_id };
    let [a0, a1] = quantize_u16(angle, -ANGLE_MAX_RAD, ANGLE_MAX_RAD).to_be_bytes();
    let [s0, s1] = quantize_u16(speed, -SPEED_MAX_RAD_S, SPEED_MAX_RAD_S).to_be_bytes();
    let [t0, t1] = quantize_u16(torque, -TORQUE_MAX_NM, TORQUE_MAX_NM).to_be_bytes();
    // temp in [0, 200] -> raw in [0, 2000].
    let [k0, k1] = (libm::roundf(temp * 10.0) as u16).to_be_bytes();
    CanFrame::with_data(id.to_can_id()?, [a0, a1, s0, s1, t0, t1, k0, k1])
}

/// Decodes motor → host feedback.
///
/// Rejects: non-extended or invalid ids, communication type ≠ 2, `len` ≠ 8,
/// mode 3 (undefined), motor id > 0x7F, temperature above 200 °C.
pub fn decode_feedback(frame: &CanFrame) -> Result<CyberGearFeedback, FrameError> {
    let id = CyberGearId::from_can_id(frame.id)?;
    check_field("cybergear feedback comm_type", i32::from(id.comm_type), 2, 2)?;
    let [b0, b1, b2, b3, b4, b5, b6, b7] = frame.data8("cybergear feedback")?;
    let mode_raw = (id.data >> 14) as u8;
    let mode = match mode_raw {
        0 => MotorMode::Reset,
        1 => MotorMode::Calibration,
        2 => MotorMode::Run,
        _ => {
            return Err(FrameError::FieldOutOfRange {
                field: "cybergear mode",
                value: i32::from(mode_raw),
                min: 0,
                max: 2,
            })
        }
    };
    let motor_id = (id.data & 0xFF) as u8;
    check_motor_id(motor_id)?;
    let temp_raw = be(b6, b7);
    check_field("cybergear temperature_raw", i32::from(temp_raw), 0, 2000)?;
    Ok(CyberGearFeedback {
        motor_id,
        host_id: id.target,
        mode,
        faults: FaultFlags { bits: ((id.data >> 8) & 0x3F) as u8 },
        angle_rad: dequantize_u16(be(b0, b1), -ANGLE_MAX_RAD, ANGLE_MAX_RAD),
        speed_rad_s: dequantize_u16(be(b2, b3), -SPEED_MAX_RAD_S, SPEED_MAX_RAD_S),
        torque_nm: dequantize_u16(be(b4, b5), -TORQUE_MAX_NM, TORQUE_MAX_NM),
        temperature_c: f32::from(temp_raw) / 10.0,
    })
}

#[cfg(test)]
#[path = "cybergear_tests.rs"]
mod tests;
