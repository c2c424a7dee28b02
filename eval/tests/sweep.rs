//! The whole-body task and the sweep through the library: parameter counts of Sec. IV-A
//! from the trained arrays, bit-identical rows for any number of jobs, error rows.

use std::path::Path;

use taskc_compiler::{FsLoader, Lowered, compile_path};
use taskc_eval::sweep::{self, SweepEntry};

fn lowered(task: &str) -> Lowered {
    let task = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tasks")
        .join(task);
    compile_path(&task, &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the task lowers")
}

#[test]
fn the_dance_counts_the_papers_parameters_from_its_own_arrays() {
    let mut task = lowered("dance.task");
    assert_eq!(task.plan.spec.layout.dim(), 94, "time and 31 joints x 3");
    assert_eq!(task.plan.model.em.k, 75);
    // The count does not depend on how far EM went: one iteration is enough.
    task.plan.model.em.min_iter = 1;
    task.plan.model.em.max_iter = 1;
    let entries = sweep::sweep(
        &task.plan,
        &task.program,
        &task.demonstrations,
        &[75],
        &[0.0, 1.0],
        2,
        &mut |_| {},
    );
    let counts: Vec<usize> = entries
        .iter()
        .map(|entry| entry.result.as_ref().unwrap().cov_params)
        .collect();
    assert_eq!(counts, [334_875, 15_886]);
}

/// Everything of a row but the seconds, which are measured.
fn without_seconds(entries: &[SweepEntry]) -> Vec<SweepEntry> {
    entries
        .iter()
        .cloned()
        .map(|mut entry| {
            if let Ok(row) = &mut entry.result {
                row.seconds = 0.0;
            }
            entry
        })
        .collect()
}

#[test]
fn two_jobs_give_the_rows_of_one_and_a_failing_combination_its_own_row() {
    let task = lowered("tp_gmr.task");
    let ks = [2, 3, 900, 4];
    let alphas = [0.0, 1.0];
    let run = |jobs| {
        sweep::sweep(
            &task.plan,
            &task.program,
            &task.demonstrations,
            &ks,
            &alphas,
            jobs,
            &mut |_| {},
        )
    };
    let one = run(1);
    let two = run(2);
    // Compared as printed, bit for bit: the task has no test split, and NaN != NaN.
    let printed = |entries: &[SweepEntry]| format!("{:?}", without_seconds(entries));
    assert_eq!(printed(&one), printed(&two));
    let order: Vec<(usize, f64)> = one.iter().map(|e| (e.k, e.alpha)).collect();
    assert_eq!(
        order,
        [
            (2, 0.0),
            (2, 1.0),
            (3, 0.0),
            (3, 1.0),
            (900, 0.0),
            (900, 1.0),
            (4, 0.0),
            (4, 1.0)
        ]
    );
    // 900 components cannot be fitted to 800 datapoints; the others still are.
    for entry in &one {
        assert_eq!(entry.result.is_err(), entry.k == 900, "{entry:?}");
    }
    let row = one[2].result.as_ref().unwrap();
    // BIC from its parts: -2 N ln L/N + parameters ln N over the 800 training points.
    let by_hand = -2.0 * 800.0 * row.log_likelihood + row.parameters as f64 * 800f64.ln();
    assert!((row.bic - by_hand).abs() < 1e-9 * by_hand.abs());
    // K = 3, D = 3, P = 2, full covariances: K - 1 + P K D + P K D (D + 1) / 2.
    assert_eq!((row.k, row.alpha), (3, 0.0));
    assert_eq!(row.parameters, 2 + 2 * 3 * 3 + 2 * 3 * 6);
    assert!(sweep::best(&one, |row| row.bic).is_some());
}
