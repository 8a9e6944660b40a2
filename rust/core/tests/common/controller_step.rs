//! Body of the `controller_step` fuzz target, shared by
//! `rust/core/fuzz/fuzz_targets/controller_step.rs` (libFuzzer) and the
//! stable twin in `tests/fuzz_stable.rs` (`#[path]`-included by both).
//!
//! The bytes are a sequence of 40-byte periods, each a perturbation of a
//! standing robot so that the controller reaches its stand-up and balance
//! laws and not only `Fault`:
//!
//! | byte | meaning |
//! |---|---|
//! | 0 | bit 0 enable, 1 jump, 2 turn compensation, 3 inject a raw f32; bits 4..7 period: 0..=12 → 2 ms, 13 → 1 ms, 14 → raw f32 (bytes 36..40), 15 → 0.5 ms × byte 35 |
//! | 1 | fresh flags, bit d = device d (6 motors, IMU) |
//! | 2..30 | the 28 sensor values: standing value + scale × (i8 / 127) |
//! | 30..35 | speed ±3 m/s, yaw rate ±6 rad/s, leg 0..0.4 m, pitch ±0.6 rad, roll ±0.6 rad |
//! | 35 | with bit 3: which of the 33 values (28 sensors, 5 command values) gets the raw f32 |
//! | 36..40 | the raw f32 (any bits: NaN, ±inf, subnormal, huge) |
//!
//! Invariant: every motor torque of every period is finite and within its
//! motor's limit (hips `limits.hip_torque_nm`, wheels `limits.wheel_torque_nm`);
//! no input makes the controller panic.

use wheelleg_core::controller::{Command, Controller, ControllerConfig, SensorFrame};

/// Bytes per period.
pub const PERIOD_BYTES: usize = 40;
/// Periods per fuzz case at most (longer inputs are cut).
pub const MAX_PERIODS: usize = 400;

/// The 28 sensor values of a robot standing still, in `SENSOR_LAYOUT` order
/// (motor frames of docs/conventions.md), and the perturbation scale of each.
fn standing() -> ([f32; 28], [f32; 28]) {
    let q = 0.6 - 0.10472; // both hips 0.6 rad below AE: L0 ≈ 0.18 m
    let mut v = [0.0f32; 28];
    let mut s = [0.0f32; 28];
    let hips = [q, q, -q + 0.3, -q - 0.3];
    for m in 0..4 {
        v[m] = hips[m];
        s[m] = 0.6; // angle (rad)
        s[4 + m] = 8.0; // speed (rad/s)
        s[8 + m] = 6.0; // torque (N·m)
    }
    for w in 0..2 {
        s[12 + w] = 10.0;
        s[14 + w] = 40.0;
        s[16 + w] = 3.0;
    }
    v[18] = 1.0; // quaternion w
    s[18..22].fill(0.3);
    s[22..25].fill(6.0); // gyro (rad/s)
    v[27] = 9.81;
    s[25..28].fill(30.0); // accel (m/s²)
    (v, s)
}

fn frame_from(vals: &[f32; 28], fresh: u8) -> SensorFrame {
    let mut f = SensorFrame::default();
    for m in 0..4 {
        f.motors[m].angle_rad = vals[m];
        f.motors[m].velocity_rad_s = vals[4 + m];
        f.motors[m].torque_nm = vals[8 + m];
    }
    for w in 0..2 {
        f.motors[4 + w].angle_rad = vals[12 + w];
        f.motors[4 + w].velocity_rad_s = vals[14 + w];
        f.motors[4 + w].torque_nm = vals[16 + w];
    }
    f.imu.quat_wxyz = [vals[18], vals[19], vals[20], vals[21]];
    f.imu.gyro_rad_s = [vals[22], vals[23], vals[24]];
    f.imu.accel_m_s2 = [vals[25], vals[26], vals[27]];
    for (d, x) in f.fresh.iter_mut().enumerate() {
        *x = fresh & (1 << d) != 0;
    }
    f
}

fn unit(b: u8) -> f32 {
    f32::from(b as i8) / 127.0
}

/// One period decoded from 40 bytes.
pub fn period(p: &[u8; PERIOD_BYTES]) -> (SensorFrame, Command, f32) {
    let (base, scale) = standing();
    let mut vals = [0.0f32; 28];
    for i in 0..28 {
        vals[i] = base[i] + scale[i] * unit(p[2 + i]);
    }
    let mut cmd = Command {
        enable: p[0] & 1 != 0,
        jump: p[0] & 2 != 0,
        turn_compensation: p[0] & 4 != 0,
        speed_m_s: 3.0 * unit(p[30]),
        yaw_rate_rad_s: 6.0 * unit(p[31]),
        leg_length_m: 0.2 + 0.2 * unit(p[32]),
        pitch_rad: 0.6 * unit(p[33]),
        roll_rad: 0.6 * unit(p[34]),
    };
    let raw = f32::from_le_bytes([p[36], p[37], p[38], p[39]]);
    if p[0] & 8 != 0 {
        match usize::from(p[35]) % 33 {
            i @ 0..=27 => vals[i] = raw,
            28 => cmd.speed_m_s = raw,
            29 => cmd.yaw_rate_rad_s = raw,
            30 => cmd.leg_length_m = raw,
            31 => cmd.pitch_rad = raw,
            _ => cmd.roll_rad = raw,
        }
    }
    let dt = match p[0] >> 4 {
        0..=12 => 0.002,
        13 => 0.001,
        14 => raw,
        _ => 0.0005 * f32::from(p[35]),
    };
    (frame_from(&vals, p[1]), cmd, dt)
}

/// Runs the periods of `bytes` through one controller; `Err` names the
/// violated invariant. Returns the number of periods run and the modes
/// visited (bit `Mode::code()`).
pub fn controller_step_body(bytes: &[u8]) -> Result<(usize, u32), String> {
    let cfg = ControllerConfig::default();
    let mut c = Controller::new(cfg);
    let mut n = 0;
    let mut modes = 0u32;
    for chunk in bytes.chunks_exact(PERIOD_BYTES).take(MAX_PERIODS) {
        let mut p = [0u8; PERIOD_BYTES];
        p.copy_from_slice(chunk);
        let (frame, cmd, dt) = period(&p);
        let (act, _tel) = c.step(&frame, &cmd, dt);
        for (m, t) in act.torque_nm.iter().enumerate() {
            let limit = if m < 4 { cfg.limits.hip_torque_nm } else { cfg.limits.wheel_torque_nm };
            if !(t.is_finite() && t.abs() <= limit) {
                return Err(format!("period {n}: motor {m} torque {t} (limit {limit}) mode {:?}", c.mode()));
            }
        }
        modes |= 1 << (u32::from(c.mode().code()) & 31);
        n += 1;
    }
    Ok((n, modes))
}
