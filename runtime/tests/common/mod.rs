//! The paper's valve demonstrations, loaded the way the bundled valve task describes them.

#![allow(dead_code)]

use std::path::PathBuf;

use taskc_runtime::data::{CsvTable, demonstration};
use taskc_runtime::layout::{Block, Layout, Space};
use taskc_runtime::observations::{Demonstration, Observations};
use taskc_runtime::plan::{
    Columns, ControllerPlan, DemoFile, Demonstrations, FORMAT_VERSION, FramePlan, FrameSource,
    Init, ModelPlan, Program, Role, TaskSpec, TrainingPlan,
};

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

/// The valve task as the bundled task file describes it.
pub fn valve_spec() -> TaskSpec {
    TaskSpec {
        version: FORMAT_VERSION,
        task: "valve".to_string(),
        dt: 0.1,
        layout: valve_layout(),
        frames: ["valve_start", "valve_goal"]
            .iter()
            .map(|name| FramePlan {
                name: name.to_string(),
                kind: taskc_runtime::frames::FrameKind::Pose,
                acts_on: vec![],
                source: FrameSource::Columns {
                    prefix: name.to_string(),
                    varying: false,
                },
            })
            .collect(),
        columns: Columns {
            values: vec![names(&["x", "y", "z"]), names(&["qw", "qx", "qy", "qz"])],
            rates: vec![
                Some(names(&["dx", "dy", "dz"])),
                Some(names(&["dqw", "dqx", "dqy", "dqz"])),
            ],
            clocks: vec![],
        },
        inputs: vec![],
        temporal: taskc_runtime::plan::Temporal::Hsmm,
    }
}

pub fn valve_file(number: usize) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../data/baxter_valve/demo_{number}.csv"))
}

pub fn valve_demos(numbers: &[usize]) -> Vec<Demonstration> {
    numbers
        .iter()
        .map(|&n| demonstration(&CsvTable::read(&valve_file(n)).unwrap(), &valve_spec()).unwrap())
        .collect()
}

/// Demonstrations 1-4 seen from both frames: the paper's training set.
pub fn valve_training() -> Observations {
    Observations::from_demonstrations(&valve_layout(), &valve_demos(&[1, 2, 3, 4])).unwrap()
}

/// The given valve demonstrations by number.
pub fn valve_set(numbers: &[usize]) -> Demonstrations {
    numbers.iter().copied().zip(valve_demos(numbers)).collect()
}

/// The plans of the paper's valve experiment for the demonstrations given: 1-4 train, the
/// others test; K = 7 with the author's time-based initialisation (see EXPERIMENTS.md).
pub fn valve_plans(demos: &Demonstrations) -> (TrainingPlan, Program) {
    let spec = valve_spec();
    let demonstrations = demos
        .iter()
        .map(|(&number, demo)| DemoFile {
            number,
            path: PathBuf::from(format!("demo_{number}.csv")),
            role: if number <= 4 { Role::Train } else { Role::Test },
            rows: demo.trajectory.ncols(),
        })
        .collect();
    let mut model = ModelPlan::new(7);
    model.em.seed = 1;
    model.em.init = Init::KBins;
    let controller = ControllerPlan::new(spec.layout.value_dim(), 200);
    let plan = TrainingPlan {
        spec: spec.clone(),
        demonstrations,
        model,
    };
    let program = Program {
        spec,
        controller,
        scene: None,
    };
    (plan, program)
}
