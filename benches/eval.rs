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
    // A controller's loop: at every step the state is observed, the plan made again from
    // the motion so far (as `run --takeover` does) and its first step applied. Each
    // iteration runs the whole 200-step loop; per step is a 200th of it.
    group.bench_function("valve, replanning loop (200 steps)", |b| {
        b.iter(|| {
            let start = skill::situation_of(demo, 1);
            let mut replanner = skill::Replanner::new(&lowered.program, &trained, start, horizon)
                .expect("the situation plans");
            while replanner.observed() + 1 < horizon {
                let reproduction = replanner.plan().expect("replanning runs");
                let next = reproduction
                    .states
                    .column(replanner.observed())
                    .into_owned();
                replanner.observe(next).expect("a state of the layout");
            }
            replanner.observed()
        })
    });
    // The same loop by a fresh reproduction per step, for comparison.
    group.bench_function(
        "valve, replanning loop by fresh reproductions (200 steps)",
        |b| {
            b.iter(|| {
                let mut situation = skill::situation_of(demo, 1);
                while situation.observed.len() + 1 < horizon {
                    let reproduction =
                        skill::reproduce(&lowered.program, &trained, &situation, horizon)
                            .expect("reproduction runs");
                    let next = situation.observed.len();
                    situation
                        .observed
                        .push(reproduction.states.column(next).into_owned());
                }
                situation.observed.len()
            })
        },
    );
    group.finish();
}

criterion_group!(benches, eval_valve);
criterion_main!(benches);
