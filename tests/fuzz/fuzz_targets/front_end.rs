//! Bytes as a T-code file (with an included library): what `tests/src/front_end.rs` says
//! must hold of the front end on any input, holds.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../src/front_end.rs"]
mod front_end;

fuzz_target!(|data: &[u8]| {
    front_end::holds(&String::from_utf8_lossy(data));
});
