//! Fuzz target: the CyberGear feedback and command decoders. The body and its
//! invariants live in `wheelleg_core::protocol::fuzz_checks::cybergear_body`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(why) = wheelleg_core::protocol::fuzz_checks::cybergear_body(data) {
        panic!("{why}");
    }
});
