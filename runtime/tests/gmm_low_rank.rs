//! Full-covariance training in many dimensions with few datapoints per component, the
//! whole-body case: the E-step through the covariances' low-rank factors (Woodbury) follows
//! the same EM path as the E-step through their Cholesky factors.

use nalgebra::DMatrix;
use taskc_runtime::gmm::{self, mstep};
use taskc_runtime::observations::Observations;
use taskc_runtime::plan::{EmSettings, Init};

/// Two takes of a smooth 80-dimensional motion (time first), 100 steps each.
fn data() -> Observations {
    let (dim, steps) = (80, 100);
    let take = |phase: f64| {
        DMatrix::from_fn(dim, steps, |d, t| {
            let s = t as f64 / steps as f64;
            if d == 0 {
                s
            } else {
                (s * (1.0 + d as f64 * 0.37) * 6.0 + phase + d as f64).sin() * 0.1
            }
        })
    };
    let (a, b) = (take(0.0), take(0.05));
    let joined = DMatrix::from_fn(dim, 2 * steps, |d, t| {
        if t < steps {
            a[(d, t)]
        } else {
            b[(d, t - steps)]
        }
    });
    Observations::new(vec![joined], vec![steps, steps]).unwrap()
}

fn settings() -> EmSettings {
    let mut settings = EmSettings::new(20);
    settings.alpha = 0.0;
    settings.init = Init::KBins;
    settings.min_iter = 8;
    settings.max_iter = 8;
    settings
}

#[test]
fn training_through_the_factors_follows_the_dense_e_step() {
    let (data, settings) = (data(), settings());
    // About 10 datapoints a component in 80 dimensions: the M-step gives the factors.
    let start = gmm::initial_model(&data, &settings).unwrap();
    let gamma = gmm::expectation(&data, &start, &settings, 0)
        .unwrap()
        .responsibilities;
    let (_, factors) = mstep::m_step_factored(&data, &gamma, &settings, Some(&start), 1).unwrap();
    assert!(factors.is_some());
    // Training (factored E-steps) against EM by hand with the dense E-step.
    let (trained, report) = gmm::train(&data, &settings).unwrap();
    let mut model = start;
    let mut objective = Vec::new();
    for iteration in 0..settings.max_iter {
        let (next, expectation) = gmm::em_iteration(&data, &model, &settings, iteration).unwrap();
        objective.push(expectation.objective);
        model = next;
    }
    objective.push(
        gmm::expectation(&data, &model, &settings, 8)
            .unwrap()
            .objective,
    );
    assert_eq!(report.objective.len(), objective.len());
    for (a, b) in report.objective.iter().zip(&objective) {
        assert!((a - b).abs() < 1e-9 * b.abs(), "{a} {b}");
    }
    for (a, b) in trained.frames[0]
        .covariances
        .iter()
        .zip(&model.frames[0].covariances)
    {
        assert!((a - b).amax() < 1e-9 * b.amax());
    }
}
