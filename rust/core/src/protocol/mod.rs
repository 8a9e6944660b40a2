//! Wire protocols of the robot's buses: the CAN frame shared by the motor
//! codecs ([`can`]), the Xiaomi CyberGear hip motors ([`cybergear`], CAN2,
//! 29-bit ids), the DJI C620 wheel ESCs ([`c620`], CAN1, 11-bit ids), the
//! DJI DT7/DR16 remote's DBUS frame ([`dbus`], UART), and the BMI088 IMU's
//! registers and data blocks ([`bmi088`], SPI; its errors are
//! [`bmi088::Bmi088Error`], the policy below applies to the bus codecs).
//!
//! Every codec works both ways, so the SIL plant can speak the hardware's
//! language: the controller encodes commands and decodes feedback, the plant
//! decodes commands and encodes feedback.
//!
//! Policy, the same in every codec:
//! - decoders take arbitrary bytes and never panic; a frame that is short,
//!   long, has an id of the wrong kind or a field out of its legal range is
//!   rejected with a [`FrameError`] naming the field and the value — it is
//!   never partially acted on;
//! - encoders **reject** a physical input that is NaN/±inf or outside the
//!   range the wire can carry ([`FrameError::NonFinite`],
//!   [`FrameError::OutOfRange`]); they never clamp silently. A caller that
//!   wants saturation clamps first (e.g. [`cybergear::MotionCommand::clamped`],
//!   which also says whether it clamped);
//! - physical values are SI with the unit in the name, raw wire values are
//!   integers with `_raw` in the name.
//!
//! [`fuzz_checks`] holds the bodies of the fuzz targets (rust/core/fuzz/),
//! also run on stable by `tests/fuzz_stable.rs`.

pub mod bmi088;
pub mod bus_load;
pub mod c620;
pub mod can;
pub mod cybergear;
pub mod dbus;
pub mod fuzz_checks;

pub use can::{CanFrame, CanId};

use core::fmt;

/// Why a frame could not be decoded or a value could not be encoded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrameError {
    /// The frame has the wrong number of bytes.
    Length {
        /// Which frame (e.g. `"dbus"`, `"c620 feedback"`).
        frame: &'static str,
        /// Number of bytes the protocol requires.
        expected: u8,
        /// Number of bytes received (for CAN, the frame's `len` field).
        got: usize,
    },
    /// A CAN id of the wrong kind: standard where an extended one is
    /// required, or the other way round.
    IdKind {
        /// Which frame.
        frame: &'static str,
        /// `true` if the protocol uses 29-bit extended ids.
        expected_extended: bool,
    },
    /// A CAN id that is not valid (wider than 11/29 bits) or not one this
    /// codec handles.
    Id {
        /// Which frame.
        frame: &'static str,
        /// The raw id.
        id: u32,
    },
    /// A raw field of a frame is outside its legal range.
    FieldOutOfRange {
        /// Name of the field (e.g. `"dbus ch0"`, `"cybergear mode"`).
        field: &'static str,
        /// The raw value found.
        value: i32,
        /// Smallest legal raw value.
        min: i32,
        /// Largest legal raw value.
        max: i32,
    },
    /// A physical input to an encoder was NaN or ±inf.
    NonFinite {
        /// Name of the input with its unit suffix.
        name: &'static str,
        /// The value passed.
        value: f32,
    },
    /// A physical input to an encoder is outside what the wire can carry.
    OutOfRange {
        /// Name of the input with its unit suffix.
        name: &'static str,
        /// The value passed.
        value: f32,
        /// Smallest encodable value.
        min: f32,
        /// Largest encodable value.
        max: f32,
    },
}

