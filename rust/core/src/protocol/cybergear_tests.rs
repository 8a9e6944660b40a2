//! CyberGear codec tests: known frames from the manual's tables and public
//! drivers, rejections, and property round trips.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]

use super::*;
use proptest::prelude::*;

const LSB_ANGLE: f32 = 2.0 * ANGLE_MAX_RAD / 65535.0;
const LSB_SPEED: f32 = 2.0 * SPEED_MAX_RAD_S / 65535.0;
const LSB_TORQUE: f32 = 2.0 * TORQUE_MAX_NM / 65535.0;
const LSB_KP: f32 = KP_MAX_NM_PER_RAD / 65535.0;
const LSB_KD: f32 = KD_MAX_NM_S_PER_RAD / 65535.0;

fn ext(id: u32, data: [u8; 8]) -> CanFrame {
    CanFrame { id: CanId::Extended(id), len: 8, data }
}

#[test]
fn zero_torque_to_default_motor_is_0x0180007f() {
    // A public Rust CyberGear driver's test expects EXPECTED_CAN_ID =
    // 0x0180007F for "run torque 0.0" to motor 0x7F.
    let f = encode_command(&CyberGearCommand::Motion(MotionCommand::torque(DEFAULT_MOTOR_ID, 0.0))).unwrap();
    assert_eq!(f.id, CanId::Extended(0x0180_007F));
    assert_eq!(f.len, 8);
    // angle 0 and speed 0 are mid-scale, kp = kd = 0 are zero.
    assert_eq!(f.data, [0x80, 0x00, 0x80, 0x00, 0x00, 0x00, 0x00, 0x00]);
}

#[test]
fn motion_command_full_scale_vector() {
    // Manual §4.1.2: torque in id bits 23..8, data = angle, speed, kp, kd (BE).
    let cmd = MotionCommand {
        motor_id: 0x01,
        torque_nm: 12.0,
        angle_rad: -ANGLE_MAX_RAD,
        speed_rad_s: 30.0,
        kp_nm_per_rad: 500.0,
        kd_nm_s_per_rad: 0.0,
    };
    let f = encode_command(&CyberGearCommand::Motion(cmd)).unwrap();
    assert_eq!(f.id, CanId::Extended(0x01FF_FF01));
    assert_eq!(f.data, [0x00, 0x00, 0xFF, 0xFF, 0xFF, 0xFF, 0x00, 0x00]);
    // 2.5 N·m: (2.5 + 12) / 24 · 65535 = 39594.06 -> 39594 = 0x9AAA.
    let f = encode_command(&CyberGearCommand::Motion(MotionCommand::torque(0x7F, 2.5))).unwrap();
    assert_eq!(f.id, CanId::Extended(0x019A_AA7F));
}

#[test]
fn enable_stop_zero_vectors() {
    // Manual §4.1.4–4.1.6: id = type << 24 | host << 8 | motor.
    let f = encode_command(&CyberGearCommand::Enable { host_id: 0xFD, motor_id: 0x7F }).unwrap();
    assert_eq!((f.id, f.data), (CanId::Extended(0x0300_FD7F), [0; 8]));
    let f = encode_command(&CyberGearCommand::Stop { host_id: 0xFD, motor_id: 0x01, clear_fault: false }).unwrap();
    assert_eq!((f.id, f.data), (CanId::Extended(0x0400_FD01), [0; 8]));
    let f = encode_command(&CyberGearCommand::Stop { host_id: 0x00, motor_id: 0x02, clear_fault: true }).unwrap();
    assert_eq!((f.id, f.data), (CanId::Extended(0x0400_0002), [1, 0, 0, 0, 0, 0, 0, 0]));
    let f = encode_command(&CyberGearCommand::SetMechanicalZero { host_id: 0xFD, motor_id: 0x03 }).unwrap();
    assert_eq!((f.id, f.data), (CanId::Extended(0x0600_FD03), [1, 0, 0, 0, 0, 0, 0, 0]));
    for cmd in [
        CyberGearCommand::Enable { host_id: 0xFD, motor_id: 0x7F },
        CyberGearCommand::Stop { host_id: 7, motor_id: 9, clear_fault: true },
        CyberGearCommand::SetMechanicalZero { host_id: 0, motor_id: 0 },
    ] {
        assert_eq!(decode_command(&encode_command(&cmd).unwrap()).unwrap(), cmd);
    }
}

