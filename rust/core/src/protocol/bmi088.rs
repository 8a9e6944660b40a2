//! Bosch BMI088 IMU on the RoboMaster development board C (SPI1): the pure,
//! host-testable half of the driver — registers, the init sequence as data,
//! chip-id and read-back checks, SPI framing, raw → SI scaling and the axis
//! mapping to the body frame. The firmware adds only the bus transfers and the
//! chip selects (rust/firmware/src/main.rs).
//!
//! Sources: Bosch BMI088 datasheet (BST-BMI088-DS001) register maps §5/§6;
//! DJI's C-board example (`RoboMaster/Development-Board-C-Examples`,
//! `BMI088driver.c`, `BMI088reg.h`, `INS_task.c`).
//!
//! - The BMI088 is two dies behind two chip selects: the accelerometer (CS
//!   PA4 on the C board) and the gyro (CS PB0), SPI mode 0 or 3, ≤ 10 MHz.
//! - SPI read: first byte `reg | 0x80`; the **accelerometer** then returns
//!   one dummy byte before the data, the gyro does not ([`payload_offset`]).
//!   Write: `reg & 0x7F`, value.
//! - After power-up and after a soft reset the accelerometer is in I²C mode
//!   until it sees a rising edge on its CS: hence the dummy reads of
//!   [`INIT_SEQUENCE`]. It also powers up **suspended**: `ACC_PWR_CTRL` = 4
//!   and `ACC_PWR_CONF` = 0 turn it on.
//! - Configuration here: accelerometer ±6 g (DJI's example uses ±3 g, which
//!   a jumping robot's landings saturate), 800 Hz output, normal filter
//!   (≈ 140 Hz); gyro ±2000 °/s, 1000 Hz output, 116 Hz filter (DJI's
//!   choice). Both filters are below the 250 Hz Nyquist rate of the 500 Hz
//!   control loop that samples them.
//! - Data: six bytes from `ACC_X_LSB` (0x12) or `RATE_X_LSB` (0x02): x, y, z,
//!   each a little-endian `i16`.
//!
//! Axis mapping ([`CHIP_TO_BODY`]): the chip sits rotated by 90° on the
//! board; DJI's `BMI088_BOARD_INSTALL_SPIN_MATRIX` {{0,1,0},{−1,0,0},{0,0,1}}
//! maps chip axes to the board frame (board x = chip y, board y = −chip x,
//! z up). This constant assumes the board is mounted **flat, component side
//! up, board x (as DJI defines it) pointing forward** — body x forward, y
//! left, z up (docs/conventions.md). Another mounting needs another constant;
//! check on the robot: resting nose down must read positive pitch about +y
//! (accelerometer x negative), left side up positive roll (accelerometer y
//! positive).

use core::fmt;

/// SPI read flag, or-ed into the register address.
pub const SPI_READ: u8 = 0x80;
/// Soft-reset command (both dies).
pub const SOFTRESET_CMD: u8 = 0xB6;

/// Accelerometer chip id register.
pub const ACC_CHIP_ID: u8 = 0x00;
/// Value of [`ACC_CHIP_ID`].
pub const ACC_CHIP_ID_VALUE: u8 = 0x1E;
/// Accelerometer error register (bit 0: fatal, bits 2..4: config error).
pub const ACC_ERR_REG: u8 = 0x02;
/// First data register: x LSB; x, y, z follow, 6 bytes.
pub const ACC_X_LSB: u8 = 0x12;
/// Temperature MSB (LSB at 0x23).
pub const TEMP_MSB: u8 = 0x22;
/// Output data rate and filter.
pub const ACC_CONF: u8 = 0x40;
/// Measurement range.
pub const ACC_RANGE: u8 = 0x41;
/// Power mode: 0x00 active, 0x03 suspend.
pub const ACC_PWR_CONF: u8 = 0x7C;
/// Power: 0x04 accelerometer on, 0x00 off.
pub const ACC_PWR_CTRL: u8 = 0x7D;
/// Soft reset (write [`SOFTRESET_CMD`]).
pub const ACC_SOFTRESET: u8 = 0x7E;

