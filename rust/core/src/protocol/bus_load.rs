//! CAN bus load of the chassis loop, from frame lengths with worst-case bit
//! stuffing (classic CAN 2.0, both buses at [`BITRATE_BIT_S`]).
//!
//! - CAN1: the C620 ESCs. One command frame 0x200 (standard id, 8 bytes) per
//!   control period carries up to four ESCs; each ESC sends its feedback
//!   frame 0x200 + id (standard, 8 bytes) at 1 kHz whatever the loop rate.
//! - CAN2: the CyberGear hips. Each command (extended id, 8 bytes) is
//!   answered by one type-2 feedback frame (extended, 8 bytes); a hip command
//!   goes out every `hip_divider` control periods.
//!
//! Integer arithmetic only, `const fn`: the firmware checks its own
//! configuration at compile time.

/// Bit rate of both buses (bit/s).
pub const BITRATE_BIT_S: u32 = 1_000_000;
/// Rate of each C620's feedback frame (Hz), independent of the loop.
pub const C620_FEEDBACK_HZ: u32 = 1_000;
/// Most a bus carries in the firmware's schedule, per mille (worst-case stuffing): the rest
/// is margin for retransmissions and the occasional set-zero frame.
pub const MAX_LOAD_PERMILLE: u32 = 800;

/// Bits on the wire of one classic data frame in the worst case, including
/// the 3-bit interframe space: 8n + 47 (standard) or 8n + 67 (extended)
/// fixed bits, plus one stuff bit per 4 bits of the 34 + 8n (standard) or
/// 54 + 8n (extended) stuffed bits after the first (Davis, Burns, Bril &
/// Lukkien, "Controller Area Network schedulability analysis", 2007).
pub const fn frame_bits_worst_case(extended: bool, data_len: u8) -> u32 {
    let n = data_len as u32;
    if extended {
        8 * n + 67 + (54 + 8 * n - 1) / 4
    } else {
        8 * n + 47 + (34 + 8 * n - 1) / 4
    }
}

/// Bits of the same frame without stuff bits.
pub const fn frame_bits_nominal(extended: bool, data_len: u8) -> u32 {
    let n = data_len as u32;
    if extended {
        8 * n + 67
    } else {
        8 * n + 47
    }
}

/// Bus traffic of the chassis loop at `control_hz`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChassisBuses {
    /// Control rate (Hz).
    pub control_hz: u32,
    /// C620 ESCs on CAN1 (wheels).
    pub wheel_escs: u32,
    /// CyberGear motors on CAN2 (hips).
    pub hip_motors: u32,
    /// Each hip motor is commanded every `hip_divider` periods (≥ 1).
    pub hip_divider: u32,
}

impl ChassisBuses {
    /// The firmware's schedule at `control_hz`: every hip every period if CAN2 carries that
    /// within [`MAX_LOAD_PERMILLE`], else the hips take turns over the fewest periods that
    /// fit (at 1 kHz: two, each hip at 500 Hz). The SIL plant runs the same schedule.
    pub const fn scheduled(control_hz: u32, wheel_escs: u32, hip_motors: u32) -> ChassisBuses {
        let mut b = ChassisBuses { control_hz, wheel_escs, hip_motors, hip_divider: 1 };
        while b.can2_load_permille() > MAX_LOAD_PERMILLE && b.hip_divider < hip_motors {
            b.hip_divider += 1;
        }
        b
    }

    /// CAN1 bits per second, worst-case stuffing.
    pub const fn can1_bit_s(&self) -> u32 {
        let frame = frame_bits_worst_case(false, 8);
        let command_frames = self.wheel_escs.div_ceil(4); // 0x200 for 1..4, 0x1FF for 5..8
        frame * (command_frames * self.control_hz + self.wheel_escs * C620_FEEDBACK_HZ)
    }

    /// CAN2 bits per second, worst-case stuffing: command and feedback per hip update.
    pub const fn can2_bit_s(&self) -> u32 {
        let divider = if self.hip_divider == 0 { 1 } else { self.hip_divider };
        2 * frame_bits_worst_case(true, 8) * self.hip_motors * self.control_hz / divider
    }

    /// CAN1 load in per mille of [`BITRATE_BIT_S`] (1000 = full).
    pub const fn can1_load_permille(&self) -> u32 {
        self.can1_bit_s() / (BITRATE_BIT_S / 1000)
    }

    /// CAN2 load in per mille of [`BITRATE_BIT_S`].
    pub const fn can2_load_permille(&self) -> u32 {
        self.can2_bit_s() / (BITRATE_BIT_S / 1000)
    }

    /// Whether hip `motor` (0..) is commanded in control period `period`:
    /// the hips take turns, motor k in the periods with k ≡ period (mod divider).
    pub const fn hip_due(&self, motor: u32, period: u32) -> bool {
        let divider = if self.hip_divider == 0 { 1 } else { self.hip_divider };
        motor % divider == period % divider
    }

