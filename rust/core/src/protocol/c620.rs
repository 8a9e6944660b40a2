//! DJI C620 ESC driving an M3508 wheel motor (CAN1, 1 Mbit/s, 11-bit ids).
//!
//! Source: DJI C620 user guide, CAN section, as used by DJI's own examples
//! (`RoboMaster/Development-Board-C-Examples`,
//! `17.chassis_task/application/CAN_receive.c`: `CAN_cmd_chassis` and
//! `get_motor_measure`):
//!
//! - command, id `0x200` for ESCs 1–4 and `0x1FF` for ESCs 5–8: four
//!   big-endian `i16` current set-points, `−16384..=16384 ↔ −20..=20 A`,
//!   ESC n (or n + 4) in bytes `2(n−1)..2n`;
//! - feedback, id `0x200 + n` for ESC n = 1..=8, about 1 kHz: bytes 0–1 rotor
//!   angle `0..=8191` per turn (u16 BE), 2–3 rotor speed in rpm (i16 BE),
//!   4–5 actual torque current (i16 BE, same scale as the command), 6 motor
//!   temperature (°C, u8), 7 reserved.
//!
//! The rotor turns [`M3508_GEAR_RATIO`] times per output turn; the output
//! torque is about [`M3508_TORQUE_CONSTANT_NM_PER_A`] × current (DJI M3508
//! spec sheet: 0.3 N·m/A, reduction 3591/187).

use super::{check_field, check_range, CanFrame, CanId, FrameError};
use core::f32::consts::PI;

/// Command id for ESCs 1–4.
pub const COMMAND_ID_ESC_1_TO_4: u16 = 0x200;
/// Command id for ESCs 5–8.
pub const COMMAND_ID_ESC_5_TO_8: u16 = 0x1FF;
/// Feedback id of ESC n is `FEEDBACK_ID_BASE + n`, n = 1..=8.
pub const FEEDBACK_ID_BASE: u16 = 0x200;
/// Largest current set-point or reading (A).
pub const CURRENT_MAX_A: f32 = 20.0;
/// Raw value of [`CURRENT_MAX_A`].
pub const CURRENT_MAX_RAW: i16 = 16384;
/// Raw counts per A: 16384 / 20.
pub const CURRENT_RAW_PER_A: f32 = 16384.0 / 20.0;
/// Rotor encoder counts per rotor turn (angle is 0..=8191).
pub const ANGLE_COUNTS_PER_TURN: u16 = 8192;
/// M3508 gearbox reduction, rotor turns per output turn (3591/187 ≈ 19.2).
pub const M3508_GEAR_RATIO: f32 = 3591.0 / 187.0;
/// M3508 output torque per A of torque current (N·m/A).
pub const M3508_TORQUE_CONSTANT_NM_PER_A: f32 = 0.3;
/// Largest rotor speed the feedback can carry: 32767 rpm in rad/s.
pub const ROTOR_SPEED_MAX_RAD_S: f32 = 32767.0 * RPM_TO_RAD_S;

const RPM_TO_RAD_S: f32 = 2.0 * PI / 60.0;
const COUNTS_TO_RAD: f32 = 2.0 * PI / 8192.0;

/// Which four ESCs a command frame addresses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EscGroup {
    /// ESCs 1–4, id 0x200.
    Esc1To4,
    /// ESCs 5–8, id 0x1FF.
    Esc5To8,
}

impl EscGroup {
    /// The command frame's id.
    pub fn command_id(&self) -> u16 {
        match self {
            EscGroup::Esc1To4 => COMMAND_ID_ESC_1_TO_4,
            EscGroup::Esc5To8 => COMMAND_ID_ESC_5_TO_8,
        }
    }

    /// The group and slot (0..=3) of ESC `esc_id` (1..=8).
    pub fn of_esc(esc_id: u8) -> Result<(EscGroup, usize), FrameError> {
        check_field("c620 esc_id", i32::from(esc_id), 1, 8)?;
        if esc_id <= 4 {
            Ok((EscGroup::Esc1To4, usize::from(esc_id - 1)))
        } else {
            Ok((EscGroup::Esc5To8, usize::from(esc_id - 5)))
        }
    }
}

/// One command frame: torque-current set-points of four ESCs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct C620Command {
    /// Which four ESCs.
    pub group: EscGroup,
    /// Current set-point of each ESC of the group (A), ±20; slot 0 is ESC 1
    /// (or 5).
    pub current_a: [f32; 4],
}