/// Gyro chip id register.
pub const GYRO_CHIP_ID: u8 = 0x00;
/// Value of [`GYRO_CHIP_ID`].
pub const GYRO_CHIP_ID_VALUE: u8 = 0x0F;
/// First data register: rate x LSB; x, y, z follow, 6 bytes.
pub const GYRO_RATE_X_LSB: u8 = 0x02;
/// Measurement range.
pub const GYRO_RANGE: u8 = 0x0F;
/// Output data rate and filter bandwidth (bit 7 reads back 1).
pub const GYRO_BANDWIDTH: u8 = 0x10;
/// Power mode: 0x00 normal.
pub const GYRO_LPM1: u8 = 0x11;
/// Soft reset (write [`SOFTRESET_CMD`]).
pub const GYRO_SOFTRESET: u8 = 0x14;

/// `ACC_CONF`: bit 7 must be 1, bandwidth "normal" (0xA << 4), ODR 800 Hz (0x0B).
pub const ACC_CONF_VALUE: u8 = 0xAB;
/// `ACC_RANGE` code of ±6 g (0 = ±3, 1 = ±6, 2 = ±12, 3 = ±24 g).
pub const ACC_RANGE_VALUE: u8 = 0x01;
/// Full scale of [`ACC_RANGE_VALUE`] (g).
pub const ACC_FULL_SCALE_G: f32 = 6.0;
/// `GYRO_RANGE` code of ±2000 °/s.
pub const GYRO_RANGE_VALUE: u8 = 0x00;
/// Full scale of [`GYRO_RANGE_VALUE`] (°/s).
pub const GYRO_FULL_SCALE_DPS: f32 = 2000.0;
/// `GYRO_BANDWIDTH`: 1000 Hz ODR, 116 Hz filter (code 2), bit 7 set.
pub const GYRO_BANDWIDTH_VALUE: u8 = 0x82;

/// Standard gravity used by the datasheet's g (m/s²).
pub const STANDARD_GRAVITY_M_S2: f32 = 9.80665;
/// Accelerometer scale at ±6 g: (6 g / 32768) per LSB (m/s²).
pub const ACCEL_M_S2_PER_LSB: f32 = ACC_FULL_SCALE_G * STANDARD_GRAVITY_M_S2 / 32768.0;
/// Gyro scale at ±2000 °/s: 1/16.384 °/s per LSB, in rad/s.
pub const GYRO_RAD_S_PER_LSB: f32 = GYRO_FULL_SCALE_DPS / 32768.0 * (core::f32::consts::PI / 180.0);

/// Bytes of one data block (x, y, z as `i16` LE).
pub const DATA_LEN: usize = 6;

/// Chip axes → body axes (x forward, y left, z up): `body = CHIP_TO_BODY · chip`.
/// DJI's board spin matrix, board mounted flat with board x forward (module doc).
pub const CHIP_TO_BODY: [[f32; 3]; 3] = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];

/// One of the two dies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Chip {
    /// The accelerometer (CS PA4).
    Accel,
    /// The gyro (CS PB0).
    Gyro,
}

impl Chip {
    /// Short name for logs.
    pub fn name(&self) -> &'static str {
        match self {
            Chip::Accel => "accel",
            Chip::Gyro => "gyro",
        }
    }
}

/// Why the IMU did not deliver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bmi088Error {
    /// The chip id register did not read the expected value (absent chip,
    /// broken bus, accelerometer still in I²C mode).
    ChipId {
        /// Which die.
        chip: Chip,
        /// The datasheet value.
        expected: u8,
        /// What was read.
        got: u8,
    },
    /// A configuration register did not read back what was written.
    Verify {
        /// Which die.
        chip: Chip,
        /// Register address.
        reg: u8,
        /// Value written.
        wrote: u8,
        /// Value read back.
        read: u8,
    },
    /// A received buffer has the wrong length.
    Length {
        /// Bytes expected.
        expected: usize,
        /// Bytes received.
        got: usize,
    },
    /// The SPI transfer itself failed (reported by the transport).
    Bus {
        /// Which die was selected.
        chip: Chip,
    },
}

