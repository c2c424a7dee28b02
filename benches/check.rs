//! `taskc check` on the bundled tasks: read, parse, normalise, resolve and check, as the
//! command does it for one file (target: under 2 ms each).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use taskc_compiler::{FsLoader, check_path};

fn check_bundled(c: &mut Criterion) {
    let mut group = c.benchmark_group("check");
    for file in [
        "tasks/valve.task",
        "tasks/valve.toml",
        "tasks/pick_place.task",
        "tasks/pick_place.toml",
    ] {
        group.bench_function(file, |b| {
            b.iter(|| {
                let compilation =
                    check_path(black_box(Path::new(file)), &FsLoader).expect("bundled task");
                assert!(!compilation.has_errors());
                compilation
            })
        });
    }
    group.finish();
}

criterion_group!(benches, check_bundled);
criterion_main!(benches);
