//! # wheelleg-core
//!
//! The controller of a two-wheeled, wheel-legged balancing robot with five-bar
//! legs, written once and run everywhere: flashed to the robot's STM32F4 and,
//! through `wheelleg._native`, driving the MuJoCo model in the SIL testbench.
//!
//! `no_std`, no allocation, no panics on any input, `f32` with `libm`.
//! Every public quantity is SI; names carry their unit (`_m`, `_rad`, `_nm`…).
//! Frames and signs are those of `docs/conventions.md`.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]

pub mod error;
pub mod fivebar;

pub use error::Error;
pub use fivebar::{FiveBar, Jacobian, LegPose, Point};