impl Bmi088Error {
    /// Short machine-friendly name of the variant (for counters and logs).
    pub fn name(&self) -> &'static str {
        match self {
            Bmi088Error::ChipId { .. } => "chip_id",
            Bmi088Error::Verify { .. } => "verify",
            Bmi088Error::Length { .. } => "length",
            Bmi088Error::Bus { .. } => "bus",
        }
    }
}

impl fmt::Display for Bmi088Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Bmi088Error::ChipId { chip, expected, got } => {
                write!(f, "bmi088 {} chip id {got:#04x}, expected {expected:#04x}", chip.name())
            }
            Bmi088Error::Verify { chip, reg, wrote, read } => {
                write!(f, "bmi088 {} register {reg:#04x} reads {read:#04x} after writing {wrote:#04x}", chip.name())
            }
            Bmi088Error::Length { expected, got } => write!(f, "bmi088 block must have {expected} bytes, got {got}"),
            Bmi088Error::Bus { chip } => write!(f, "bmi088 {} SPI transfer failed", chip.name()),
        }
    }
}

#[cfg(feature = "std")]
extern crate std;

#[cfg(feature = "std")]
impl std::error::Error for Bmi088Error {}

/// One step of the power-up sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitOp {
    /// Read the chip id and ignore it: the CS edge puts the accelerometer
    /// into SPI mode.
    DummyRead,
    /// Read the chip id; it must be the datasheet value ([`check_chip_id`]).
    CheckChipId,
    /// Write `value` to `reg`; if `verify`, read it back and compare.
    Write {
        /// Register address.
        reg: u8,
        /// Value.
        value: u8,
        /// Read back and compare (not for reset commands).
        verify: bool,
    },
}

/// A step of [`INIT_SEQUENCE`]: on `chip`, do `op`, then wait `wait_us`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InitStep {
    /// Which die.
    pub chip: Chip,
    /// What to do.
    pub op: InitOp,
    /// Wait after the step (µs).
    pub wait_us: u32,
}

const fn step(chip: Chip, op: InitOp, wait_us: u32) -> InitStep {
    InitStep { chip, op, wait_us }
}

const fn write(chip: Chip, reg: u8, value: u8, verify: bool, wait_us: u32) -> InitStep {
    step(chip, InitOp::Write { reg, value, verify }, wait_us)
}

/// The power-up sequence, in order. Waits: the datasheet's 1 ms (accel) and
/// 30 ms (gyro) after a soft reset, taken as 50 ms; 5 ms after each
/// accelerometer power write (it needs ≥ 450 µs between writes while
/// suspended); 1 ms after each configuration write.
pub const INIT_SEQUENCE: [InitStep; 14] = [
    step(Chip::Accel, InitOp::DummyRead, 1_000),
    write(Chip::Accel, ACC_SOFTRESET, SOFTRESET_CMD, false, 50_000),
    step(Chip::Accel, InitOp::DummyRead, 1_000),
    step(Chip::Accel, InitOp::CheckChipId, 0),
    write(Chip::Accel, ACC_PWR_CTRL, 0x04, true, 5_000),
    write(Chip::Accel, ACC_PWR_CONF, 0x00, true, 5_000),
    write(Chip::Accel, ACC_CONF, ACC_CONF_VALUE, true, 1_000),
    write(Chip::Accel, ACC_RANGE, ACC_RANGE_VALUE, true, 1_000),
    write(Chip::Gyro, GYRO_SOFTRESET, SOFTRESET_CMD, false, 50_000),
    step(Chip::Gyro, InitOp::CheckChipId, 0),
    write(Chip::Gyro, GYRO_RANGE, GYRO_RANGE_VALUE, true, 1_000),
    write(Chip::Gyro, GYRO_BANDWIDTH, GYRO_BANDWIDTH_VALUE, true, 1_000),
    write(Chip::Gyro, GYRO_LPM1, 0x00, true, 1_000),
    // Re-check the id last: a gyro that dropped off during configuration fails here.
    step(Chip::Gyro, InitOp::CheckChipId, 0),
];

