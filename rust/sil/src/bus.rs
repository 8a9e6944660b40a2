//! What the motors' CAN traffic carries: the ideal bus's quantisation (each field's
//! resolution and range, applied to f64 values) and the codec bus (every command and
//! feedback through the core's CyberGear / C620 codecs as bytes, decoded as the firmware
//! does), and the frames of one period that CAN loss can drop.
//!
//! Ranges: CyberGear type-2 feedback and type-1 torque are u16 over ±4π rad, ±30 rad/s,
//! ±12 N·m (rust/core/src/protocol/cybergear.rs); the C620 reports whole rotor encoder
//! counts (8192 per turn) behind the 3591/187 gearbox, integer rotor rpm (i16) and an i16
//! torque current with 16384 ↔ the ESC's maximum current (rust/core/src/protocol/c620.rs).

use std::f64::consts::PI;

use wheelleg_core::protocol::c620::{self, C620Command, C620Feedback, EscGroup, WheelOdometer};
use wheelleg_core::protocol::cybergear::{
    self, CyberGearCommand, CyberGearFeedback, FaultFlags, MotionCommand, MotorMode,
};
use wheelleg_core::protocol::CanFrame;

use crate::error::SilError;
use crate::layout::{HIPS, MOTORS};

/// CyberGear field ranges (f64: the plant quantises in double precision).
pub const CYBERGEAR_ANGLE_MAX_RAD: f64 = 4.0 * PI;
/// CyberGear speed range, rad/s.
pub const CYBERGEAR_SPEED_MAX_RAD_S: f64 = 30.0;
/// CyberGear torque range, N·m.
pub const CYBERGEAR_TORQUE_MAX_NM: f64 = 12.0;
const U16_MAX: f64 = 65535.0;
/// M3508 gearbox, rotor turns per output turn.
pub const M3508_GEAR_RATIO: f64 = 3591.0 / 187.0;
const COUNTS_PER_ROTOR_TURN: f64 = 8192.0;
const C620_CURRENT_MAX_RAW: f64 = 16384.0;
const I16_MAX: f64 = 32767.0;
const RPM_TO_RAD_S: f64 = 2.0 * PI / 60.0;
/// Bus ids of the firmware (rust/firmware/src/main.rs): CyberGear ids of the hips (L-A, L-E,
/// R-A, R-E), the host id they answer to, the wheels' C620 ESC ids.
pub const HIP_MOTOR_IDS: [u8; HIPS] = [1, 2, 3, 4];
/// The host's CyberGear id.
pub const HOST_ID: u8 = 0xFD;
/// The wheels' ESC ids (left, right).
pub const WHEEL_ESC_IDS: [u8; 2] = [1, 2];

/// CAN frames of one period: 6 feedback frames (one per motor), then the commands: 4
/// CyberGear motion frames (one per hip), 1 C620 current frame (both wheels).
pub const FRAMES: usize = MOTORS + HIPS + 1;
/// The bus (1 or 2) each frame travels on: wheels on CAN1, hips on CAN2.
pub const FRAME_BUS: [u8; FRAMES] = [2, 2, 2, 2, 1, 1, 2, 2, 2, 2, 1];

/// The wheel motors' electrical numbers (from the robot's parameter file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelDrive {
    /// M3508 torque constant at the output, N·m/A.
    pub torque_constant_nm_per_a: f64,
    /// C620 current range, A.
    pub max_current_a: f64,
}

/// One field's quantiser: lo + clamp(floor((x − lo)/step + offset), raw_min, raw_max)·step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field {
    lo: f64,
    step: f64,
    inv_step: f64,
    offset: f64,
    raw_min: f64,
    raw_max: f64,
}

impl Field {
    fn new(lo: f64, step: f64, offset: f64, raw_min: f64, raw_max: f64) -> Field {
        Field { lo, step, inv_step: 1.0 / step, offset, raw_min, raw_max }
    }

    fn u16_over(max: f64) -> Field {
        Field::new(-max, 2.0 * max / U16_MAX, 0.5, 0.0, U16_MAX)
    }

    /// The value after a round trip through the field.
    pub fn apply(&self, x: f64) -> f64 {
        let r = ((x - self.lo) * self.inv_step + self.offset).floor().max(self.raw_min).min(self.raw_max);
        r * self.step + self.lo
    }
}

/// The ideal bus: angle, speed and torque fields per motor (feedback) and the command field.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantiser {
    /// Rows: angle, speed, torque.
    pub feedback: [[Field; MOTORS]; 3],
    /// The torque command field per motor.
    pub command: [Field; MOTORS],
}

