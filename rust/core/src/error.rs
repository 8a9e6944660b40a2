//! The one error type of the core: `Copy`, allocation-free, and it names the
//! bad value so a log line (or a Python `ValueError`) says what went wrong.

use core::fmt;

/// Why a core computation refused its input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Error {
    /// An input was NaN or ±inf.
    NonFinite {
        /// Name of the input, with its unit suffix (e.g. `"phi1_rad"`).
        name: &'static str,
        /// The value that was passed.
        value: f32,
    },
    /// A parameter is outside the range that makes physical sense.
    OutOfRange {
        /// Name of the parameter, with its unit suffix.
        name: &'static str,
        /// The value that was passed.
        value: f32,
        /// Smallest accepted value.
        min: f32,
        /// Largest accepted value.
        max: f32,
    },
    /// The knee circles (radius L2 about B, L3 about D) do not meet: the hip
    /// angles describe a pose the linkage cannot take.
    Unreachable {
        /// Distance B–D (m).
        bd_m: f32,
        /// Smallest B–D distance at which the circles meet, |L2 − L3| (m).
        min_m: f32,
        /// Largest B–D distance at which the circles meet, L2 + L3 (m).
        max_m: f32,
    },
    /// The requested wheel-axle position (L0, φ0) is out of the leg's reach.
    OutOfWorkspace {
        /// Requested virtual leg length (m).
        l0_m: f32,
        /// Requested virtual leg angle (rad).
        phi0_rad: f32,
    },
    /// The pose is (numerically) singular: the Jacobian cannot be used.
    Singular {
        /// Which quantity vanished (e.g. `"sin(phi3 - phi2)"`, `"det J"`).
        what: &'static str,
        /// Its value.
        value: f32,
    },
    /// A result overflowed f32 although its inputs were finite.
    Overflow {
        /// Name of the output that overflowed.
        name: &'static str,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::NonFinite { name, value } => write!(f, "{name} must be finite, got {value}"),
            Error::OutOfRange { name, value, min, max } => {
                write!(f, "{name} = {value} is outside [{min}, {max}]")
            }
            Error::Unreachable { bd_m, min_m, max_m } => {
                write!(f, "unreachable leg pose: knee distance |BD| = {bd_m} m is outside [{min_m}, {max_m}] m")
            }
            Error::OutOfWorkspace { l0_m, phi0_rad } => {
                write!(f, "leg pose out of workspace: l0 = {l0_m} m, phi0 = {phi0_rad} rad cannot be reached")
            }
            Error::Singular { what, value } => {
                write!(f, "singular leg pose: {what} = {value} is too close to zero")
            }
            Error::Overflow { name } => write!(f, "{name} overflowed f32"),
        }
    }
}

#[cfg(feature = "std")]
extern crate std;

#[cfg(feature = "std")]
impl std::error::Error for Error {}

/// Returns `Ok(value)` when `value` is finite, else a [`Error::NonFinite`] naming it.
pub(crate) fn finite(name: &'static str, value: f32) -> Result<f32, Error> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NonFinite { name, value })
    }
}

/// Returns `Ok(value)` when `value` is finite, else a [`Error::Overflow`] naming it.
pub(crate) fn finite_output(name: &'static str, value: f32) -> Result<f32, Error> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::Overflow { name })
    }
}
