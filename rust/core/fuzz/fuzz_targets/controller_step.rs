//! Fuzz target: `Controller::step` over arbitrary 40-byte periods (sensor
//! frame perturbations of a standing robot, command, period, raw f32
//! injection). Body and invariants: `tests/common/controller_step.rs`, shared
//! with the stable twin in `tests/fuzz_stable.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../tests/common/controller_step.rs"]
#[allow(dead_code)]
mod body;

fuzz_target!(|data: &[u8]| {
    if let Err(why) = body::controller_step_body(data) {
        panic!("{why}");
    }
});
