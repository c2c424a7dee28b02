//! The TP semi-tied GMM on the paper's own valve demonstrations (demos 1-4, P = 2, D = 14,
//! K = 7): it trains for every tying factor, deterministically, into valid models.

mod common;

use nalgebra::DMatrix;
use taskc_runtime::em::Termination;
use taskc_runtime::gmm::{TpGmm, train};
use taskc_runtime::plan::EmSettings;

fn fit(alpha: f64) -> (TpGmm, taskc_runtime::em::TrainingReport) {
    let mut settings = EmSettings::new(7);
    settings.alpha = alpha;
    settings.seed = 1;
    train(&common::valve_training(), &settings).unwrap()
}

fn assert_spd(matrix: &DMatrix<f64>) {
    assert!(
        (matrix - matrix.transpose()).amax() <= 1e-12 * matrix.amax(),
        "not symmetric"
    );
    assert!(matrix.clone().cholesky().is_some(), "not positive definite");
}

#[test]
fn trains_for_every_alpha_into_spd_covariances() {
    for alpha in [0.0, 0.5, 1.0] {
        let (model, report) = fit(alpha);
        assert_eq!(model.frames.len(), 2);
        assert!((model.priors.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for frame in &model.frames {
            assert_eq!(frame.covariances.len(), 7);
            frame.covariances.iter().for_each(assert_spd);
            assert_eq!(frame.semi_tied.is_some(), alpha > 0.0);
        }
        assert!(
            matches!(report.termination, Termination::Converged { .. }),
            "alpha {alpha}: {report:?}"
        );
        assert!(report.iterations >= 5, "alpha {alpha}: {report:?}");
        eprintln!(
            "alpha {alpha}: {} iterations, log-likelihood {:.4}",
            report.iterations,
            report.log_likelihood.last().unwrap()
        );
    }
}

#[test]
fn training_is_bit_identical_twice() {
    for alpha in [0.0, 0.5, 1.0] {
        let (first, first_report) = fit(alpha);
        let (second, second_report) = fit(alpha);
        assert_eq!(first, second, "alpha {alpha}");
        assert_eq!(first_report.objective, second_report.objective);
    }
}

#[test]
fn the_objective_never_decreases() {
    for alpha in [0.0, 1.0] {
        let (_, report) = fit(alpha);
        for pair in report.objective.windows(2) {
            assert!(
                pair[1] >= pair[0] - 1e-12 * pair[0].abs(),
                "alpha {alpha}: {:?}",
                report.objective
            );
        }
    }
}

#[test]
fn semi_tied_covariances_are_diagonal_in_each_frames_basis() {
    let (model, _) = fit(1.0);
    for frame in &model.frames {
        let semi_tied = frame.semi_tied.as_ref().unwrap();
        for (covariance, diagonal) in frame.covariances.iter().zip(&semi_tied.diagonals) {
            let rotated = &semi_tied.b * covariance * semi_tied.b.transpose();
            let scale = diagonal.amax();
            for r in 0..14 {
                for c in 0..14 {
                    let expected = if r == c { diagonal[r] } else { 0.0 };
                    assert!(
                        (rotated[(r, c)] - expected).abs() <= 1e-9 * scale,
                        "({r}, {c})"
                    );
                }
            }
        }
    }
}

#[test]
fn parallel_training_gives_the_same_bits() {
    let mut settings = EmSettings::new(7);
    settings.seed = 1;
    let data = common::valve_training();
    let sequential = train(&data, &settings).unwrap().0;
    settings.parallel = true;
    let parallel = train(&data, &settings).unwrap().0;
    assert_eq!(sequential, parallel);
    settings.alpha = 0.0;
    settings.parallel = false;
    let sequential = train(&data, &settings).unwrap().0;
    settings.parallel = true;
    assert_eq!(sequential, train(&data, &settings).unwrap().0);
}