impl Quantiser {
    /// The fields of the robot's buses.
    pub fn new(w: WheelDrive) -> Quantiser {
        let count = 2.0 * PI / COUNTS_PER_ROTOR_TURN / M3508_GEAR_RATIO;
        let rpm = RPM_TO_RAD_S / M3508_GEAR_RATIO;
        let torque_step = w.torque_constant_nm_per_a / (C620_CURRENT_MAX_RAW / w.max_current_a);
        let hip = [
            Field::u16_over(CYBERGEAR_ANGLE_MAX_RAD),
            Field::u16_over(CYBERGEAR_SPEED_MAX_RAD_S),
            Field::u16_over(CYBERGEAR_TORQUE_MAX_NM),
        ];
        let wheel = [
            // encoder counts truncate; everything else rounds
            Field::new(0.0, count, 0.0, f64::NEG_INFINITY, f64::INFINITY),
            Field::new(0.0, rpm, 0.5, -I16_MAX - 1.0, I16_MAX),
            Field::new(0.0, torque_step, 0.5, -C620_CURRENT_MAX_RAW, C620_CURRENT_MAX_RAW),
        ];
        let row = |q: usize| core::array::from_fn(|m| if m < HIPS { hip[q] } else { wheel[q] });
        Quantiser {
            feedback: [row(0), row(1), row(2)],
            command: core::array::from_fn(|m| if m < HIPS { hip[2] } else { wheel[2] }),
        }
    }
}

fn clamp(x: f64, max: f64) -> f64 {
    x.max(-max).min(max)
}

fn frame_err(what: &str, e: impl std::fmt::Display) -> SilError {
    SilError::Value(format!("codec bus: {what}: {e}"))
}

/// The codec bus: frames as bytes both ways, the firmware's decoding on the controller side.
#[derive(Clone, Debug)]
pub struct CodecBus {
    wheel: WheelDrive,
    period_s: f64,
    odometers: [WheelOdometer; 2],
    /// the output angle each odometer's zero stands for (set by its first frame)
    odometer_zero_rad: [Option<f64>; 2],
}

impl CodecBus {
    /// A bus of the robot's motors, polled once per `period_s`.
    pub fn new(wheel: WheelDrive, period_s: f64) -> CodecBus {
        CodecBus { wheel, period_s, odometers: [WheelOdometer::new(); 2], odometer_zero_rad: [None; 2] }
    }

    /// Back to no frame seen.
    pub fn reset(&mut self) {
        self.odometers = [WheelOdometer::new(); 2];
        self.odometer_zero_rad = [None; 2];
    }

    /// The frame motor `m` puts on the bus for its motor-frame state (values beyond a
    /// field saturate first, as the motors' u16 / i16 fields do), with its winding
    /// temperature and (a CyberGear) its over-temperature fault: a faulted CyberGear reports
    /// the fault bit in reset mode.
    pub fn feedback_frame(
        &self,
        m: usize,
        [angle_rad, speed_rad_s, torque_nm]: [f64; 3],
        temperature_c: f64,
        over_temperature: bool,
    ) -> Result<CanFrame, SilError> {
        let temperature_c = temperature_c.clamp(0.0, 127.0);
        if let Some(&motor_id) = HIP_MOTOR_IDS.get(m) {
            let fb = CyberGearFeedback {
                motor_id,
                host_id: HOST_ID,
                mode: if over_temperature { MotorMode::Reset } else { MotorMode::Run },
                faults: FaultFlags { bits: if over_temperature { FaultFlags::OVER_TEMPERATURE } else { 0 } },
                angle_rad: clamp(angle_rad, CYBERGEAR_ANGLE_MAX_RAD) as f32,
                speed_rad_s: clamp(speed_rad_s, CYBERGEAR_SPEED_MAX_RAD_S) as f32,
                torque_nm: clamp(torque_nm, CYBERGEAR_TORQUE_MAX_NM) as f32,
                temperature_c: temperature_c as f32,
            };
            return cybergear::encode_feedback(&fb).map_err(|e| frame_err("cybergear feedback", e));
        }
        let esc_id = WHEEL_ESC_IDS.get(m - HIPS).copied().ok_or_else(|| SilError::Value(format!("no motor {m}")))?;
        // the rotor angle in f64, then one turn: f32 keeps whole counts exact
        let rotor = angle_rad * M3508_GEAR_RATIO;
        let speed_max = I16_MAX * RPM_TO_RAD_S;
        let w = self.wheel;
        let fb = C620Feedback {
            esc_id,
            rotor_angle_rad: rotor.rem_euclid(2.0 * PI) as f32,
            rotor_speed_rad_s: clamp(speed_rad_s * M3508_GEAR_RATIO, speed_max) as f32,
            current_a: clamp(torque_nm / w.torque_constant_nm_per_a, w.max_current_a) as f32,
            temperature_c: temperature_c.round() as u8,
        };
        c620::encode_feedback(&fb).map_err(|e| frame_err("c620 feedback", e))
    }

