//! Fuzz target: the C620 feedback and command decoders. The body and its
//! invariants live in `wheelleg_core::protocol::fuzz_checks::c620_body`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(why) = wheelleg_core::protocol::fuzz_checks::c620_body(data) {
        panic!("{why}");
    }
});