/// The chip id register of `chip` and its expected value.
pub const fn chip_id_register(chip: Chip) -> (u8, u8) {
    match chip {
        Chip::Accel => (ACC_CHIP_ID, ACC_CHIP_ID_VALUE),
        Chip::Gyro => (GYRO_CHIP_ID, GYRO_CHIP_ID_VALUE),
    }
}

/// `Ok` if `got` is the chip id of `chip`.
pub fn check_chip_id(chip: Chip, got: u8) -> Result<(), Bmi088Error> {
    let (_, expected) = chip_id_register(chip);
    if got == expected {
        Ok(())
    } else {
        Err(Bmi088Error::ChipId { chip, expected, got })
    }
}

/// `Ok` if register `reg` read back `read` after writing `wrote`.
pub fn check_written(chip: Chip, reg: u8, wrote: u8, read: u8) -> Result<(), Bmi088Error> {
    if read == wrote {
        Ok(())
    } else {
        Err(Bmi088Error::Verify { chip, reg, wrote, read })
    }
}

/// First byte of a read of `reg`.
pub const fn read_header(reg: u8) -> u8 {
    reg | SPI_READ
}

/// The two bytes of a write of `value` to `reg`.
pub const fn write_frame(reg: u8, value: u8) -> [u8; 2] {
    [reg & !SPI_READ, value]
}

/// Where the data starts in the received bytes of a read: after the address
/// byte, and for the accelerometer after its dummy byte.
pub const fn payload_offset(chip: Chip) -> usize {
    match chip {
        Chip::Accel => 2,
        Chip::Gyro => 1,
    }
}

/// Length of the transfer that reads `n` data bytes from `chip`.
pub const fn transfer_len(chip: Chip, n: usize) -> usize {
    payload_offset(chip) + n
}

/// The data bytes of a received transfer of [`transfer_len`]`(chip, n)` bytes.
pub fn payload(chip: Chip, rx: &[u8], n: usize) -> Result<&[u8], Bmi088Error> {
    let expected = transfer_len(chip, n);
    if rx.len() != expected {
        return Err(Bmi088Error::Length { expected, got: rx.len() });
    }
    rx.get(payload_offset(chip)..).ok_or(Bmi088Error::Length { expected, got: rx.len() })
}

/// x, y, z of a 6-byte data block (little-endian `i16` each).
pub fn decode_raw(block: &[u8]) -> Result<[i16; 3], Bmi088Error> {
    match block {
        &[x0, x1, y0, y1, z0, z1] => {
            Ok([i16::from_le_bytes([x0, x1]), i16::from_le_bytes([y0, y1]), i16::from_le_bytes([z0, z1])])
        }
        _ => Err(Bmi088Error::Length { expected: DATA_LEN, got: block.len() }),
    }
}

/// Specific force in the chip frame (m/s²) of raw counts at ±6 g.
pub fn accel_m_s2(raw: [i16; 3]) -> [f32; 3] {
    raw.map(|r| f32::from(r) * ACCEL_M_S2_PER_LSB)
}

/// Angular rate in the chip frame (rad/s) of raw counts at ±2000 °/s.
pub fn gyro_rad_s(raw: [i16; 3]) -> [f32; 3] {
    raw.map(|r| f32::from(r) * GYRO_RAD_S_PER_LSB)
}

/// A chip-frame vector in the body frame ([`CHIP_TO_BODY`]).
pub fn chip_to_body(v: [f32; 3]) -> [f32; 3] {
    let [[a, b, c], [d, e, f], [g, h, i]] = CHIP_TO_BODY;
    let [x, y, z] = v;
    [a * x + b * y + c * z, d * x + e * y + f * z, g * x + h * y + i * z]
}