impl FrameError {
    /// Short machine-friendly name of the variant (for counters and logs).
    pub fn name(&self) -> &'static str {
        match self {
            FrameError::Length { .. } => "length",
            FrameError::IdKind { .. } => "id_kind",
            FrameError::Id { .. } => "id",
            FrameError::FieldOutOfRange { .. } => "field_out_of_range",
            FrameError::NonFinite { .. } => "non_finite",
            FrameError::OutOfRange { .. } => "out_of_range",
        }
    }
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FrameError::Length { frame, expected, got } => {
                write!(f, "{frame} frame must have {expected} bytes, got {got}")
            }
            FrameError::IdKind { frame, expected_extended } => {
                let want = if expected_extended { "an extended (29-bit)" } else { "a standard (11-bit)" };
                write!(f, "{frame} frame needs {want} CAN id")
            }
            FrameError::Id { frame, id } => write!(f, "{frame} frame: CAN id {id:#x} is not valid here"),
            FrameError::FieldOutOfRange { field, value, min, max } => {
                write!(f, "{field} = {value} is outside [{min}, {max}]")
            }
            FrameError::NonFinite { name, value } => write!(f, "{name} must be finite, got {value}"),
            FrameError::OutOfRange { name, value, min, max } => {
                write!(f, "{name} = {value} is outside the encodable range [{min}, {max}]")
            }
        }
    }
}

#[cfg(feature = "std")]
extern crate std;

#[cfg(feature = "std")]
impl std::error::Error for FrameError {}

/// `Ok(value)` if `value` is finite and in `[min, max]`, else the error naming it.
pub(crate) fn check_range(name: &'static str, value: f32, min: f32, max: f32) -> Result<f32, FrameError> {
    if !value.is_finite() {
        Err(FrameError::NonFinite { name, value })
    } else if value < min || value > max {
        Err(FrameError::OutOfRange { name, value, min, max })
    } else {
        Ok(value)
    }
}

/// `Ok(())` if the raw `value` is in `[min, max]`, else the error naming it.
pub(crate) fn check_field(field: &'static str, value: i32, min: i32, max: i32) -> Result<(), FrameError> {
    if value < min || value > max {
        Err(FrameError::FieldOutOfRange { field, value, min, max })
    } else {
        Ok(())
    }
}

/// Linear map of `x ∈ [min, max]` onto `0..=65535`, rounded to nearest
/// (CyberGear manual §4.1.2: "[0 ~ 65535] corresponds to (min ~ max)").
/// `x` must already be range-checked; the result is clamped to be safe.
pub(crate) fn quantize_u16(x: f32, min: f32, max: f32) -> u16 {
    let t = (x - min) / (max - min) * 65535.0;
    // `as` from f32 saturates (NaN -> 0): never UB, never a panic.
    libm::roundf(t).clamp(0.0, 65535.0) as u16
}

/// Inverse of [`quantize_u16`]: `0 -> min`, `65535 -> max`.
pub(crate) fn dequantize_u16(raw: u16, min: f32, max: f32) -> f32 {
    min + f32::from(raw) * ((max - min) / 65535.0)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]
mod tests {
    use super::*;

    #[test]
    fn quantize_is_exact_inverse_of_dequantize_for_every_code() {
        let ranges = [
            (-4.0 * core::f32::consts::PI, 4.0 * core::f32::consts::PI),
            (-30.0, 30.0),
            (-12.0, 12.0),
            (0.0, 500.0),
            (0.0, 5.0),
        ];
        for (min, max) in ranges {
            for raw in 0..=u16::MAX {
                let x = dequantize_u16(raw, min, max);
                assert!(x >= min - 1e-5 && x <= max + 1e-5, "{x} out of [{min}, {max}]");
                assert_eq!(quantize_u16(x, min, max), raw, "range [{min}, {max}]");
            }
        }
    }

    #[test]
    fn quantize_ends_and_middle() {
        assert_eq!(quantize_u16(-12.0, -12.0, 12.0), 0);
        assert_eq!(quantize_u16(12.0, -12.0, 12.0), 65535);
        // 32767.5 rounds up: zero torque is 0x8000 (matches the public
        // Rust driver's expected id 0x0180_007F for torque 0, motor 0x7F).
        assert_eq!(quantize_u16(0.0, -12.0, 12.0), 0x8000);
    }

    #[test]
    fn errors_display_the_value() {
        extern crate std;
        use std::string::ToString;
        let e = check_range("torque_nm", 13.0, -12.0, 12.0).unwrap_err();
        assert_eq!(e.to_string(), "torque_nm = 13 is outside the encodable range [-12, 12]");
        let e = check_range("torque_nm", f32::NAN, -12.0, 12.0).unwrap_err();
        assert_eq!(e.name(), "non_finite");
        let e = check_field("dbus ch0", 2000, 364, 1684).unwrap_err();
        assert_eq!(e.to_string(), "dbus ch0 = 2000 is outside [364, 1684]");
    }
}
