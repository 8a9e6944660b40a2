//! The calibration and configuration record kept in flash, with a CRC.
//!
//! Layout ([`RECORD_LEN`] bytes, little endian): magic `b"WLCF"`, `u16`
//! version ([`VERSION`]), `u16` payload length (38), payload — four `f32`
//! hip zero offsets (rad, motor frames: the reading at the "lying" stop,
//! `MotorMap::zero_rad`), `u16` control rate the record was written at (Hz),
//! `u8` flags (bit 0: hips calibrated, bit 1: IMU mounting calibrated), one
//! zero byte, the gyro's body-z scale error (`f32`, `gyro_scale::GyroScale`; zero and
//! flag bit 2 clear where never calibrated: the four zero bytes of before), three `f32` of the IMU mounting (rotation
//! vector, rad, `imu_mounting::ImuMounting`), two zero bytes — then the CRC-32
//! (ISO-HDLC, the zlib one) of everything before it. A version-1 record (the
//! same without the mounting, 24-byte payload) still loads: hips as stored,
//! the IMU uncalibrated.
//!
//! At boot the firmware reads the record ([`load`]): an erased sector (all
//! 0xFF) means "never written" and gives the defaults; anything else that
//! does not check out is **rejected** ([`StoreStatus::Corrupt`]): defaults,
//! and the corrupt-configuration reminder plays (`indicator`).

use crate::controller::io::MotorMap;
use crate::gyro_scale::{GyroScale, MAX_GYRO_SCALE_ERROR};
use crate::imu_mounting::ImuMounting;
use crc::{Crc, CRC_32_ISO_HDLC};

/// Bytes of one record.
pub const RECORD_LEN: usize = 8 + PAYLOAD_LEN + 4;
/// Record version written by this code.
pub const VERSION: u16 = 2;
const MAGIC: [u8; 4] = *b"WLCF";
const PAYLOAD_V1_LEN: usize = 4 * 4 + 2 + 2 + 4;
const PAYLOAD_LEN: usize = PAYLOAD_V1_LEN + 3 * 4 + 2;
const RECORD_V1_LEN: usize = 8 + PAYLOAD_V1_LEN + 4;
/// Largest accepted |IMU mounting rotation| per axis (rad): the level calibration
/// refuses more than 0.1 rad of tilt.
pub const MAX_MOUNTING_RAD: f32 = 0.5;
const CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);
/// Largest accepted |zero offset| (rad): a hip reading at the stop beyond
/// one turn of the output is not a calibration.
pub const MAX_ZERO_RAD: f32 = core::f32::consts::TAU;

/// What the record holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StoredConfig {
    /// Hip zero offsets (rad), `MotorMap::zero_rad[0..4]`.
    pub hip_zero_rad: [f32; 4],
    /// The hips were zero-calibrated on their stops (`calibration`).
    pub hips_calibrated: bool,
    /// Control rate the record was written at (Hz); informative.
    pub control_hz: u16,
    /// The IMU's mounting (`imu_mounting::LevelCalibration`), identity if never calibrated.
    pub imu_mounting: ImuMounting,
    /// The IMU mounting was calibrated on a level floor.
    pub imu_calibrated: bool,
    /// the gyro's body-z scale (`gyro_scale::TurnCalibration`), none if never calibrated.
    pub gyro_scale: GyroScale,
    /// The gyro's scale was calibrated on a turntable.
    pub gyro_calibrated: bool,
}

impl Default for StoredConfig {
    /// The seed robot's uncalibrated offsets (`MotorMap::default`).
    fn default() -> Self {
        let z = MotorMap::default().zero_rad;
        StoredConfig {
            hip_zero_rad: [z[0], z[1], z[2], z[3]],
            hips_calibrated: false,
            control_hz: 500,
            imu_mounting: ImuMounting::IDENTITY,
            imu_calibrated: false,
            gyro_scale: GyroScale::NONE,
            gyro_calibrated: false,
        }
    }
}

impl StoredConfig {
    /// `map` with the stored hip zero offsets.
    pub fn apply(&self, mut map: MotorMap) -> MotorMap {
        for (z, s) in map.zero_rad.iter_mut().zip(self.hip_zero_rad) {
            *z = s;
        }
        map
    }
}

