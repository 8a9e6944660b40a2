//! `wheelleg._native`: Python bindings of wheelleg-core.
//!
//! Thin by design: every computation of the robot lives in the core; this crate
//! converts arguments, maps core errors to `ValueError`, and vectorises over numpy
//! arrays. The one exception is `sil_loop`: the simulation's closed loop (plant
//! emulation and truth logging around MuJoCo), host-only, so it lives here and not
//! in the crate that is flashed.

use pyo3::prelude::*;

mod ahrs;
mod controller;
mod errors;
mod fivebar;
mod gains;
mod protocol;
mod sil_loop;

/// The compiled core of wheelleg.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    ahrs::register(m)?;
    fivebar::register(m)?;
    controller::register(m)?;
    gains::register(m)?;
    protocol::register(m)?;
    sil_loop::register(m)?;
    Ok(())
}