#[test]
fn feedback_frame_from_public_driver_test() {
    // Neomium/cybergear-rs src/tests/cybergear.rs feeds this feedback frame;
    // its id carries motor 0x03 (bits 15..8) and host 0x7D (bits 7..0).
    let f = ext(0x0240_037D, [0x00, 0x00, 0x5E, 0x91, 0xFF, 0x9F, 0x00, 0x00]);
    let fb = decode_feedback(&f).unwrap();
    assert_eq!(fb.motor_id, 0x03);
    assert_eq!(fb.host_id, 0x7D);
    // id bits 23..22 = 0b01 per the manual's layout.
    assert_eq!(fb.mode, MotorMode::Calibration);
    assert!(!fb.faults.any());
    assert!((fb.angle_rad + ANGLE_MAX_RAD).abs() < 1e-6);
    // 0x5E91 = 24209 -> -30 + 24209·60/65535; 0xFF9F = 65439 -> -12 + 65439·24/65535.
    assert!((fb.speed_rad_s - (-30.0 + 24209.0 * 60.0 / 65535.0)).abs() < 1e-4);
    assert!((fb.torque_nm - (-12.0 + 65439.0 * 24.0 / 65535.0)).abs() < 1e-4);
    assert_eq!(fb.temperature_c, 0.0);
    assert_eq!(encode_feedback(&fb).unwrap(), f);
}

#[test]
fn feedback_run_mode_with_fault_vector() {
    // type 2, mode 2 (run), fault bit 18 (over-temperature), motor 1, host 0xFD.
    let id = (2 << 24) | (2 << 22) | (1 << 18) | (0x01 << 8) | 0xFD;
    assert_eq!(id, 0x0284_01FD);
    // angle 0x8000, speed 0x8000, torque 0xC000 (= +6.0002 N·m), 36.5 °C = 365 = 0x016D.
    let fb = decode_feedback(&ext(id, [0x80, 0x00, 0x80, 0x00, 0xC0, 0x00, 0x01, 0x6D])).unwrap();
    assert_eq!(fb.mode, MotorMode::Run);
    assert!(fb.faults.has(FaultFlags::OVER_TEMPERATURE));
    assert!(!fb.faults.has(FaultFlags::UNDER_VOLTAGE));
    assert!(fb.angle_rad.abs() <= LSB_ANGLE);
    assert!((fb.torque_nm - 6.0).abs() <= LSB_TORQUE);
    assert!((fb.temperature_c - 36.5).abs() < 1e-5);
}

#[test]
fn encoders_reject_out_of_range_and_non_finite_inputs_by_name() {
    let m = MotionCommand::torque(1, 12.5);
    assert_eq!(
        encode_command(&CyberGearCommand::Motion(m)),
        Err(FrameError::OutOfRange { name: "torque_nm", value: 12.5, min: -12.0, max: 12.0 })
    );
    let m = MotionCommand { kd_nm_s_per_rad: -0.1, ..MotionCommand::torque(1, 0.0) };
    assert!(matches!(
        encode_command(&CyberGearCommand::Motion(m)),
        Err(FrameError::OutOfRange { name: "kd_nm_s_per_rad", .. })
    ));
    let m = MotionCommand { angle_rad: f32::NAN, ..MotionCommand::torque(1, 0.0) };
    assert!(matches!(
        encode_command(&CyberGearCommand::Motion(m)),
        Err(FrameError::NonFinite { name: "angle_rad", .. })
    ));
    assert!(matches!(
        encode_command(&CyberGearCommand::Enable { host_id: 0, motor_id: 0x80 }),
        Err(FrameError::FieldOutOfRange { field: "cybergear motor_id", value: 128, .. })
    ));
}