/// Why a record was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StoreError {
    /// Fewer than [`RECORD_LEN`] bytes.
    Short,
    /// Not a wheelleg record.
    Magic,
    /// Written by another version of this code.
    Version(u16),
    /// The payload length field is wrong.
    Length(u16),
    /// The CRC does not match: torn write or flash decay.
    Crc {
        /// CRC in the record.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
    /// A zero offset is not finite or beyond [`MAX_ZERO_RAD`] (hip index), or
    /// (index 4 + axis) an IMU mounting axis not finite or beyond [`MAX_MOUNTING_RAD`],
    /// (index 7) the gyro scale error not finite or beyond `gyro_scale::MAX_GYRO_SCALE_ERROR`.
    Value(usize),
}

/// What the boot-time read found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StoreStatus {
    /// A good record.
    Loaded,
    /// The sector is erased: never written, defaults.
    Empty,
    /// A record that does not check out: defaults, and a reminder.
    Corrupt(StoreError),
}

/// The record of `config`.
pub fn encode(config: &StoredConfig) -> [u8; RECORD_LEN] {
    let mut out = [0u8; RECORD_LEN];
    let mut w = Writer { buf: &mut out, at: 0 };
    w.put(&MAGIC);
    w.put(&VERSION.to_le_bytes());
    w.put(&(PAYLOAD_LEN as u16).to_le_bytes());
    for z in config.hip_zero_rad {
        w.put(&z.to_le_bytes());
    }
    w.put(&config.control_hz.to_le_bytes());
    let flags = u8::from(config.hips_calibrated)
        | (u8::from(config.imu_calibrated) << 1)
        | (u8::from(config.gyro_calibrated) << 2);
    w.put(&[flags, 0]);
    w.put(&config.gyro_scale.z_error.to_le_bytes());
    for r in config.imu_mounting.rotvec_rad {
        w.put(&r.to_le_bytes());
    }
    w.put(&[0, 0]);
    let crc = CRC32.checksum(w.buf.get(..RECORD_LEN - 4).unwrap_or(&[]));
    w.put(&crc.to_le_bytes());
    out
}

/// The config in `bytes` (at least [`RECORD_LEN`], or a version-1 record's length;
/// extra bytes are ignored).
pub fn decode(bytes: &[u8]) -> Result<StoredConfig, StoreError> {
    let head = bytes.get(..8).ok_or(StoreError::Short)?;
    if head.get(..4) != Some(&MAGIC[..]) {
        return Err(StoreError::Magic);
    }
    let version = u16::from_le_bytes([byte(head, 4), byte(head, 5)]);
    let len = if version == 1 { RECORD_V1_LEN } else { RECORD_LEN };
    let rec = bytes.get(..len).ok_or(StoreError::Short)?;
    let u16_at = |i: usize| u16::from_le_bytes([byte(rec, i), byte(rec, i + 1)]);
    let u32_at = |i: usize| u32::from_le_bytes([byte(rec, i), byte(rec, i + 1), byte(rec, i + 2), byte(rec, i + 3)]);
    let stored = u32_at(len - 4);
    let computed = CRC32.checksum(rec.get(..len - 4).unwrap_or(&[]));
    if stored != computed {
        return Err(StoreError::Crc { stored, computed });
    }
    if version != VERSION && version != 1 {
        return Err(StoreError::Version(version));
    }
    if usize::from(u16_at(6)) != len - 12 {
        return Err(StoreError::Length(u16_at(6)));
    }
    let mut hip_zero_rad = [0.0f32; 4];
    for (k, z) in hip_zero_rad.iter_mut().enumerate() {
        *z = f32::from_bits(u32_at(8 + 4 * k));
        if !(z.abs() <= MAX_ZERO_RAD) {
            return Err(StoreError::Value(k));
        }
    }
    let mut rotvec = [0.0f32; 3];
    if version == VERSION {
        for (k, r) in rotvec.iter_mut().enumerate() {
            *r = f32::from_bits(u32_at(32 + 4 * k));
            if !(r.abs() <= MAX_MOUNTING_RAD) {
                return Err(StoreError::Value(4 + k));
            }
        }
    }
    let flags = byte(rec, 26);
    let gyro_calibrated = version == VERSION && flags & 4 != 0;
    let gyro_error = if gyro_calibrated { f32::from_bits(u32_at(28)) } else { 0.0 };
    if !(gyro_error.abs() <= MAX_GYRO_SCALE_ERROR) {
        return Err(StoreError::Value(7));
    }
    Ok(StoredConfig {
        hip_zero_rad,
        control_hz: u16_at(24),
        hips_calibrated: flags & 1 != 0,
        imu_mounting: ImuMounting::from_rotvec(rotvec),
        imu_calibrated: version == VERSION && flags & 2 != 0,
        gyro_scale: GyroScale::new(gyro_error),
        gyro_calibrated,
    })
}

