//! The paper's valve demonstrations, loaded the way the bundled valve task describes them.

#![allow(dead_code)]

use std::path::PathBuf;

use taskc_runtime::data::{ColumnMap, CsvTable, FrameSource, demonstration};
use taskc_runtime::layout::{Block, Layout, Space};
use taskc_runtime::observations::{Demonstration, Observations};

pub fn valve_layout() -> Layout {
    Layout::new(
        vec![
            Block {
                name: "position".into(),
                space: Space::Euclidean(3),
            },
            Block {
                name: "orientation".into(),
                space: Space::Quaternion,
            },
        ],
        1,
    )
    .unwrap()
}

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|name| name.to_string()).collect()
}

pub fn valve_map() -> ColumnMap {
    ColumnMap {
        values: vec![names(&["x", "y", "z"]), names(&["qw", "qx", "qy", "qz"])],
        rates: vec![
            Some(names(&["dx", "dy", "dz"])),
            Some(names(&["dqw", "dqx", "dqy", "dqz"])),
        ],
        frames: ["valve_start", "valve_goal"]
            .iter()
            .map(|name| FrameSource::Columns {
                name: name.to_string(),
                prefix: name.to_string(),
                varying: false,
            })
            .collect(),
    }
}

pub fn valve_file(number: usize) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../data/baxter_valve/demo_{number}.csv"))
}

pub fn valve_demos(numbers: &[usize]) -> Vec<Demonstration> {
    numbers
        .iter()
        .map(|&n| {
            demonstration(
                &CsvTable::read(&valve_file(n)).unwrap(),
                &valve_layout(),
                &valve_map(),
                0.1,
            )
            .unwrap()
        })
        .collect()
}

/// Demonstrations 1-4 seen from both frames: the paper's training set.
pub fn valve_training() -> Observations {
    Observations::from_demonstrations(&valve_layout(), &valve_demos(&[1, 2, 3, 4])).unwrap()
}