#[test]
fn clamped_saturates_and_flags() {
    let (c, changed) = MotionCommand::torque(1, 3.0).clamped();
    assert!(!changed);
    assert_eq!(c, MotionCommand::torque(1, 3.0));
    let (c, changed) = MotionCommand { speed_rad_s: 99.0, ..MotionCommand::torque(1, -20.0) }.clamped();
    assert!(changed);
    assert_eq!((c.torque_nm, c.speed_rad_s), (-12.0, 30.0));
    let (c, changed) = MotionCommand { kp_nm_per_rad: f32::INFINITY, ..MotionCommand::torque(1, 5.0) }.clamped();
    assert!(changed);
    assert_eq!(c, MotionCommand::torque(1, 0.0));
    assert!(encode_command(&CyberGearCommand::Motion(c)).is_ok());
}

#[test]
fn decoders_reject_malformed_frames() {
    let good = ext(0x0284_01FD, [0x80, 0, 0x80, 0, 0x80, 0, 0x01, 0x00]);
    assert!(decode_feedback(&good).is_ok());
    // standard id
    let f = CanFrame { id: CanId::Standard(0x201), ..good };
    assert_eq!(decode_feedback(&f), Err(FrameError::IdKind { frame: "cybergear", expected_extended: true }));
    // id wider than 29 bits
    let f = CanFrame { id: CanId::Extended(0x2284_01FD), ..good };
    assert!(matches!(decode_feedback(&f), Err(FrameError::Id { .. })));
    // short and over-long frames
    for len in [0u8, 7, 9, 255] {
        let f = CanFrame { len, ..good };
        assert!(matches!(decode_feedback(&f), Err(FrameError::Length { .. })), "len {len}");
    }
    // mode 3
    let f = CanFrame { id: CanId::Extended(0x02C4_01FD), ..good };
    assert!(matches!(decode_feedback(&f), Err(FrameError::FieldOutOfRange { field: "cybergear mode", value: 3, .. })));
    // motor id 0x80 in feedback
    let f = CanFrame { id: CanId::Extended(0x0284_80FD), ..good };
    assert!(matches!(decode_feedback(&f), Err(FrameError::FieldOutOfRange { field: "cybergear motor_id", .. })));
    // 200.1 °C
    let f = CanFrame { data: [0x80, 0, 0x80, 0, 0x80, 0, 0x07, 0xD1], ..good };
    assert!(matches!(decode_feedback(&f), Err(FrameError::FieldOutOfRange { value: 2001, .. })));
    // a command is not feedback, and the other way round
    assert!(decode_feedback(&ext(0x0180_007F, [0; 8])).is_err());
    assert!(decode_command(&good).is_err());
    // unknown type, stray data in enable, bad stop flag, set-zero without its 1
    assert!(decode_command(&ext(0x0500_FD01, [0; 8])).is_err());
    assert!(decode_command(&ext(0x0300_FD01, [0, 0, 0, 1, 0, 0, 0, 0])).is_err());
    assert!(decode_command(&ext(0x0400_FD01, [2, 0, 0, 0, 0, 0, 0, 0])).is_err());
    assert!(decode_command(&ext(0x0600_FD01, [0; 8])).is_err());
    // host id wider than 8 bits in an enable frame
    assert!(decode_command(&ext(0x0301_FD01, [0; 8])).is_err());
}