/// Boot: the config to use and what was found.
pub fn load(bytes: &[u8]) -> (StoredConfig, StoreStatus) {
    if bytes.len() >= RECORD_LEN && bytes.iter().take(RECORD_LEN).all(|&b| b == 0xFF) {
        return (StoredConfig::default(), StoreStatus::Empty);
    }
    match decode(bytes) {
        Ok(c) => (c, StoreStatus::Loaded),
        Err(e) => (StoredConfig::default(), StoreStatus::Corrupt(e)),
    }
}

/// The record of a calibration: on the "lying" stop the joint coordinate q
/// is 0 (`io::HIP_STOP_RAD` in the leg frame), so the motor reading there is
/// its zero offset. The IMU mounting of `previous` is kept.
pub fn calibrated(previous: &StoredConfig, readings_at_stop_rad: [f32; 4], control_hz: u16) -> StoredConfig {
    StoredConfig { hip_zero_rad: readings_at_stop_rad, hips_calibrated: true, control_hz, ..*previous }
}

/// The record of a level calibration: `previous` with the new IMU mounting.
pub fn level_calibrated(previous: &StoredConfig, mounting: ImuMounting, control_hz: u16) -> StoredConfig {
    StoredConfig { imu_mounting: mounting, imu_calibrated: true, control_hz, ..*previous }
}

/// The record of a turntable calibration: `previous` with the gyro's new scale.
pub fn turn_calibrated(previous: &StoredConfig, scale: GyroScale, control_hz: u16) -> StoredConfig {
    StoredConfig { gyro_scale: scale, gyro_calibrated: true, control_hz, ..*previous }
}

fn byte(b: &[u8], i: usize) -> u8 {
    b.get(i).copied().unwrap_or(0)
}

struct Writer<'a> {
    buf: &'a mut [u8; RECORD_LEN],
    at: usize,
}