impl C620Command {
    /// All four currents zero.
    pub const fn zero(group: EscGroup) -> Self {
        C620Command { group, current_a: [0.0; 4] }
    }
}

/// One feedback frame of one ESC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct C620Feedback {
    /// ESC id, 1..=8 (feedback id − 0x200).
    pub esc_id: u8,
    /// Rotor angle within one rotor turn (rad), [0, 2π), 2π/8192 resolution.
    pub rotor_angle_rad: f32,
    /// Rotor speed (rad/s), 1 rpm resolution; divide by
    /// [`M3508_GEAR_RATIO`] for the output shaft.
    pub rotor_speed_rad_s: f32,
    /// Actual torque current (A), ±20.
    pub current_a: f32,
    /// Motor temperature (°C).
    pub temperature_c: u8,
}

impl C620Feedback {
    /// The M3508 output shaft's reading in the motor's own frame, as the controller gets it:
    /// speed = rotor speed ÷ 3591/187, torque = torque current × 0.3 N·m/A; the angle is the
    /// multi-turn output angle of a [`WheelOdometer`] fed with these frames. Used by the
    /// firmware and by the SIL plant's codec bus alike.
    pub fn motor_feedback(&self, output_angle_rad: f32) -> crate::controller::MotorFeedback {
        crate::controller::MotorFeedback {
            angle_rad: output_angle_rad,
            velocity_rad_s: self.rotor_speed_rad_s / M3508_GEAR_RATIO,
            torque_nm: self.current_a * M3508_TORQUE_CONSTANT_NM_PER_A,
        }
    }
}

fn current_raw(name: &'static str, current_a: f32) -> Result<i16, FrameError> {
    let a = check_range(name, current_a, -CURRENT_MAX_A, CURRENT_MAX_A)?;
    // |a| <= 20 -> |raw| <= 16384; `as` saturates anyway.
    Ok(libm::roundf(a * CURRENT_RAW_PER_A) as i16)
}

fn check_current_raw(field: &'static str, raw: i16) -> Result<f32, FrameError> {
    check_field(field, i32::from(raw), -i32::from(CURRENT_MAX_RAW), i32::from(CURRENT_MAX_RAW))?;
    Ok(f32::from(raw) / CURRENT_RAW_PER_A)
}

fn standard_id(frame: &CanFrame, name: &'static str) -> Result<u16, FrameError> {
    frame.validate(name)?;
    match frame.id {
        CanId::Standard(id) => Ok(id),
        CanId::Extended(_) => Err(FrameError::IdKind { frame: name, expected_extended: false }),
    }
}

/// Encodes a command frame.
pub fn encode_command(cmd: &C620Command) -> Result<CanFrame, FrameError> {
    let [c0, c1, c2, c3] = cmd.current_a;
    let [a0, a1] = current_raw("current_a[0]", c0)?.to_be_bytes();
    let [b0, b1] = current_raw("current_a[1]", c1)?.to_be_bytes();
    let [d0, d1] = current_raw("current_a[2]", c2)?.to_be_bytes();
    let [e0, e1] = current_raw("current_a[3]", c3)?.to_be_bytes();
    CanFrame::with_data(CanId::Standard(cmd.group.command_id()), [a0, a1, b0, b1, d0, d1, e0, e1])
}

/// Decodes a command frame (what the SIL plant receives).
///
/// Rejects: extended ids, ids other than 0x200/0x1FF, `len` ≠ 8, a current
/// outside ±16384.
pub fn decode_command(frame: &CanFrame) -> Result<C620Command, FrameError> {
    let id = standard_id(frame, "c620 command")?;
    let group = match id {
        COMMAND_ID_ESC_1_TO_4 => EscGroup::Esc1To4,
        COMMAND_ID_ESC_5_TO_8 => EscGroup::Esc5To8,
        _ => return Err(FrameError::Id { frame: "c620 command", id: u32::from(id) }),
    };
    let [a0, a1, b0, b1, d0, d1, e0, e1] = frame.data8("c620 command")?;
    Ok(C620Command {
        group,
        current_a: [
            check_current_raw("c620 command current[0]", i16::from_be_bytes([a0, a1]))?,
            check_current_raw("c620 command current[1]", i16::from_be_bytes([b0, b1]))?,
            check_current_raw("c620 command current[2]", i16::from_be_bytes([d0, d1]))?,
            check_current_raw("c620 command current[3]", i16::from_be_bytes([e0, e1]))?,
        ],
    })
}

