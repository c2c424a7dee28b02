#![no_main]
//! The `csv` fuzz target: `taskc_fuzz::csv`, in fuzz/src/lib.rs.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    taskc_fuzz::csv(data);
});
