#![no_main]
//! The `dsl` fuzz target: `taskc_fuzz::front_end`, in fuzz/src/lib.rs.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    taskc_fuzz::front_end(data, taskc_lang::Syntax::Dsl);
});