    /// Decodes the frames that arrived (None: nothing) into the readings (angle, speed,
    /// torque per motor, held where nothing arrived). Once per control period: the wheel
    /// odometers count the time between frames. A wheel's angle comes from the firmware's
    /// odometer (rotor turns counted with the reported speed, so lost frames lose no turns);
    /// its first frame starts it at `true_wheel_angle_rad` to the nearest count.
    pub fn receive(
        &mut self,
        frames: &[Option<CanFrame>; MOTORS],
        readings: &mut [[f64; MOTORS]; 3],
        true_wheel_angle_rad: [f64; 2],
    ) -> Result<(), SilError> {
        for (m, f) in frames.iter().enumerate().take(HIPS) {
            if let Some(f) = f {
                let r = cybergear::decode_feedback(f).map_err(|e| frame_err("cybergear feedback", e))?.motor_feedback();
                put(readings, m, [f64::from(r.angle_rad), f64::from(r.velocity_rad_s), f64::from(r.torque_nm)]);
            }
        }
        let count = 2.0 * PI / COUNTS_PER_ROTOR_TURN;
        for k in 0..2 {
            let f = frames.get(HIPS + k).and_then(Option::as_ref);
            let fb = f.map(c620::decode_feedback).transpose().map_err(|e| frame_err("c620 feedback", e))?;
            let Some(odo) = self.odometers.get_mut(k) else { continue };
            let odo_rad = f64::from(odo.update(fb.as_ref(), self.period_s as f32));
            let Some(fb) = fb else { continue };
            let zero = self.odometer_zero_rad.get_mut(k).and_then(|z| {
                if z.is_none() {
                    let t = true_wheel_angle_rad.get(k).copied().unwrap_or(0.0);
                    let start = (t * M3508_GEAR_RATIO / count).round_ties_even() * count / M3508_GEAR_RATIO;
                    *z = Some(start - odo_rad);
                }
                *z
            });
            // the firmware's reading; the angle is offset to the true start (the driver's count at power-up)
            let r = fb.motor_feedback(0.0);
            put(
                readings,
                HIPS + k,
                [zero.unwrap_or(0.0) + odo_rad, f64::from(r.velocity_rad_s), f64::from(r.torque_nm)],
            );
        }
        Ok(())
    }

    /// Motor-frame torques → CyberGear motion frames (torque only, kp = kd = 0) and one C620
    /// current frame → what each motor decodes (N·m, motor frame).
    pub fn send_commands(&self, torque_nm: &[f64; MOTORS]) -> Result<[f64; MOTORS], SilError> {
        let mut out = [0.0; MOTORS];
        for (m, &motor_id) in HIP_MOTOR_IDS.iter().enumerate() {
            let t = clamp(torque_nm.get(m).copied().unwrap_or(0.0), CYBERGEAR_TORQUE_MAX_NM) as f32;
            let cmd = MotionCommand {
                motor_id,
                torque_nm: t,
                angle_rad: 0.0,
                speed_rad_s: 0.0,
                kp_nm_per_rad: 0.0,
                kd_nm_s_per_rad: 0.0,
            };
            let frame =
                cybergear::encode_command(&CyberGearCommand::Motion(cmd)).map_err(|e| frame_err("motion", e))?;
            if let CyberGearCommand::Motion(got) =
                cybergear::decode_command(&frame).map_err(|e| frame_err("motion", e))?
            {
                if let Some(o) = out.get_mut(m) {
                    *o = f64::from(got.torque_nm);
                }
            }
        }
        let w = self.wheel;
        let mut current_a = [0.0f32; 4];
        for (k, &esc) in WHEEL_ESC_IDS.iter().enumerate() {
            if let Some(c) = current_a.get_mut(usize::from(esc) - 1) {
                *c = clamp(
                    torque_nm.get(HIPS + k).copied().unwrap_or(0.0) / w.torque_constant_nm_per_a,
                    w.max_current_a,
                ) as f32;
            }
        }
        let frame = c620::encode_command(&C620Command { group: EscGroup::Esc1To4, current_a })
            .map_err(|e| frame_err("c620 currents", e))?;
        let got = c620::decode_command(&frame).map_err(|e| frame_err("c620 currents", e))?;
        for (k, &esc) in WHEEL_ESC_IDS.iter().enumerate() {
            if let (Some(o), Some(c)) = (out.get_mut(HIPS + k), got.current_a.get(usize::from(esc) - 1)) {
                *o = f64::from(*c) * w.torque_constant_nm_per_a;
            }
        }
        Ok(out)
    }
}