    /// Both buses below `max_permille`.
    pub const fn fits(&self, max_permille: u32) -> bool {
        self.can1_load_permille() <= max_permille && self.can2_load_permille() <= max_permille
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::protocol::{c620, cybergear};

    fn robot(control_hz: u32, hip_divider: u32) -> ChassisBuses {
        ChassisBuses { control_hz, wheel_escs: 2, hip_motors: 4, hip_divider }
    }

    #[test]
    fn frame_lengths_of_the_textbook() {
        // 8-byte frames: 135 / 160 bits worst case, 111 / 131 without stuffing.
        assert_eq!(frame_bits_worst_case(false, 8), 135);
        assert_eq!(frame_bits_worst_case(true, 8), 160);
        assert_eq!(frame_bits_nominal(false, 8), 111);
        assert_eq!(frame_bits_nominal(true, 8), 131);
        assert_eq!(frame_bits_worst_case(false, 0), 55);
        assert_eq!(frame_bits_worst_case(true, 0), 80);
        for n in 0..=8 {
            for ext in [false, true] {
                let (w, s) = (frame_bits_worst_case(ext, n), frame_bits_nominal(ext, n));
                assert!(w > s && w - s <= (s - 3) / 4 + 1, "{ext} {n}: {w} vs {s}");
            }
        }
    }

    #[test]
    fn the_codecs_frames_are_the_ones_counted() {
        let cmd =
            cybergear::encode_command(&cybergear::CyberGearCommand::Motion(cybergear::MotionCommand::torque(1, 0.5)))
                .unwrap();
        assert!(cmd.id.is_extended() && cmd.len == 8);
        let fb = cybergear::encode_feedback(&cybergear::CyberGearFeedback {
            motor_id: 1,
            host_id: 0xFD,
            mode: cybergear::MotorMode::Run,
            faults: cybergear::FaultFlags::default(),
            angle_rad: 0.0,
            speed_rad_s: 0.0,
            torque_nm: 0.0,
            temperature_c: 30.0,
        })
        .unwrap();
        assert!(fb.id.is_extended() && fb.len == 8);
        let esc = c620::encode_command(&c620::C620Command::zero(c620::EscGroup::Esc1To4)).unwrap();
        assert!(!esc.id.is_extended() && esc.len == 8);
        let esc_fb = c620::encode_feedback(&c620::C620Feedback {
            esc_id: 1,
            rotor_angle_rad: 0.0,
            rotor_speed_rad_s: 0.0,
            current_a: 0.0,
            temperature_c: 30,
        })
        .unwrap();
        assert!(!esc_fb.id.is_extended() && esc_fb.len == 8);
    }

    #[test]
    fn loads_at_500_hz_and_1_khz() {
        // CAN1: 135 bit × (1 command × f + 2 ESCs × 1 kHz feedback).
        assert_eq!(robot(500, 1).can1_bit_s(), 135 * (500 + 2000));
        assert_eq!(robot(500, 1).can1_load_permille(), 337);
        assert_eq!(robot(1000, 1).can1_load_permille(), 405);
        // CAN2: 160 bit × 2 frames × 4 motors × f.
        assert_eq!(robot(500, 1).can2_load_permille(), 640);
        assert_eq!(robot(1000, 1).can2_load_permille(), 1280);
        assert!(robot(500, 1).fits(1000));
        // Every hip at 1 kHz does not fit CAN2: 28 % over capacity.
        assert!(!robot(1000, 1).fits(1000));
        // Hips on alternate periods (each at 500 Hz) does.
        assert_eq!(robot(1000, 2).can2_load_permille(), 640);
        assert!(robot(1000, 2).fits(800));
        // Even without stuffing, four hips at 1 kHz need 131 × 8 × 1000 = 1.048 Mbit/s.
        assert!(frame_bits_nominal(true, 8) * 2 * 4 * 1000 > BITRATE_BIT_S);
    }

    #[test]
    fn hips_take_turns_as_counted() {
        for divider in [1, 2] {
            let b = robot(1000, divider);
            // Over `divider` periods every hip is commanded exactly once.
            for motor in 0..4 {
                assert_eq!((0..divider).filter(|&p| b.hip_due(motor, p)).count(), 1);
            }
            // Per period 4 / divider hips, as can2_bit_s assumes.
            for p in 0..10 {
                assert_eq!((0..4).filter(|&m| b.hip_due(m, p)).count() as u32, 4 / divider);
            }
        }
    }

    #[test]
    fn the_schedule_takes_turns_only_past_the_margin() {
        let at = |hz| ChassisBuses::scheduled(hz, 2, 4);
        assert_eq!(at(500), robot(500, 1));
        assert_eq!(at(1000), robot(1000, 2));
        assert_eq!(at(2000).hip_divider, 4);
        for hz in [250, 500, 1000, 2000] {
            assert!(at(hz).fits(MAX_LOAD_PERMILLE), "{hz} Hz");
            // the fewest turns: one fewer would not fit
            let fewer = ChassisBuses { hip_divider: at(hz).hip_divider - 1, ..at(hz) };
            assert!(fewer.hip_divider == 0 || !fewer.fits(MAX_LOAD_PERMILLE), "{hz} Hz");
        }
        // a bus no schedule can fit stops at one hip per period
        assert_eq!(at(10_000).hip_divider, 4);
    }

    #[test]
    fn more_escs_need_a_second_command_frame() {
        let b = ChassisBuses { control_hz: 1000, wheel_escs: 5, hip_motors: 0, hip_divider: 1 };
        assert_eq!(b.can1_bit_s(), 135 * (2 * 1000 + 5 * 1000));
        assert_eq!(ChassisBuses { hip_divider: 0, ..robot(500, 1) }.can2_bit_s(), robot(500, 1).can2_bit_s());
    }
}