/// Encodes a feedback frame (what the SIL plant sends). Any finite rotor
/// angle is accepted and wrapped into one turn (a multi-turn plant angle is
/// the same rotor position); speed and current are range-checked.
pub fn encode_feedback(fb: &C620Feedback) -> Result<CanFrame, FrameError> {
    check_field("c620 esc_id", i32::from(fb.esc_id), 1, 8)?;
    let angle = check_range("rotor_angle_rad", fb.rotor_angle_rad, f32::MIN, f32::MAX)?;
    let turns = angle / (2.0 * PI);
    let frac = turns - libm::floorf(turns); // [0, 1]
    let counts = (libm::roundf(frac * 8192.0) as u32 % 8192) as u16;
    let speed = check_range("rotor_speed_rad_s", fb.rotor_speed_rad_s, -ROTOR_SPEED_MAX_RAD_S, ROTOR_SPEED_MAX_RAD_S)?;
    let rpm = libm::roundf(speed / RPM_TO_RAD_S).clamp(-32767.0, 32767.0) as i16;
    let [g0, g1] = counts.to_be_bytes();
    let [s0, s1] = rpm.to_be_bytes();
    let [c0, c1] = current_raw("current_a", fb.current_a)?.to_be_bytes();
    CanFrame::with_data(
        CanId::Standard(FEEDBACK_ID_BASE + u16::from(fb.esc_id)),
        [g0, g1, s0, s1, c0, c1, fb.temperature_c, 0],
    )
}

/// Decodes a feedback frame.
///
/// Rejects: extended ids, ids outside 0x201..=0x208, `len` ≠ 8, an angle
/// above 8191, a current outside ±16384. Byte 7 (reserved) is ignored.
pub fn decode_feedback(frame: &CanFrame) -> Result<C620Feedback, FrameError> {
    let id = standard_id(frame, "c620 feedback")?;
    if !(FEEDBACK_ID_BASE + 1..=FEEDBACK_ID_BASE + 8).contains(&id) {
        return Err(FrameError::Id { frame: "c620 feedback", id: u32::from(id) });
    }
    let [g0, g1, s0, s1, c0, c1, temperature_c, _reserved] = frame.data8("c620 feedback")?;
    let counts = u16::from_be_bytes([g0, g1]);
    check_field("c620 angle_raw", i32::from(counts), 0, 8191)?;
    Ok(C620Feedback {
        esc_id: (id - FEEDBACK_ID_BASE) as u8,
        rotor_angle_rad: f32::from(counts) * COUNTS_TO_RAD,
        rotor_speed_rad_s: f32::from(i16::from_be_bytes([s0, s1])) * RPM_TO_RAD_S,
        current_a: check_current_raw("c620 feedback current", i16::from_be_bytes([c0, c1]))?,
        temperature_c,
    })
}

/// Multi-turn output angle of an M3508 from the C620's single-turn rotor angle.
///
/// A feedback frame carries the rotor angle within one turn; the turns are
/// counted here. The plain unwrap (the change wrapped to ±π) miscounts as soon
/// as the rotor turns more than half a turn between two frames that are read:
/// at 500 Hz with one frame lost that is 7 500 rpm of rotor, 41 rad/s at the
/// wheel. This one picks the whole number of turns that brings the change
/// closest to the reported speed (mean of the two frames) × the time since the
/// last frame read, so it counts right while that prediction is off by less
/// than half a turn: through runs of lost frames at any speed the feedback
/// carries, as long as the speed does not change by more than
/// π / elapsed rad/s (rotor) between the frames.
///
/// The angle is kept as whole turns plus the last rotor angle, so it does not
/// accumulate rounding error, and starts at 0 with the first frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelOdometer {
    turns: i32,
    last_rotor_rad: f32,
    last_speed_rad_s: f32,
    since_last_s: f32,
    started: bool,
}

impl WheelOdometer {
    /// An odometer that has seen no frame (output 0 until the first).
    pub const fn new() -> Self {
        WheelOdometer { turns: 0, last_rotor_rad: 0.0, last_speed_rad_s: 0.0, since_last_s: 0.0, started: false }
    }

