//! The label-free phases of the valve demonstrations, on the paper's recordings and on the
//! teacher's: the same rows as `sim/calibration/measure_valve.py` finds with NumPy (its
//! report is in EXPERIMENTS.md), demonstration by demonstration.

use std::path::Path;

use nalgebra::Vector3;
use taskc_runtime::data::CsvTable;
use taskc_sim::calibration::{Recording, phases};

fn recordings(folder: &str) -> Vec<Recording> {
    (1..=8)
        .map(|number| {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join(folder)
                .join(format!("demo_{number}.csv"));
            let table = CsvTable::read(&path).expect("bundled demonstration");
            Recording::from_table(&table, 0.1).expect("the valve's columns")
        })
        .collect()
}

/// Rows of REST0, GO, GRASP, TURN, HOLD, RETREAT, REST1 per demonstration.
fn rows_of(folder: &str) -> Vec<[usize; 7]> {
    recordings(folder)
        .iter()
        .map(|demo| {
            let positions: Vec<Vector3<f64>> = demo.poses.iter().map(|p| p.position).collect();
            let (start, goal) = (demo.start_handle.position, demo.goal_handle.position);
            let found = phases(&positions, &start, &goal, 0.1).expect("the phases are told apart");
            found.map(|phase| phase.len())
        })
        .collect()
}

/// Transposed: the measurement script prints each phase's durations over the eight.
fn by_phase(rows: &[[usize; 7]]) -> Vec<Vec<usize>> {
    (0..7)
        .map(|p| rows.iter().map(|demo| demo[p]).collect())
        .collect()
}

#[test]
fn the_recordings_phases_are_the_scripts() {
    let expected: Vec<Vec<usize>> = vec![
        vec![15, 18, 17, 13, 17, 19, 16, 14],
        vec![36, 37, 55, 65, 55, 37, 56, 67],
        vec![10, 20, 13, 17, 6, 5, 14, 21],
        vec![72, 59, 41, 32, 57, 63, 44, 20],
        vec![10, 8, 14, 10, 10, 13, 13, 11],
        vec![48, 40, 41, 50, 37, 39, 45, 49],
        vec![9, 18, 19, 13, 18, 24, 12, 18],
    ];
    assert_eq!(by_phase(&rows_of("data/baxter_valve")), expected);
}

#[test]
fn the_teachers_phases_are_the_scripts() {
    let expected: Vec<Vec<usize>> = vec![
        vec![13, 17, 20, 19, 17, 15, 17, 19],
        vec![44, 44, 54, 61, 51, 41, 51, 55],
        vec![12, 13, 15, 13, 18, 10, 16, 16],
        vec![66, 56, 37, 33, 54, 62, 38, 25],
        vec![12, 11, 10, 15, 12, 9, 14, 15],
        vec![33, 44, 43, 45, 34, 42, 50, 54],
        vec![20, 15, 21, 14, 14, 21, 14, 16],
    ];
    assert_eq!(by_phase(&rows_of("data/valve_sim")), expected);
}
