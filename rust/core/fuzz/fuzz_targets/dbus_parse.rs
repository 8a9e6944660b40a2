//! Fuzz target: the DBUS parser (any length, any bytes). The body and its
//! invariants live in `wheelleg_core::protocol::fuzz_checks::dbus_body`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(why) = wheelleg_core::protocol::fuzz_checks::dbus_body(data) {
        panic!("{why}");
    }
});
