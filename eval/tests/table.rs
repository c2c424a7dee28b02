//! Table I on the paper's valve demonstrations, through the bundled task file.

use std::path::Path;

use taskc_compiler::{FsLoader, compile_path};
use taskc_eval::{EvalRow, evaluate};

#[test]
fn table_one_on_the_valve_data() {
    let task = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/valve.task");
    let lowered = compile_path(&task, &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the valve task lowers");
    let rows: Vec<EvalRow> = evaluate(
        &lowered.plan,
        &lowered.program,
        &lowered.demonstrations,
        &[0.0, 0.5, 1.0],
        taskc_eval::Trials::default(),
    )
    .into_iter()
    .map(|(_, row)| row.unwrap())
    .collect();
    // Eq. 11's parameter counts of Table I: K = 7, D = 14, two frames.
    let counts: Vec<usize> = rows.iter().map(|row| row.cov_params).collect();
    assert_eq!(counts, [1470, 1470, 588]);
    // The errors `taskc eval tasks/valve.task` prints (README, EXPERIMENTS.md), to the
    // printed digits: each reproduction starts from its demonstration's first state.
    let train: Vec<String> = rows
        .iter()
        .map(|row| format!("{:.4}", row.train_mse))
        .collect();
    let test: Vec<String> = rows
        .iter()
        .map(|row| format!("{:.4}", row.test_mse))
        .collect();
    assert_eq!(train, ["0.0015", "0.0028", "0.0027"]);
    assert_eq!(test, ["0.0073", "0.0050", "0.0051"]);
}
