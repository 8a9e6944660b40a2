//! `wheelleg._native`: Python bindings of wheelleg-core.
//!
//! Thin by design: every computation of the robot lives in the core; this crate
//! converts arguments, maps core errors to `ValueError`, and vectorises over numpy
//! arrays. `plant` exposes the emulated robot and its loop (crate wheelleg-sil,
//! host-only) to wheelleg.sim.Simulation.

use pyo3::prelude::*;

mod ahrs;
mod calibration;
mod controller;
mod errors;
mod fivebar;
mod gains;
mod gym;
mod plant;
mod protocol;

/// The compiled core of wheelleg.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    ahrs::register(m)?;
    fivebar::register(m)?;
    controller::register(m)?;
    gains::register(m)?;
    protocol::register(m)?;
    plant::register(m)?;
    gym::register(m)?;
    calibration::register(m)?;
    Ok(())
}
