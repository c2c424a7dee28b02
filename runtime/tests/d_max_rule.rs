//! One rule for `d_max`: the default from the fitted durations and a given value both stay
//! within `hsmm::d_max_limit` of the longest training demonstration, so that every model
//! training writes is one the model-file reader accepts (issue 13).

use nalgebra::DMatrix;
use taskc_runtime::caps::MAX_D_MAX;
use taskc_runtime::error::TrainError;
use taskc_runtime::hmm;
use taskc_runtime::hsmm::{Hsmm, d_max_limit};
use taskc_runtime::layout::{Block, Layout, Space};
use taskc_runtime::model_file::ModelFile;
use taskc_runtime::observations::{Observations, concatenate};
use taskc_runtime::plan::{EmSettings, Init, Topology};
use taskc_runtime::skill::Skill;

/// Demonstrations of 30, 45 and 38 points in D = 2, one frame.
fn data() -> Observations {
    let lengths = vec![30, 45, 38];
    let parts: Vec<DMatrix<f64>> = lengths
        .iter()
        .zip(1..)
        .map(|(&n, seed)| taskc_runtime::synthetic::latent_motion(n, 2, 1, seed))
        .collect();
    Observations::new(vec![concatenate(&parts)], lengths).unwrap()
}

fn hmm_of(data: &Observations) -> hmm::Hmm {
    let mut settings = EmSettings::new(3);
    settings.alpha = 0.0;
    settings.init = Init::KBins;
    settings.cov_reg = 1e-3;
    hmm::train(data, &settings, Topology::LeftRight).unwrap().0
}

fn skill(hsmm: Hsmm) -> Skill {
    let report = taskc_runtime::em::TrainingReport {
        log_likelihood: vec![-1.0],
        objective: vec![-1.0],
        iterations: 0,
        termination: taskc_runtime::em::Termination::MaxIterations,
        seconds: 0.0,
    };
    Skill {
        model: taskc_runtime::skill::Learned::Hsmm(hsmm),
        mixture_report: report.clone(),
        hmm_report: Some(report),
    }
}

#[test]
fn a_huge_duration_floor_gives_a_d_max_of_the_longest_demonstration_that_reads_back() {
    let data = data();
    let hsmm = Hsmm::from_hmm(hmm_of(&data), &data, 100_000.0, None).unwrap();
    assert_eq!(hsmm.d_max, 45, "clamped to the longest demonstration");
    assert_eq!(hsmm.d_max, d_max_limit(45));
    // Without the clamp it would be mean + 3 x 100,000.
    assert!(
        hsmm.durations
            .iter()
            .all(|d| d.mean + 3.0 * d.std > 300_000.0)
    );
    let layout = Layout::new(
        vec![Block {
            name: "p".into(),
            space: Space::Euclidean(2),
        }],
        0,
    )
    .unwrap();
    let frames = vec!["world".to_string()];
    let skill = skill(hsmm);
    let text = ModelFile::from_skill("floor", &layout, &frames, &skill).to_json();
    assert_eq!(
        ModelFile::read(&text, "floor", &layout, &frames).unwrap(),
        skill
    );
}

#[test]
fn a_default_d_max_within_the_limit_is_unchanged() {
    let data = data();
    let hsmm = Hsmm::from_hmm(hmm_of(&data), &data, 0.5, None).unwrap();
    let expected = taskc_runtime::hsmm::default_d_max(&hsmm.durations, usize::MAX);
    assert!(expected < 45, "{expected}");
    assert_eq!(hsmm.d_max, expected);
}

#[test]
fn a_given_d_max_obeys_the_same_limit() {
    let data = data();
    for given in [1, 20, 45] {
        let hsmm = Hsmm::from_hmm(hmm_of(&data), &data, 0.5, Some(given)).unwrap();
        assert_eq!(hsmm.d_max, given);
    }
    for given in [0, 46, MAX_D_MAX + 1] {
        let error = Hsmm::from_hmm(hmm_of(&data), &data, 0.5, Some(given)).unwrap_err();
        assert_eq!(
            error,
            TrainError::DMax {
                d_max: given,
                longest: 45,
                limit: 45
            }
        );
        let message = error.to_string();
        assert!(message.contains("give at most 45"), "{message}");
    }
}
