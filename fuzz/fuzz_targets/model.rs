#![no_main]
//! The `model` fuzz target: `taskc_fuzz::model`, in fuzz/src/lib.rs.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    taskc_fuzz::model(data);
});