    /// One control period of `dt_s` s: `feedback` is this period's frame, or
    /// `None` when none arrived (the angle is held). Returns the output-shaft
    /// angle (rad) since the first frame. A non-finite or negative `dt_s`
    /// counts as 0 (the plain unwrap).
    pub fn update(&mut self, feedback: Option<&C620Feedback>, dt_s: f32) -> f32 {
        if dt_s.is_finite() && dt_s > 0.0 {
            self.since_last_s += dt_s;
        }
        let Some(fb) = feedback else {
            return self.output_rad();
        };
        let speed = if fb.rotor_speed_rad_s.is_finite() { fb.rotor_speed_rad_s } else { 0.0 };
        if self.started {
            let predicted = 0.5 * (self.last_speed_rad_s + speed) * self.since_last_s;
            let change = fb.rotor_angle_rad - self.last_rotor_rad; // (−2π, 2π)
            let k = libm::roundf((predicted - change) / (2.0 * PI));
            // `as` saturates; a count past ±2^31 turns (≈ 10^8 wheel turns) is out of reach
            self.turns = self.turns.saturating_add(if k.is_finite() { k as i32 } else { 0 });
        }
        self.started = true;
        self.last_rotor_rad = if fb.rotor_angle_rad.is_finite() { fb.rotor_angle_rad } else { 0.0 };
        self.last_speed_rad_s = speed;
        self.since_last_s = 0.0;
        self.output_rad()
    }

    /// Output-shaft angle (rad) since the first frame.
    pub fn output_rad(&self) -> f32 {
        (self.turns as f32 * (2.0 * PI) + self.last_rotor_rad) / M3508_GEAR_RATIO
    }

    /// Whole rotor turns counted since the first frame.
    pub fn rotor_turns(&self) -> i32 {
        self.turns
    }

