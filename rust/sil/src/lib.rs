//! The emulated robot and the SIL loop, written once: MuJoCo physics (reached through
//! bindings generated from MuJoCo's own headers, `mujoco_sys`), the robot's sensors in
//! each motor's frame with the bus quantisation, the IMU and the on-board AHRS, command
//! latency, motor envelopes, the codec-routed CAN bus with frame loss, device faults,
//! the DT7 remote link, disturbances, truth extraction, and the per-period sequence
//! `mj_step1` → readings → controller → actuation → `mj_step2`.
//!
//! The crate knows no Python: the controller and the random streams come in through
//! the [`plant::PeriodController`] and [`plant::Randomness`] traits (rust/py implements
//! them for the core controller, Python controllers and numpy's generators).

// Fixed-size arrays (MOTORS, DEVICES, FRAMES long) are indexed by counters over their own
// length; arrays whose size comes from the model go through checked accessors (mujoco.rs).
#![allow(clippy::indexing_slicing)]

pub mod actuator;
pub mod battery;
pub mod bus;
pub mod error;
pub mod imu;
pub mod layout;
pub mod mujoco;
#[rustfmt::skip]
#[allow(
    unsafe_code,
    missing_docs,
    non_upper_case_globals,
    non_camel_case_types,
    non_snake_case,
    dead_code,
    clippy::all,
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::missing_safety_doc
)]
pub mod mujoco_sys;
pub mod plant;
pub mod remote;
pub mod thermal;
pub mod timing;
pub mod truth;

pub use error::SilError;
