//! Bodies of the fuzz targets: each takes arbitrary bytes, runs a decoder,
//! and checks what must hold for any input. They return `Err(reason)`
//! instead of panicking (the core never panics); the cargo-fuzz targets in
//! `rust/core/fuzz/` and the stable test `tests/fuzz_stable.rs` turn an
//! `Err` into a failure.
//!
//! Invariants checked beyond "does not panic":
//! - an accepted frame re-encodes to exactly the same bytes (so decoding is
//!   lossless and nothing invalid was accepted), except the C620 feedback's
//!   reserved byte 7 and its asymmetric −32768 rpm;
//! - every decoded physical value is finite and inside its documented range.

use super::{c620, cybergear, dbus, CanFrame, CanId, FrameError};

/// Result of one fuzz case: `Err` names the violated invariant.
pub type Verdict = Result<(), &'static str>;

fn within(x: f32, max_abs: f32) -> bool {
    x.is_finite() && x.abs() <= max_abs * (1.0 + 1e-6)
}

/// Builds a CAN frame from fuzz bytes: byte 0 selects standard/extended
/// (bit 0), masks the id to its width (bit 1) and `len` to 0..=8 (bit 2);
/// bytes 1..5 are the id (LE), byte 5 the length, the rest the data.
/// Missing bytes read as zero.
pub fn can_frame_from_bytes(bytes: &[u8]) -> CanFrame {
    let byte = |i: usize| bytes.get(i).copied().unwrap_or(0);
    let flags = byte(0);
    let raw_id = u32::from_le_bytes([byte(1), byte(2), byte(3), byte(4)]);
    let id = if flags & 1 == 1 {
        CanId::Extended(if flags & 2 == 2 { raw_id & crate::protocol::can::MAX_EXTENDED_ID } else { raw_id })
    } else {
        let id16 = (raw_id & 0xFFFF) as u16;
        CanId::Standard(if flags & 2 == 2 { id16 & crate::protocol::can::MAX_STANDARD_ID } else { id16 })
    };
    let len = if flags & 4 == 4 { byte(5) % 9 } else { byte(5) };
    let mut data = [0u8; 8];
    for (i, d) in data.iter_mut().enumerate() {
        *d = byte(6 + i);
    }
    CanFrame { id, len, data }
}

/// DBUS parser body.
pub fn dbus_body(bytes: &[u8]) -> Verdict {
    let mut rx = dbus::RemoteReceiver::new();
    let parsed = rx.feed(bytes);
    match parsed {
        Ok(s) => {
            for v in [s.right_x, s.right_y, s.left_x, s.left_y] {
                if !within(v, 1.0) {
                    return Err("dbus: stick outside [-1, 1]");
                }
            }
            if let Some(d) = s.dial {
                if !within(d, 1.0) {
                    return Err("dbus: dial outside [-1, 1]");
                }
            }
            let again = dbus::encode_dbus(&s).map_err(|_| "dbus: accepted state does not re-encode")?;
            if again.as_slice() != bytes {
                return Err("dbus: re-encoded frame differs from the accepted one");
            }
            if rx.last_good() != Some(s) || rx.good_frames() != 1 {
                return Err("dbus: receiver did not keep the good frame");
            }
        }
        Err(_) => {
            if rx.last_good().is_some() || rx.bad_frames() != 1 {
                return Err("dbus: receiver kept a bad frame or did not count it");
            }
        }
    }
    Ok(())
}

/// CyberGear feedback and command decoders body (bytes as in
/// [`can_frame_from_bytes`]).
pub fn cybergear_body(bytes: &[u8]) -> Verdict {
    let frame = can_frame_from_bytes(bytes);
    if let Ok(fb) = cybergear::decode_feedback(&frame) {
        if !within(fb.angle_rad, cybergear::ANGLE_MAX_RAD)
            || !within(fb.speed_rad_s, cybergear::SPEED_MAX_RAD_S)
            || !within(fb.torque_nm, cybergear::TORQUE_MAX_NM)
            || !(0.0..=cybergear::TEMPERATURE_MAX_C).contains(&fb.temperature_c)
        {
            return Err("cybergear feedback: value out of range");
        }
        let again = cybergear::encode_feedback(&fb).map_err(|_| "cybergear feedback: does not re-encode")?;
        if again != frame {
            return Err("cybergear feedback: re-encoded frame differs");
        }
    }
    if let Ok(cmd) = cybergear::decode_command(&frame) {
        if let cybergear::CyberGearCommand::Motion(m) = cmd {
            if !within(m.torque_nm, cybergear::TORQUE_MAX_NM)
                || !within(m.angle_rad, cybergear::ANGLE_MAX_RAD)
                || !within(m.speed_rad_s, cybergear::SPEED_MAX_RAD_S)
                || !(0.0..=cybergear::KP_MAX_NM_PER_RAD * (1.0 + 1e-6)).contains(&m.kp_nm_per_rad)
                || !(0.0..=cybergear::KD_MAX_NM_S_PER_RAD * (1.0 + 1e-6)).contains(&m.kd_nm_s_per_rad)
            {
                return Err("cybergear command: value out of range");
            }
        }
        let again = cybergear::encode_command(&cmd).map_err(|_| "cybergear command: does not re-encode")?;
        if again != frame {
            return Err("cybergear command: re-encoded frame differs");
        }
    }
    Ok(())
}

/// C620 feedback and command decoders body (bytes as in
/// [`can_frame_from_bytes`]).
pub fn c620_body(bytes: &[u8]) -> Verdict {
    let frame = can_frame_from_bytes(bytes);
    if let Ok(fb) = c620::decode_feedback(&frame) {
        if !(0.0..core::f32::consts::TAU).contains(&fb.rotor_angle_rad)
            || !within(fb.current_a, c620::CURRENT_MAX_A)
            || !fb.rotor_speed_rad_s.is_finite()
        {
            return Err("c620 feedback: value out of range");
        }
        match c620::encode_feedback(&fb) {
            Ok(again) => {
                let mut expected = frame;
                if let Some(reserved) = expected.data.get_mut(7) {
                    *reserved = 0; // reserved byte, not kept
                }
                if again != expected {
                    return Err("c620 feedback: re-encoded frame differs");
                }
            }
            // −32768 rpm decodes but is outside the symmetric encoder range.
            Err(FrameError::OutOfRange { name: "rotor_speed_rad_s", .. })
                if frame.data.get(2..4) == Some(&i16::MIN.to_be_bytes()[..]) => {}
            Err(_) => return Err("c620 feedback: does not re-encode"),
        }
    }
    if let Ok(cmd) = c620::decode_command(&frame) {
        if cmd.current_a.iter().any(|&a| !within(a, c620::CURRENT_MAX_A)) {
            return Err("c620 command: current out of range");
        }
        let again = c620::encode_command(&cmd).map_err(|_| "c620 command: does not re-encode")?;
        if again != frame {
            return Err("c620 command: re-encoded frame differs");
        }
    }
    Ok(())
}
