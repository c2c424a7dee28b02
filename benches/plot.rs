//! The pictures of the valve task as `taskc plot` and `taskc report` draw them, from the
//! compiled task and a trained model (the reproduction of the situation included):
//!
//! - `valve: every figure`: the six figures that apply (frames, model, reproduction,
//!   states, durations, correlation) as SVG (target: 300 ms);
//! - `valve: report`: the same and the page around them, with the plans' summary (target:
//!   500 ms).

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use taskc_compiler::{FsLoader, compile_path};
use taskc_plot::report::{Section, html};
use taskc_plot::{Given, Request};
use taskc_runtime::plan::Role;
use taskc_runtime::skill::{self, situation_of};

fn plot(c: &mut Criterion) {
    let lowered = compile_path(Path::new("tasks/valve.task"), &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the valve task lowers");
    let skill = skill::train(&lowered.plan, &lowered.demonstrations, None).unwrap();
    let training: Vec<_> = lowered
        .plan
        .with_role(&lowered.demonstrations, Role::Train)
        .unwrap()
        .into_iter()
        .map(|(_, demo)| demo)
        .collect();
    let number = lowered.plan.numbers(Role::Test)[0];
    let demo = &lowered.demonstrations[&number];
    let request = || Request {
        program: &lowered.program,
        training: training.clone(),
        model: Some(&skill.model),
        compared: Vec::new(),
        given: Some(Given {
            label: format!("demonstration {number}"),
            situation: situation_of(demo, 1),
            demonstration: Some(demo),
            horizon: demo.trajectory.ncols(),
        }),
        sweep: None,
        table: None,
        dims: taskc_plot::dims(&lowered.program.spec, None).unwrap(),
    };
    let kinds = request().applicable();
    println!("{} figures: {:?}", kinds.len(), kinds);
    let mut group = c.benchmark_group("plot");
    group.sample_size(20);
    group.bench_function("valve: every figure", |b| {
        b.iter(|| request().draw(&kinds).unwrap())
    });
    group.bench_function("valve: report", |b| {
        b.iter(|| {
            let figures = request().draw(&kinds).unwrap();
            let summary = Section {
                heading: "Task".to_string(),
                text: format!("{}\n\n{}", lowered.plan, lowered.program),
            };
            html(&lowered.plan.spec.task, &[summary], &figures)
        })
    });
    group.finish();
}

criterion_group!(benches, plot);
criterion_main!(benches);