fn put(readings: &mut [[f64; MOTORS]; 3], m: usize, v: [f64; 3]) {
    for (row, x) in readings.iter_mut().zip(v) {
        if let Some(r) = row.get_mut(m) {
            *r = x;
        }
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::unwrap_used)] // exact values are what these tests check
mod tests {
    use super::*;

    const W: WheelDrive = WheelDrive { torque_constant_nm_per_a: 0.3, max_current_a: 20.0 };

    #[test]
    fn cybergear_fields_round_to_the_nearest_u16_step_and_saturate() {
        let q = Quantiser::new(W);
        let f = q.feedback[2][0];
        let step = 24.0 / U16_MAX;
        assert!((f.apply(1.0) - 1.0).abs() <= 0.5 * step + 1e-12);
        assert_eq!(f.apply(100.0), f.apply(12.0));
        assert_eq!(f.apply(-100.0), -12.0);
    }

    #[test]
    fn c620_angle_truncates_to_whole_encoder_counts() {
        let q = Quantiser::new(W);
        let count = 2.0 * PI / 8192.0 / M3508_GEAR_RATIO;
        let a = q.feedback[0][4];
        assert_eq!(a.apply(2.5 * count), 2.0 * count);
        assert_eq!(a.apply(-0.5 * count), -count);
    }

    #[test]
    fn codec_bus_commands_match_the_ideal_quantiser_within_one_step() {
        let bus = CodecBus::new(W, 0.002);
        let q = Quantiser::new(W);
        let tau = [1.234, -0.5, 7.7, -11.9, 2.2, -3.3];
        let got = bus.send_commands(&tau).unwrap_or_default();
        for m in 0..MOTORS {
            let step = if m < HIPS { 24.0 / U16_MAX } else { 0.3 * 20.0 / 16384.0 };
            assert!((got[m] - q.command[m].apply(tau[m])).abs() <= step * 1.01, "motor {m}: {} vs {}", got[m], tau[m]);
        }
    }

    #[test]
    fn codec_bus_feedback_round_trips_and_the_odometer_starts_at_the_true_angle() {
        let mut bus = CodecBus::new(W, 0.002);
        let state = [0.1, -0.2, 0.3, -0.4, 7.0, -3.0];
        let frames: [Option<CanFrame>; MOTORS] =
            core::array::from_fn(|m| bus.feedback_frame(m, [state[m], 1.0, 0.5], 25.0, false).ok());
        let mut r = [[0.0; MOTORS]; 3];
        assert!(bus.receive(&frames, &mut r, [7.0, -3.0]).is_ok());
        for m in 0..MOTORS {
            assert!((r[0][m] - state[m]).abs() < 1e-3, "angle of motor {m}: {}", r[0][m]);
            assert!((r[1][m] - 1.0).abs() < 0.01 && (r[2][m] - 0.5).abs() < 0.01);
        }
        // a lost wheel frame holds its reading (and the odometer counts the time)
        let mut held = r;
        let none: [Option<CanFrame>; MOTORS] = Default::default();
        assert!(bus.receive(&none, &mut held, [7.0, -3.0]).is_ok());
        assert_eq!(held, r);
    }

    #[test]
    fn feedback_frames_carry_the_temperature_and_the_over_temperature_fault() {
        let bus = CodecBus::new(W, 0.002);
        let f = bus.feedback_frame(0, [0.1, 0.0, 1.0], 63.4, false).unwrap();
        let fb = cybergear::decode_feedback(&f).unwrap();
        assert!((fb.temperature_c - 63.4).abs() < 0.06 && !fb.faults.any() && fb.mode == MotorMode::Run);
        let hot = cybergear::decode_feedback(&bus.feedback_frame(1, [0.1, 0.0, 0.0], 80.2, true).unwrap()).unwrap();
        assert!(hot.faults.has(FaultFlags::OVER_TEMPERATURE) && hot.mode == MotorMode::Reset);
        assert!((hot.temperature_c - 80.2).abs() < 0.06);
        let wheel = c620::decode_feedback(&bus.feedback_frame(4, [0.0, 0.0, 0.0], 41.6, false).unwrap()).unwrap();
        assert_eq!(wheel.temperature_c, 42);
    }
}
