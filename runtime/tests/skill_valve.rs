//! The whole skill on the paper's valve demonstrations from the runtime alone: training and
//! reproduction through plans built by hand, and model files read back.

mod common;

use common::{valve_plans, valve_set};
use taskc_runtime::model_file::{ModelFile, ModelFileError};
use taskc_runtime::plan::Role;
use taskc_runtime::{PlanError, TrainError, skill};

#[test]
fn a_model_read_back_reproduces_bit_for_bit() {
    let demos = valve_set(&[1, 2, 3, 4, 5, 6, 7, 8]);
    let (plan, program) = valve_plans(&demos);
    let frames = plan.spec.frame_names();
    for alpha in [0.0, 1.0] {
        let skill = skill::train(&plan, &demos, Some(alpha)).unwrap();
        let text = ModelFile::from_skill("valve", &plan.spec.layout, &frames, &skill).to_json();
        let read = ModelFile::from_json(&text).unwrap().to_skill().unwrap();
        assert_eq!(read, skill);
        let situation = skill::situation_of(&demos[&6], 1);
        let before = skill::reproduce(&program, &skill.model, &situation, 200).unwrap();
        let after = skill::reproduce(&program, &read.model, &situation, 200).unwrap();
        let bits = |m: &nalgebra::DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&before.states), bits(&after.states));
    }
}

#[test]
fn demonstrations_are_matched_to_the_plan_by_number() {
    let demos = valve_set(&[1, 2, 3, 4, 5, 6, 7, 8]);
    let (plan, _) = valve_plans(&demos);
    // One missing, one the plan does not list, one of the wrong length: each an error that
    // names the demonstration, never a silent truncation.
    let mut missing = demos.clone();
    missing.remove(&3);
    let error = skill::train(&plan, &missing, None).unwrap_err();
    assert_eq!(error, TrainError::Plan(PlanError::MissingDemonstration(3)));
    let mut extra = demos.clone();
    extra.insert(9, demos[&1].clone());
    let error = skill::train(&plan, &extra, None).unwrap_err();
    assert_eq!(error, TrainError::Plan(PlanError::UnknownDemonstration(9)));
    let mut swapped = demos.clone();
    swapped.insert(2, demos[&5].clone());
    let rows = (
        plan.spec.dt,
        demos[&2].trajectory.ncols(),
        demos[&5].trajectory.ncols(),
    );
    let result = skill::train(&plan, &swapped, None);
    if rows.1 != rows.2 {
        assert!(matches!(
            result,
            Err(TrainError::Plan(PlanError::DemonstrationLength {
                number: 2,
                ..
            }))
        ));
    }
    // The roles come from the plan, by number.
    let training: Vec<usize> = plan
        .with_role(&demos, Role::Train)
        .unwrap()
        .iter()
        .map(|(file, _)| file.number)
        .collect();
    assert_eq!(training, [1, 2, 3, 4]);
}

#[test]
fn a_plan_that_does_not_fit_together_is_refused_before_training() {
    let demos = valve_set(&[1, 2, 3, 4, 5, 6, 7, 8]);
    let (mut plan, mut program) = valve_plans(&demos);
    plan.spec.columns.values[0].pop();
    let error = skill::train(&plan, &demos, None).unwrap_err();
    assert!(
        matches!(error, TrainError::Plan(PlanError::Columns { ref block, found: 2, expected: 3 }) if block == "position"),
        "{error}"
    );
    program.controller.control_weight.pop();
    let (good, _) = valve_plans(&demos);
    let skill = skill::train(&good, &demos, None).unwrap();
    let situation = skill::situation_of(&demos[&1], 1);
    let error = skill::reproduce(&program, &skill.model, &situation, 200).unwrap_err();
    assert!(
        matches!(
            error,
            skill::RunError::Plan(PlanError::Coordinates {
                what: "control_weight",
                found: 6,
                expected: 7
            })
        ),
        "{error}"
    );
}

/// A way of breaking a model file, for the refusal test.
type Damage = fn(&mut ModelFile);

#[test]
fn a_damaged_model_file_is_refused_with_the_reason() {
    let demos = valve_set(&[1, 2, 3, 4]);
    let (plan, _) = valve_plans(&demos);
    let skill = skill::train(&plan, &demos, None).unwrap();
    let frames = plan.spec.frame_names();
    let good = ModelFile::from_skill("valve", &plan.spec.layout, &frames, &skill);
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
    let mut newer = ModelFile::from_skill("valve", &plan.spec.layout, &frames, &skill);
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