    /// Back to no frame seen.
    pub fn reset(&mut self) {
        *self = WheelOdometer::new();
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn std_frame(id: u16, data: [u8; 8]) -> CanFrame {
        CanFrame { id: CanId::Standard(id), len: 8, data }
    }

    #[test]
    fn command_vectors() {
        // ±20 A is ±16384 = 0x4000 / 0xC000; 1 A = 819.2 -> 819 = 0x0333.
        let cmd = C620Command { group: EscGroup::Esc1To4, current_a: [20.0, -20.0, 1.0, 0.0] };
        let f = encode_command(&cmd).unwrap();
        assert_eq!(f.id, CanId::Standard(0x200));
        assert_eq!(f.data, [0x40, 0x00, 0xC0, 0x00, 0x03, 0x33, 0x00, 0x00]);
        let f = encode_command(&C620Command { group: EscGroup::Esc5To8, current_a: [0.0, 0.0, 0.0, -1.0] }).unwrap();
        assert_eq!(f.id, CanId::Standard(0x1FF));
        assert_eq!(f.data, [0, 0, 0, 0, 0, 0, 0xFC, 0xCD]); // -819 = 0xFCCD
    }

    #[test]
    fn feedback_vector() {
        // angle 4096 (half a turn), 1000 rpm, -2 A (-1638.4 -> -1638 = 0xF99A), 35 °C.
        let f = std_frame(0x202, [0x10, 0x00, 0x03, 0xE8, 0xF9, 0x9A, 35, 0]);
        let fb = decode_feedback(&f).unwrap();
        assert_eq!(fb.esc_id, 2);
        assert!((fb.rotor_angle_rad - PI).abs() < 1e-6);
        assert!((fb.rotor_speed_rad_s - 1000.0 * 2.0 * PI / 60.0).abs() < 1e-3);
        assert!((fb.current_a + 1638.0 / 819.2).abs() < 1e-6);
        assert_eq!(fb.temperature_c, 35);
        assert_eq!(encode_feedback(&fb).unwrap(), f);
    }

    #[test]
    fn esc_groups() {
        assert_eq!(EscGroup::of_esc(1).unwrap(), (EscGroup::Esc1To4, 0));
        assert_eq!(EscGroup::of_esc(8).unwrap(), (EscGroup::Esc5To8, 3));
        assert!(EscGroup::of_esc(0).is_err());
        assert!(EscGroup::of_esc(9).is_err());
    }

    #[test]
    fn rejections() {
        let cmd = C620Command { group: EscGroup::Esc1To4, current_a: [20.5, 0.0, 0.0, 0.0] };
        assert_eq!(
            encode_command(&cmd),
            Err(FrameError::OutOfRange { name: "current_a[0]", value: 20.5, min: -20.0, max: 20.0 })
        );
        let cmd = C620Command { group: EscGroup::Esc1To4, current_a: [0.0, 0.0, f32::NAN, 0.0] };
        assert!(matches!(encode_command(&cmd), Err(FrameError::NonFinite { name: "current_a[2]", .. })));
        // 16385 in a command
        assert!(matches!(
            decode_command(&std_frame(0x200, [0x40, 0x01, 0, 0, 0, 0, 0, 0])),
            Err(FrameError::FieldOutOfRange { value: 16385, .. })
        ));
        assert!(decode_command(&std_frame(0x201, [0; 8])).is_err());
        assert!(decode_command(&CanFrame { id: CanId::Extended(0x200), len: 8, data: [0; 8] }).is_err());
        // feedback: angle 8192, ids 0x200/0x209, short frame, current -16385
        assert!(decode_feedback(&std_frame(0x201, [0x20, 0x00, 0, 0, 0, 0, 0, 0])).is_err());
        assert!(decode_feedback(&std_frame(0x200, [0; 8])).is_err());
        assert!(decode_feedback(&std_frame(0x209, [0; 8])).is_err());
        assert!(decode_feedback(&CanFrame { len: 7, ..std_frame(0x201, [0; 8]) }).is_err());
        assert!(decode_feedback(&std_frame(0x201, [0, 0, 0, 0, 0xBF, 0xFF, 0, 0])).is_err());
        assert!(encode_feedback(&C620Feedback {
            esc_id: 9,
            rotor_angle_rad: 0.0,
            rotor_speed_rad_s: 0.0,
            current_a: 0.0,
            temperature_c: 0
        })
        .is_err());
    }

    #[test]
    fn feedback_angle_wraps() {
        let fb = |rotor_angle_rad| C620Feedback {
            esc_id: 1,
            rotor_angle_rad,
            rotor_speed_rad_s: 0.0,
            current_a: 0.0,
            temperature_c: 20,
        };
        let d = |a| decode_feedback(&encode_feedback(&fb(a)).unwrap()).unwrap().rotor_angle_rad;
        assert!((d(2.0 * PI + 1.0) - 1.0).abs() < 1e-3);
        assert!((d(-1.0) - (2.0 * PI - 1.0)).abs() < 1e-3);
        assert!(d(2.0 * PI - 1e-5) < 1e-3); // rounds up to a full turn = 0
        assert!(encode_feedback(&fb(f32::INFINITY)).is_err());
    }

    fn fb_at(rotor_rad: f64, speed_rad_s: f32) -> C620Feedback {
        // the rotor angle as the ESC reports it: whole counts within one turn
        let turn = 2.0 * core::f64::consts::PI;
        let frac = rotor_rad.rem_euclid(turn) / turn;
        let counts = (frac * 8192.0).floor() as u32 % 8192;
        C620Feedback {
            esc_id: 1,
            rotor_angle_rad: counts as f32 * COUNTS_TO_RAD,
            rotor_speed_rad_s: speed_rad_s,
            current_a: 0.0,
            temperature_c: 25,
        }
    }

    /// Drives a rotor at `speed` for `periods`, losing every frame for which `lost(k)`;
    /// returns (true output angle, odometer output).
    fn drive(speed_rad_s: f64, periods: usize, lost: impl Fn(usize) -> bool) -> (f64, f32) {
        let dt = 0.002;
        let mut odo = WheelOdometer::new();
        let start = 1.234;
        let first = fb_at(start, speed_rad_s as f32);
        odo.update(Some(&first), dt as f32);
        let offset = f64::from(odo.output_rad());
        let mut out = 0.0;
        for k in 1..=periods {
            let rotor = start + speed_rad_s * dt * k as f64;
            let fb = fb_at(rotor, speed_rad_s as f32);
            out = odo.update(if lost(k) { None } else { Some(&fb) }, dt as f32);
        }
        let truth = speed_rad_s * dt * periods as f64 / f64::from(M3508_GEAR_RATIO);
        (truth, out - offset as f32)
    }

    #[test]
    fn odometer_counts_turns_without_loss() {
        for speed in [0.0, 50.0, -300.0, 900.0] {
            let (truth, got) = drive(speed, 1000, |_| false);
            assert!((truth - f64::from(got)).abs() < 2e-3, "speed {speed}: {truth} vs {got}");
        }
    }

    #[test]
    fn odometer_survives_lost_frames_where_the_plain_unwrap_miscounts() {
        // 900 rad/s rotor (47 rad/s wheel): 1.8 rad per period, so one lost frame
        // makes a 3.6 rad step the plain ±π unwrap takes the wrong way
        let lose_runs = |k: usize| k % 7 == 3 || k % 7 == 4 || k % 11 == 0;
        let (truth, got) = drive(900.0, 1000, lose_runs);
        assert!((truth - f64::from(got)).abs() < 2e-3, "{truth} vs {got}");
        let (truth, got) = drive(-900.0, 1000, lose_runs);
        assert!((truth - f64::from(got)).abs() < 2e-3, "{truth} vs {got}");
        // the same frames through the plain unwrap lose whole turns
        let (mut last, mut plain) = (fb_at(1.234, 0.0).rotor_angle_rad, 0.0f64);
        for k in (1..=1000).filter(|&k| !lose_runs(k)) {
            let now = fb_at(1.234 + 900.0 * 0.002 * k as f64, 0.0).rotor_angle_rad;
            let d = now - last;
            let d = if d > PI {
                d - 2.0 * PI
            } else if d < -PI {
                d + 2.0 * PI
            } else {
                d
            };
            plain += f64::from(d) / f64::from(M3508_GEAR_RATIO);
            last = now;
        }
        let (truth, _) = drive(900.0, 1000, lose_runs);
        assert!((truth - plain).abs() > 1.0, "the plain unwrap should miscount here: {truth} vs {plain}");
    }

    #[test]
    fn odometer_holds_without_frames_and_starts_at_zero() {
        let mut odo = WheelOdometer::new();
        assert_eq!(odo.update(None, 0.002), 0.0);
        let a = odo.update(Some(&fb_at(1.0, 0.0)), 0.002);
        assert!((a - fb_at(1.0, 0.0).rotor_angle_rad / M3508_GEAR_RATIO).abs() < 1e-6);
        assert_eq!(odo.update(None, 0.002), a);
        assert_eq!(odo.update(None, f32::NAN), a);
        odo.reset();
        assert_eq!(odo, WheelOdometer::new());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]

        #[test]
        fn odometer_tracks_any_speed_through_two_lost_frames(
            speed in -1500.0f64..1500.0, start in 0.0f64..6.3, pattern in any::<u16>(),
        ) {
            // every frame after a run of up to two lost ones is read; the speed is what the frame carries
            let dt = 0.002;
            let mut odo = WheelOdometer::new();
            odo.update(Some(&fb_at(start, speed as f32)), dt as f32);
            let offset = f64::from(odo.output_rad());
            let mut got = 0.0f32;
            for k in 1..=48usize {
                let lost = (pattern >> (k % 16)) & 1 == 1 && k % 3 != 0;
                let fb = fb_at(start + speed * dt * k as f64, speed as f32);
                got = odo.update(if lost { None } else { Some(&fb) }, dt as f32);
            }
            // the last period (48) is never lost: k % 3 == 0
            let truth = speed * dt * 48.0 / f64::from(M3508_GEAR_RATIO);
            prop_assert!((truth - f64::from(got - offset as f32)).abs() < 2e-3, "{} vs {}", truth, got);
        }

        #[test]
        fn command_round_trip(c in proptest::array::uniform4(-20.0f32..=20.0), hi in any::<bool>()) {
            let group = if hi { EscGroup::Esc5To8 } else { EscGroup::Esc1To4 };
            let f = encode_command(&C620Command { group, current_a: c }).unwrap();
            let d = decode_command(&f).unwrap();
            prop_assert_eq!(d.group, group);
            for (x, y) in c.iter().zip(d.current_a.iter()) {
                prop_assert!((x - y).abs() <= 0.5 / CURRENT_RAW_PER_A + 1e-6);
            }
            prop_assert_eq!(encode_command(&d).unwrap(), f);
        }

        #[test]
        fn feedback_frames_round_trip_bit_exact(
            esc in 1u16..=8, angle in 0u16..8192, rpm in any::<i16>(), cur in -16384i16..=16384, temp in any::<u8>(),
        ) {
            let [g0, g1] = angle.to_be_bytes();
            let [s0, s1] = rpm.to_be_bytes();
            let [c0, c1] = cur.to_be_bytes();
            let f = std_frame(0x200 + esc, [g0, g1, s0, s1, c0, c1, temp, 0]);
            let fb = decode_feedback(&f);
            if rpm == i16::MIN {
                // -32768 rpm decodes but cannot be re-encoded symmetrically.
                prop_assert!(fb.is_ok());
            } else {
                prop_assert_eq!(encode_feedback(&fb.unwrap()).unwrap(), f);
            }
        }
    }
}
