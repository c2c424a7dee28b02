//! `taskc sweep tasks/dance.task --k 5..75:5 --alphas 0,0.6,1` with one job and with two,
//! timed once each (each takes tens of seconds: criterion's repetitions would take an hour),
//! and the ratio of the two wall times (target: two jobs at most 0.6 of one).
//!
//! `cargo bench --bench sweep`; `SWEEP_K=5..15:5` narrows the grid for a quick look.

use std::path::Path;
use std::time::Instant;

use taskc_compiler::{FsLoader, compile_path};

fn main() {
    let task = compile_path(Path::new("tasks/dance.task"), &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the dance task lowers");
    let grid = std::env::var("SWEEP_K").unwrap_or_else(|_| "5..75:5".to_string());
    let ks = parse(&grid);
    let alphas = [0.0, 0.6, 1.0];
    let mut times = Vec::new();
    let mut printed = Vec::new();
    for jobs in [1, 2] {
        let started = Instant::now();
        let entries = taskc_eval::sweep(
            &task.plan,
            &task.program,
            &task.demonstrations,
            &ks,
            &alphas,
            jobs,
            &mut |_| {},
        );
        let seconds = started.elapsed().as_secs_f64();
        let failed = entries.iter().filter(|e| e.result.is_err()).count();
        println!(
            "sweep K = {grid} x alpha 0, 0.6, 1 ({} rows, {failed} failed), --jobs {jobs}: {seconds:.2} s",
            entries.len()
        );
        times.push(seconds);
        printed.push(
            entries
                .iter()
                .map(|e| {
                    format!(
                        "{:?}",
                        e.result.as_ref().map(|r| (r.train_mse, r.test_mse, r.bic))
                    )
                })
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(
        printed[0], printed[1],
        "rows differ between one job and two"
    );
    println!(
        "--jobs 2 / --jobs 1: {:.2} (target <= 0.6)",
        times[1] / times[0]
    );
}

fn parse(text: &str) -> Vec<usize> {
    let (range, step) = text.split_once(':').unwrap_or((text, "1"));
    let (first, last) = range.split_once("..").expect("A..B[:STEP]");
    let step: usize = step.parse().expect("a step");
    (first.parse::<usize>().unwrap()..=last.parse().unwrap())
        .step_by(step)
        .collect()
}
