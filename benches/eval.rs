//! `taskc eval tasks/valve.task` as the command runs it: compile the task and read the eight
//! valve demonstrations, then train and reproduce for alpha = 0, 0.5 and 1 (target: the
//! whole evaluation under 1 s).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use taskc_compiler::{FsLoader, compile_path};
use taskc_runtime::skill;

fn eval_valve(c: &mut Criterion) {
    let mut group = c.benchmark_group("eval");
    group.sample_size(10);
    group.bench_function("valve, alphas 0, 0.5, 1", |b| {
        b.iter(|| {
            let compiled = compile_path(black_box(Path::new("tasks/valve.task")), &FsLoader)
                .expect("bundled task");
            let lowered = compiled.lowered.expect("the valve task lowers");
            taskc_eval::evaluate(
                &lowered.plan,
                &lowered.program,
                &lowered.demonstrations,
                &[0.0, 0.5, 1.0],
                0,
            )
            .into_iter()
            .map(|(_, row)| row.expect("evaluation runs"))
            .collect::<Vec<_>>()
        })
    });
    let lowered = compile_path(Path::new("tasks/valve.task"), &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the valve task lowers");
    group.bench_function("valve, train alpha 1", |b| {
        b.iter(|| {
            skill::train(&lowered.plan, &lowered.demonstrations, Some(1.0)).expect("training runs")
        })
    });
    group.finish();
}

criterion_group!(benches, eval_valve);
criterion_main!(benches);