/// One IMU sample in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Angular rate (rad/s), body frame.
    pub gyro_rad_s: [f32; 3],
    /// Specific force (m/s²), body frame: +g on z when level and at rest.
    pub accel_m_s2: [f32; 3],
    /// A raw value sat at the end of its range (±6 g or ±2000 °/s): the
    /// sample is clipped.
    pub saturated: bool,
}

/// The body-frame sample of an accelerometer and a gyro data block (6 bytes
/// each, as read from [`ACC_X_LSB`] and [`GYRO_RATE_X_LSB`]).
pub fn decode_sample(accel_block: &[u8], gyro_block: &[u8]) -> Result<ImuSample, Bmi088Error> {
    let a = decode_raw(accel_block)?;
    let g = decode_raw(gyro_block)?;
    let clipped = |r: &i16| *r == i16::MAX || *r == i16::MIN;
    Ok(ImuSample {
        gyro_rad_s: chip_to_body(gyro_rad_s(g)),
        accel_m_s2: chip_to_body(accel_m_s2(a)),
        saturated: a.iter().any(clipped) || g.iter().any(clipped),
    })
}

/// Die temperature (°C) from the two bytes read at [`TEMP_MSB`] (MSB, LSB):
/// an 11-bit two's-complement value, 0.125 °C per LSB, 0 = 23 °C.
pub fn decode_temperature_c(block: &[u8]) -> Result<f32, Bmi088Error> {
    let &[msb, lsb] = block else {
        return Err(Bmi088Error::Length { expected: 2, got: block.len() });
    };
    let raw = (u16::from(msb) << 3) | (u16::from(lsb) >> 5);
    let signed = if raw > 1023 { i32::from(raw) - 2048 } else { i32::from(raw) };
    Ok(signed as f32 * 0.125 + 23.0)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn scale_factors_match_the_datasheet() {
        // Datasheet: accel_mg = raw / 32768 · 1000 · 2^(range + 1) · 1.5, range 1 → 6 g.
        let six_g = 2f32.powi(i32::from(ACC_RANGE_VALUE) + 1) * 1.5;
        assert_eq!(six_g, ACC_FULL_SCALE_G);
        // 1 g = 5461.33 LSB at ±6 g.
        assert!((accel_m_s2([5461, 0, 0])[0] - 9.8055).abs() < 1e-3);
        assert!((accel_m_s2([i16::MAX, 0, 0])[0] - 58.838).abs() < 1e-3);
        assert!((accel_m_s2([i16::MIN, 0, 0])[0] + 6.0 * STANDARD_GRAVITY_M_S2).abs() < 1e-4);
        // Gyro: 16.384 LSB per °/s → 16384 LSB = 1000 °/s = 17.4533 rad/s.
        assert!((gyro_rad_s([16384, 0, 0])[0] - 17.453_293).abs() < 1e-4);
        assert!((gyro_rad_s([0, -164, 0])[1] + 10.0_f32.to_radians() * 1.000_977).abs() < 1e-5);
    }

    #[test]
    fn decodes_little_endian_blocks() {
        assert_eq!(decode_raw(&[0x00, 0x80, 0xFF, 0x7F, 0x01, 0x00]).unwrap(), [i16::MIN, i16::MAX, 1]);
        assert_eq!(decode_raw(&[0x34, 0x12, 0xFE, 0xFF, 0x00, 0x00]).unwrap(), [0x1234, -2, 0]);
        assert_eq!(decode_raw(&[0; 5]), Err(Bmi088Error::Length { expected: 6, got: 5 }));
        assert_eq!(decode_raw(&[0; 7]), Err(Bmi088Error::Length { expected: 6, got: 7 }));
    }

    #[test]
    fn board_flat_and_at_rest_reads_plus_g_on_body_z() {
        // 1 g on chip z: raw 5461 → +9.81 m/s² on body z; gyro still.
        let s = decode_sample(&[0, 0, 0, 0, 0x55, 0x15], &[0; 6]).unwrap();
        assert_eq!(s.accel_m_s2[0], 0.0);
        assert_eq!(s.accel_m_s2[1], 0.0);
        assert!((s.accel_m_s2[2] - 9.8055).abs() < 1e-3);
        assert!(!s.saturated);
    }

    #[test]
    fn chip_axes_map_to_the_body_frame() {
        // DJI's spin matrix: body x = chip y, body y = −chip x, body z = chip z.
        assert_eq!(chip_to_body([1.0, 0.0, 0.0]), [0.0, -1.0, 0.0]);
        assert_eq!(chip_to_body([0.0, 1.0, 0.0]), [1.0, 0.0, 0.0]);
        assert_eq!(chip_to_body([0.0, 0.0, 1.0]), [0.0, 0.0, 1.0]);
        // A proper rotation (det +1), not a reflection.
        let [[a, b, c], [d, e, f], [g, h, i]] = CHIP_TO_BODY;
        assert_eq!(a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g), 1.0);
        // Gyro 1000 °/s about chip y = rolling about body x.
        let s = decode_sample(&[0; 6], &[0, 0, 0x00, 0x40, 0, 0]).unwrap();
        assert!((s.gyro_rad_s[0] - 17.453_293).abs() < 1e-4);
        assert_eq!(s.gyro_rad_s[1], 0.0);
    }

    #[test]
    fn saturation_is_flagged() {
        assert!(decode_sample(&[0xFF, 0x7F, 0, 0, 0, 0], &[0; 6]).unwrap().saturated);
        assert!(decode_sample(&[0; 6], &[0, 0, 0, 0, 0x00, 0x80]).unwrap().saturated);
        assert!(!decode_sample(&[0xFE, 0x7F, 0, 0, 0, 0], &[0; 6]).unwrap().saturated);
    }

    #[test]
    fn spi_framing() {
        assert_eq!(read_header(ACC_CHIP_ID), 0x80);
        assert_eq!(read_header(ACC_X_LSB), 0x92);
        assert_eq!(read_header(GYRO_RATE_X_LSB), 0x82);
        assert_eq!(write_frame(ACC_SOFTRESET, SOFTRESET_CMD), [0x7E, 0xB6]);
        assert_eq!(write_frame(0xFD, 0x04), [0x7D, 0x04]);
        // The accelerometer's reply: address echo, dummy byte, then data.
        assert_eq!(transfer_len(Chip::Accel, 6), 8);
        assert_eq!(transfer_len(Chip::Gyro, 6), 7);
        let rx = [0xFF, 0xAA, 1, 2, 3, 4, 5, 6];
        assert_eq!(payload(Chip::Accel, &rx, 6).unwrap(), &[1, 2, 3, 4, 5, 6]);
        assert_eq!(payload(Chip::Gyro, &rx[1..], 6).unwrap(), &[1, 2, 3, 4, 5, 6]);
        assert_eq!(payload(Chip::Gyro, &rx, 6), Err(Bmi088Error::Length { expected: 7, got: 8 }));
        // Chip id through the accelerometer framing: [echo, dummy, id].
        assert_eq!(payload(Chip::Accel, &[0, 0, 0x1E], 1).unwrap(), &[0x1E]);
    }

    #[test]
    fn chip_ids_and_read_back() {
        assert_eq!(check_chip_id(Chip::Accel, 0x1E), Ok(()));
        assert_eq!(check_chip_id(Chip::Gyro, 0x0F), Ok(()));
        // A missing chip reads 0x00 or 0xFF (MISO floating or pulled).
        assert_eq!(
            check_chip_id(Chip::Accel, 0xFF),
            Err(Bmi088Error::ChipId { chip: Chip::Accel, expected: 0x1E, got: 0xFF })
        );
        assert_eq!(check_chip_id(Chip::Gyro, 0x1E).unwrap_err().name(), "chip_id");
        let e = check_written(Chip::Accel, ACC_RANGE, 0x01, 0x00).unwrap_err();
        extern crate std;
        use std::string::ToString;
        assert_eq!(e.to_string(), "bmi088 accel register 0x41 reads 0x00 after writing 0x01");
        assert_eq!(check_chip_id(Chip::Gyro, 0).unwrap_err().to_string(), "bmi088 gyro chip id 0x00, expected 0x0f");
    }

    #[test]
    fn init_sequence_shape() {
        // Accelerometer first, woken into SPI mode before and after its reset.
        assert_eq!(INIT_SEQUENCE[0], InitStep { chip: Chip::Accel, op: InitOp::DummyRead, wait_us: 1_000 });
        assert_eq!(INIT_SEQUENCE[2].op, InitOp::DummyRead);
        // Every configuration write is verified, every reset is not.
        for s in INIT_SEQUENCE {
            if let InitOp::Write { reg, value, verify } = s.op {
                let reset = value == SOFTRESET_CMD && (reg == ACC_SOFTRESET || reg == GYRO_SOFTRESET);
                assert_eq!(verify, !reset, "{s:?}");
                if reset {
                    assert!(s.wait_us >= 30_000);
                }
                assert!(reg < 0x80);
            }
        }
        let writes = |chip| {
            INIT_SEQUENCE.iter().filter_map(move |s| match s.op {
                InitOp::Write { reg, value, verify: true } if s.chip == chip => Some((reg, value)),
                _ => None,
            })
        };
        assert!(writes(Chip::Accel).eq([(0x7D, 0x04), (0x7C, 0x00), (0x40, 0xAB), (0x41, 0x01)]));
        assert!(writes(Chip::Gyro).eq([(0x0F, 0x00), (0x10, 0x82), (0x11, 0x00)]));
        // Both ids are checked; total boot time.
        for chip in [Chip::Accel, Chip::Gyro] {
            assert!(INIT_SEQUENCE.iter().any(|s| s.chip == chip && s.op == InitOp::CheckChipId));
        }
        let total_us: u32 = INIT_SEQUENCE.iter().map(|s| s.wait_us).sum();
        assert_eq!(total_us, 117_000);
    }

    #[test]
    fn temperature() {
        assert_eq!(decode_temperature_c(&[0x00, 0x00]).unwrap(), 23.0);
        assert_eq!(decode_temperature_c(&[0x08, 0x00]).unwrap(), 31.0); // 64 · 0.125 + 23
        assert_eq!(decode_temperature_c(&[0x00, 0x20]).unwrap(), 23.125);
        assert_eq!(decode_temperature_c(&[0xFF, 0xE0]).unwrap(), 22.875); // −1
        assert_eq!(decode_temperature_c(&[0x80, 0x00]).unwrap(), -105.0); // −1024
        assert!(decode_temperature_c(&[0]).is_err());
    }

    proptest! {
        #[test]
        fn any_bytes_decode_or_fail_cleanly(a in proptest::collection::vec(any::<u8>(), 0..10),
                                            g in proptest::collection::vec(any::<u8>(), 0..10)) {
            match decode_sample(&a, &g) {
                Ok(s) => {
                    prop_assert!(a.len() == 6 && g.len() == 6);
                    prop_assert!(s.accel_m_s2.iter().all(|v| v.is_finite() && v.abs() <= 6.0 * STANDARD_GRAVITY_M_S2 + 1e-3));
                    prop_assert!(s.gyro_rad_s.iter().all(|v| v.is_finite() && v.abs() <= 34.91));
                }
                Err(e) => prop_assert_eq!(e.name(), "length"),
            }
        }

        #[test]
        fn round_trip_raw(x in any::<i16>(), y in any::<i16>(), z in any::<i16>()) {
            let mut b = [0u8; 6];
            for (chunk, v) in b.chunks_exact_mut(2).zip([x, y, z]) {
                chunk.copy_from_slice(&v.to_le_bytes());
            }
            prop_assert_eq!(decode_raw(&b).unwrap(), [x, y, z]);
        }
    }
}
