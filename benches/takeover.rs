//! `taskc eval TASK --trials 100 --takeover` as the command runs it, on both scenes: for
//! alpha = 0, 0.5 and 1, training, 100 situations inside the demonstrated range, 100 beyond
//! it and 100 takeover trials, the trials in parallel (target: <= 2 s on 2 cores).

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use taskc_compiler::{FsLoader, compile_path};
use taskc_eval::Trials;

fn takeover(c: &mut Criterion) {
    let mut group = c.benchmark_group("takeover");
    group.sample_size(10);
    for task in ["valve_sim", "pick_place"] {
        let path = format!("tasks/{task}.task");
        let lowered = compile_path(Path::new(&path), &FsLoader)
            .expect("bundled task")
            .lowered
            .expect("the task lowers");
        let trials = Trials {
            count: 100,
            takeover: true,
        };
        group.bench_function(format!("{task}, eval --trials 100 --takeover"), |b| {
            b.iter(|| {
                taskc_eval::evaluate(
                    &lowered.plan,
                    &lowered.program,
                    &lowered.demonstrations,
                    &[0.0, 0.5, 1.0],
                    trials,
                )
                .into_iter()
                .map(|(_, row)| row.expect("evaluation runs"))
                .collect::<Vec<_>>()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, takeover);
criterion_main!(benches);
