#![no_main]
//! The Matrix Market reader must never panic, whatever the bytes.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = flowlqr::mtx::parse(std::path::Path::new("fuzz.mtx"), data);
});
