//! Every saved fuzz finding in tests/fixtures/fuzz/<target>/ runs through its target's
//! function, without the fuzzer: `cargo test --manifest-path fuzz/Cargo.toml`.
//! (`bash fuzz/run.sh` runs the same files through the instrumented targets first.)

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

use taskc_lang::Syntax;

/// The slowest an input may be, as in fuzz/run.sh (`-timeout=1`); only checked when
/// `TASKC_FUZZ_TIMED=1` is set, for an optimised build (`cargo test --release`).
const LIMIT: Duration = Duration::from_secs(1);

#[test]
fn saved_findings_neither_panic_nor_take_over_a_second() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/fuzz");
    let targets: [(&str, fn(&[u8])); 4] = [
        ("dsl", |data| taskc_fuzz::front_end(data, Syntax::Dsl)),
        ("toml", |data| taskc_fuzz::front_end(data, Syntax::Toml)),
        ("csv", taskc_fuzz::csv),
        ("model", taskc_fuzz::model),
    ];
    let mut failures = Vec::new();
    let mut count = 0;
    let timed = std::env::var_os("TASKC_FUZZ_TIMED").is_some_and(|value| value == "1");
    for (target, run) in targets {
        let Ok(entries) = std::fs::read_dir(root.join(target)) else {
            continue;
        };
        let mut paths: Vec<_> = entries.map(|entry| entry.unwrap().path()).collect();
        paths.sort();
        for path in paths.into_iter().filter(|path| path.is_file()) {
            let data = std::fs::read(&path).unwrap();
            count += 1;
            let start = Instant::now();
            let outcome = catch_unwind(AssertUnwindSafe(|| run(&data)));
            let elapsed = start.elapsed();
            let name = format!("{target}/{}", path.file_name().unwrap().to_string_lossy());
            if outcome.is_err() {
                failures.push(format!("{name}: panicked"));
            } else if timed && elapsed > LIMIT {
                failures.push(format!("{name}: took {elapsed:.2?}"));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "of {count} saved findings:\n{}",
        failures.join("\n")
    );
}