fn motion_strategy() -> impl Strategy<Value = MotionCommand> {
    (
        0u8..=0x7F,
        -TORQUE_MAX_NM..=TORQUE_MAX_NM,
        -ANGLE_MAX_RAD..=ANGLE_MAX_RAD,
        -SPEED_MAX_RAD_S..=SPEED_MAX_RAD_S,
        0.0f32..=KP_MAX_NM_PER_RAD,
        0.0f32..=KD_MAX_NM_S_PER_RAD,
    )
        .prop_map(|(motor_id, torque_nm, angle_rad, speed_rad_s, kp_nm_per_rad, kd_nm_s_per_rad)| MotionCommand {
            motor_id,
            torque_nm,
            angle_rad,
            speed_rad_s,
            kp_nm_per_rad,
            kd_nm_s_per_rad,
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn motion_command_round_trips_within_half_a_step(m in motion_strategy()) {
        let f = encode_command(&CyberGearCommand::Motion(m)).unwrap();
        let CyberGearCommand::Motion(d) = decode_command(&f).unwrap() else { panic!("not motion") };
        prop_assert_eq!(d.motor_id, m.motor_id);
        // half a step, plus f32 rounding of the affine map (a few ulp of the range).
        let tol = |lsb: f32, max: f32| 0.5 * lsb + 8.0 * f32::EPSILON * max;
        prop_assert!((d.torque_nm - m.torque_nm).abs() <= tol(LSB_TORQUE, TORQUE_MAX_NM));
        prop_assert!((d.angle_rad - m.angle_rad).abs() <= tol(LSB_ANGLE, ANGLE_MAX_RAD));
        prop_assert!((d.speed_rad_s - m.speed_rad_s).abs() <= tol(LSB_SPEED, SPEED_MAX_RAD_S));
        prop_assert!((d.kp_nm_per_rad - m.kp_nm_per_rad).abs() <= tol(LSB_KP, KP_MAX_NM_PER_RAD));
        prop_assert!((d.kd_nm_s_per_rad - m.kd_nm_s_per_rad).abs() <= tol(LSB_KD, KD_MAX_NM_S_PER_RAD));
        // decode -> encode is exact on the wire.
        prop_assert_eq!(encode_command(&CyberGearCommand::Motion(d)).unwrap(), f);
    }

    #[test]
    fn any_motion_frame_decodes_and_reencodes_bit_exact(torque in any::<u16>(), motor in 0u8..=0x7F, data in any::<[u8; 8]>()) {
        let f = ext((1 << 24) | (u32::from(torque) << 8) | u32::from(motor), data);
        let cmd = decode_command(&f).unwrap();
        prop_assert_eq!(encode_command(&cmd).unwrap(), f);
    }

    #[test]
    fn feedback_round_trips(
        motor_id in 0u8..=0x7F, host_id in any::<u8>(), mode in 0u8..3, bits in 0u8..0x40,
        a in any::<u16>(), s in any::<u16>(), t in any::<u16>(), temp in 0u16..=2000,
    ) {
        let id = (2 << 24) | (u32::from(mode) << 22) | (u32::from(bits) << 16) | (u32::from(motor_id) << 8) | u32::from(host_id);
        let [a0, a1] = a.to_be_bytes();
        let [s0, s1] = s.to_be_bytes();
        let [t0, t1] = t.to_be_bytes();
        let [k0, k1] = temp.to_be_bytes();
        let f = ext(id, [a0, a1, s0, s1, t0, t1, k0, k1]);
        let fb = decode_feedback(&f).unwrap();
        prop_assert_eq!((fb.motor_id, fb.host_id, fb.faults.bits, fb.mode as u8), (motor_id, host_id, bits, mode));
        prop_assert!(fb.angle_rad.abs() <= ANGLE_MAX_RAD + 1e-5);
        prop_assert!(fb.speed_rad_s.abs() <= SPEED_MAX_RAD_S + 1e-5);
        prop_assert!(fb.torque_nm.abs() <= TORQUE_MAX_NM + 1e-5);
        prop_assert_eq!(encode_feedback(&fb).unwrap(), f);
    }
}
