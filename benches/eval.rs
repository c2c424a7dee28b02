//! `taskc eval tasks/valve.task` as the command runs it: compile the task and read the eight
//! valve demonstrations, then train and reproduce for alpha = 0, 0.5 and 1 (target: the
//! whole evaluation under 1 s). Also the two calls the Python package's benchmark
//! (python/benches/bench.py) holds itself to: training at alpha = 1 (`task.train()`) and
//! one reproduction in test demonstration 5's situation (`model.reproduce(demo=5)`).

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
                taskc_eval::Trials::default(),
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
    let trained = skill::train(&lowered.plan, &lowered.demonstrations, Some(1.0))
        .expect("training runs")
        .model;
    let demo = &lowered.demonstrations[&5];
    let situation = skill::situation_of(demo, 1);
    let horizon = demo.trajectory.ncols();
    group.bench_function("valve, reproduce demo 5", |b| {
        b.iter(|| {
            skill::reproduce(&lowered.program, &trained, black_box(&situation), horizon)
                .expect("reproduction runs")
        })
    });
    group.finish();
}

criterion_group!(benches, eval_valve);
criterion_main!(benches);