impl Writer<'_> {
    fn put(&mut self, bytes: &[u8]) {
        for &b in bytes {
            if let Some(slot) = self.buf.get_mut(self.at) {
                *slot = b;
            }
            self.at += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::float_cmp)]
    use super::*;
    use proptest::prelude::*;

    fn sample() -> StoredConfig {
        StoredConfig {
            hip_zero_rad: [0.01, -0.02, 0.31, -0.29],
            hips_calibrated: true,
            control_hz: 1000,
            imu_mounting: ImuMounting::from_rotvec([0.02, -0.03, 0.001]),
            imu_calibrated: true,
            gyro_scale: GyroScale::new(0.004),
            gyro_calibrated: true,
        }
    }

    #[test]
    fn round_trip_and_known_crc() {
        let rec = encode(&sample());
        assert_eq!(decode(&rec), Ok(sample()));
        assert_eq!(load(&rec), (sample(), StoreStatus::Loaded));
        // The CRC is the zlib one: crc32(b"123456789") = 0xCBF43926.
        assert_eq!(CRC32.checksum(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn erased_flash_gives_the_defaults_without_complaint() {
        let (c, status) = load(&[0xFF; 64]);
        assert_eq!(status, StoreStatus::Empty);
        assert_eq!(c, StoredConfig::default());
        assert_eq!(c.apply(MotorMap::default()), MotorMap::default());
    }

    #[test]
    fn a_torn_or_foreign_record_is_rejected() {
        let rec = encode(&sample());
        assert_eq!(load(&rec[..10]).1, StoreStatus::Corrupt(StoreError::Short));
        let mut bad = rec;
        bad[0] = b'X';
        assert_eq!(decode(&bad), Err(StoreError::Magic));
        // A torn write: the tail still erased.
        let mut torn = rec;
        torn[20..].fill(0xFF);
        assert!(matches!(load(&torn).1, StoreStatus::Corrupt(StoreError::Crc { .. })));
        // A consistent record of another version (CRC recomputed).
        let mut other = rec;
        other[4] = 3;
        let crc = CRC32.checksum(&other[..RECORD_LEN - 4]).to_le_bytes();
        other[RECORD_LEN - 4..].copy_from_slice(&crc);
        assert_eq!(decode(&other), Err(StoreError::Version(3)));
        // A consistent record with a NaN offset.
        let nan = encode(&StoredConfig { hip_zero_rad: [0.0, f32::NAN, 0.0, 0.0], ..sample() });
        assert_eq!(decode(&nan), Err(StoreError::Value(1)));
        assert_eq!(load(&nan).0, StoredConfig::default());
        // A mounting beyond what the level calibration accepts (a corrupted record).
        let far = encode(&StoredConfig { imu_mounting: ImuMounting::from_rotvec([0.0, 0.6, 0.0]), ..sample() });
        assert_eq!(decode(&far), Err(StoreError::Value(5)));
        // a gyro scale beyond what the turntable routine accepts.
        let big = encode(&StoredConfig { gyro_scale: GyroScale { z_error: 0.3 }, ..sample() });
        assert_eq!(decode(&big), Err(StoreError::Value(7)));
    }

    #[test]
    fn the_gyro_scale_rides_in_the_reserved_bytes_and_an_older_record_has_none() {
        // a record written before the turntable routine (bit 2 clear, zeros
        // where the scale is) loads with the gyro uncorrected, the rest as it was.
        let old = StoredConfig { gyro_scale: GyroScale::NONE, gyro_calibrated: false, ..sample() };
        let rec = encode(&old);
        assert_eq!(&rec[27..32], &[0u8; 5]);
        assert_eq!(decode(&rec), Ok(old));
        let c = turn_calibrated(&old, GyroScale::new(-0.008), 500);
        let back = decode(&encode(&c)).unwrap();
        assert!(back.gyro_calibrated && back.imu_calibrated && back.hips_calibrated);
        assert_eq!(back.gyro_scale.z_error, -0.008);
        assert_eq!(back.imu_mounting, sample().imu_mounting);
    }

    #[test]
    fn a_version_1_record_loads_with_the_imu_uncalibrated() {
        // A v1 record as the previous firmware wrote it: 36 bytes, 24-byte payload.
        let mut v1 = [0u8; RECORD_V1_LEN];
        v1[..4].copy_from_slice(b"WLCF");
        v1[4..6].copy_from_slice(&1u16.to_le_bytes());
        v1[6..8].copy_from_slice(&(PAYLOAD_V1_LEN as u16).to_le_bytes());
        for (k, z) in [0.01f32, -0.02, 0.31, -0.29].iter().enumerate() {
            v1[8 + 4 * k..12 + 4 * k].copy_from_slice(&z.to_le_bytes());
        }
        v1[24..26].copy_from_slice(&500u16.to_le_bytes());
        v1[26] = 1;
        let crc = CRC32.checksum(&v1[..RECORD_V1_LEN - 4]).to_le_bytes();
        v1[RECORD_V1_LEN - 4..].copy_from_slice(&crc);
        let (c, status) = load(&v1);
        assert_eq!(status, StoreStatus::Loaded);
        assert_eq!(c.hip_zero_rad, [0.01, -0.02, 0.31, -0.29]);
        assert!(c.hips_calibrated && !c.imu_calibrated);
        assert_eq!(c.imu_mounting, ImuMounting::IDENTITY);
    }

    #[test]
    fn the_offsets_reach_the_motor_map() {
        let map = sample().apply(MotorMap::default());
        assert_eq!(map.zero_rad, [0.01, -0.02, 0.31, -0.29, 0.0, 0.0]);
        assert_eq!(map.sign, MotorMap::default().sign);
        let c = calibrated(&sample(), [0.0, 0.001, -0.002, 0.0], 500);
        assert!(c.hips_calibrated);
        assert_eq!(c.imu_mounting, sample().imu_mounting, "a hip calibration keeps the mounting");
        let m = ImuMounting::from_rotvec([0.0, 0.01, 0.0]);
        let l = level_calibrated(&c, m, 500);
        assert!(l.imu_calibrated && l.hips_calibrated);
        assert_eq!((l.imu_mounting, l.hip_zero_rad), (m, c.hip_zero_rad));
    }

    proptest! {
        #[test]
        fn every_single_bit_flip_is_caught(bit in 0usize..RECORD_LEN * 8, z in prop::array::uniform4(-6.0f32..6.0)) {
            let good = StoredConfig { hip_zero_rad: z, ..sample() };
            let mut rec = encode(&good);
            prop_assert_eq!(decode(&rec), Ok(good));
            rec[bit / 8] ^= 1 << (bit % 8);
            prop_assert!(decode(&rec).is_err());
        }
    }
}
