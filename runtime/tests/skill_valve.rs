//! The whole skill on the paper's valve demonstrations: Table I from the runtime alone.

mod common;

use std::path::PathBuf;

use common::{valve_demos, valve_layout};
use taskc_runtime::model_file::{ModelFile, ModelFileError};
use taskc_runtime::plan::{
    Columns, ControllerPlan, DemoFile, FORMAT_VERSION, FramePlan, FrameSource, InitPlan, ModelPlan,
    Program, Role, TrainingPlan,
};
use taskc_runtime::skill;

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|name| name.to_string()).collect()
}

fn plans() -> (TrainingPlan, Program) {
    let layout = valve_layout();
    let frames: Vec<FramePlan> = ["valve_start", "valve_goal"]
        .iter()
        .map(|name| FramePlan {
            name: name.to_string(),
            source: FrameSource::Columns {
                prefix: name.to_string(),
                varying: false,
            },
        })
        .collect();
    let columns = Columns {
        values: vec![names(&["x", "y", "z"]), names(&["qw", "qx", "qy", "qz"])],
        rates: vec![
            Some(names(&["dx", "dy", "dz"])),
            Some(names(&["dqw", "dqx", "dqy", "dqz"])),
        ],
    };
    let demonstrations = (1..=8)
        .map(|number| DemoFile {
            number,
            path: PathBuf::from(format!("demo_{number}.csv")),
            role: if number <= 4 { Role::Train } else { Role::Test },
            rows: 0,
        })
        .collect();
    let mut model = ModelPlan::new(7);
    model.seed = 1;
    // Time-based initialisation, as in the author's code; see EXPERIMENTS.md.
    model.init = InitPlan::Kbins;
    let plan = TrainingPlan {
        version: FORMAT_VERSION,
        task: "valve".into(),
        dt: 0.1,
        layout: layout.clone(),
        frames: frames.clone(),
        columns: columns.clone(),
        demonstrations,
        model,
    };
    let program = Program {
        version: FORMAT_VERSION,
        task: "valve".into(),
        dt: 0.1,
        layout: layout.clone(),
        frames,
        columns,
        controller: ControllerPlan::new(layout.value_dim(), 200),
        scene: None,
    };
    (plan, program)
}

#[test]
fn table_one_on_the_valve_data() {
    let (plan, program) = plans();
    let demos = valve_demos(&[1, 2, 3, 4, 5, 6, 7, 8]);
    let rows: Vec<skill::EvalRow> = skill::evaluate(&plan, &program, &demos, &[0.0, 0.5, 1.0], 0)
        .into_iter()
        .map(|(_, row)| row.unwrap())
        .collect();
    let counts: Vec<usize> = rows.iter().map(|row| row.cov_params).collect();
    assert_eq!(counts, [1470, 1470, 588]);
    assert!(
        rows.iter()
            .all(|row| row.train_mse.is_finite() && row.test_mse.is_finite())
    );
}

#[test]
fn a_model_read_back_reproduces_bit_for_bit() {
    let (plan, program) = plans();
    let demos = valve_demos(&[1, 2, 3, 4, 5, 6, 7, 8]);
    let frames: Vec<String> = plan.frames.iter().map(|frame| frame.name.clone()).collect();
    for alpha in [0.0, 1.0] {
        let skill = skill::train(&plan, &demos, Some(alpha)).unwrap();
        let text = ModelFile::from_skill("valve", &plan.layout, &frames, &skill).to_json();
        let read = ModelFile::from_json(&text).unwrap().to_skill().unwrap();
        assert_eq!(read, skill);
        let situation = skill::situation_of(&demos[5], 1);
        let before = skill::reproduce(&program, &skill.hsmm, &situation, 200).unwrap();
        let after = skill::reproduce(&program, &read.hsmm, &situation, 200).unwrap();
        let bits = |m: &nalgebra::DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&before.states), bits(&after.states));
    }
}

/// A way of breaking a model file, for the refusal test.
type Damage = fn(&mut ModelFile);

#[test]
fn a_damaged_model_file_is_refused_with_the_reason() {
    let (plan, _) = plans();
    let demos = valve_demos(&[1, 2, 3, 4]);
    let mut train_plan = plan.clone();
    train_plan.demonstrations.truncate(4);
    let skill = skill::train(&train_plan, &demos, None).unwrap();
    let frames: Vec<String> = plan.frames.iter().map(|frame| frame.name.clone()).collect();
    let good = ModelFile::from_skill("valve", &plan.layout, &frames, &skill);
    let damaged: [(&str, Damage); 7] = [
        ("a mean missing", |file| {
            file.components[1].means.pop();
        }),
        ("negative transitions", |file| {
            file.hmm_transitions[0][0] = -0.5
        }),
        ("no initial state", |file| {
            file.initial.iter_mut().for_each(|p| *p = 0.0)
        }),
        ("a negative duration", |file| file.durations[2].mean = -1.0),
        ("a huge mean", |file| file.components[0].means[3][0] = 1e308),
        ("a covariance that is not positive definite", |file| {
            file.components[0].covariances[2][0][0] = -1.0
        }),
        ("frames out of order", |file| file.components.swap(0, 1)),
    ];
    for (what, damage) in damaged {
        let mut file = good.clone();
        damage(&mut file);
        let read = ModelFile::from_json(&file.to_json()).unwrap();
        let error = read.to_skill().unwrap_err();
        assert!(matches!(error, ModelFileError::Shape(_)), "{what}: {error}");
    }
    let mut newer = ModelFile::from_skill("valve", &plan.layout, &frames, &skill);
    newer.version = 99;
    assert_eq!(
        ModelFile::from_json(&newer.to_json()),
        Err(ModelFileError::Version(99))
    );
    assert!(matches!(
        ModelFile::from_json("{\"format\": \"other\"}"),
        Err(ModelFileError::Format(_))
    ));
}
