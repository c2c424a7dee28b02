//! Invariants of EM for the TP semi-tied GMM, on random data and seeds, each checked against
//! an independent form.

mod common;

use nalgebra::DMatrix;
use proptest::prelude::*;
use taskc_runtime::error::TrainError;
use taskc_runtime::frames::{Frame, FramePoses, Pose};
use taskc_runtime::gaussian::{Gaussian, log_sum_exp};
use taskc_runtime::gmm::{Evaluator, TpGmm, train};
use taskc_runtime::layout::{Block, Layout, Space};
use taskc_runtime::observations::{Demonstration, Observations};
use taskc_runtime::plan::{Acceleration, BasisUpdate, EmSettings, Init};
use taskc_runtime::quat;

/// Three noisy clusters in D dimensions seen from two frames (the second a fixed offset of
/// the first), 90 points in three "demonstrations".
fn clusters(seed: u64, dim: usize) -> Observations {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let centres: Vec<Vec<f64>> = (0..3)
        .map(|_| (0..dim).map(|_| rng.random_range(-3.0..3.0)).collect())
        .collect();
    let first = DMatrix::from_fn(dim, 90, |r, t| {
        centres[t % 3][r] + rng.random_range(-1.0..1.0) * (1.0 + r as f64 * 0.3)
    });
    let second = first.map(|v| 0.5 * v + 1.0);
    Observations::new(vec![first, second], vec![30, 30, 30]).unwrap()
}

fn settings(k: usize, alpha: f64, seed: u64) -> EmSettings {
    let mut settings = EmSettings::new(k);
    settings.alpha = alpha;
    settings.seed = seed;
    settings.min_iter = 15;
    settings.max_iter = 15;
    settings.cov_reg = 1e-3;
    settings
}

fn non_decreasing(values: &[f64]) -> bool {
    values
        .windows(2)
        .all(|pair| pair[1] >= pair[0] - 1e-10 * pair[0].abs().max(1.0))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn the_objective_never_decreases(seed in any::<u64>(), k in 1..5usize, dim in 1..5usize, tied in any::<bool>(), kbins in any::<bool>(), newton in any::<bool>(), squarem in any::<bool>()) {
        let data = clusters(seed, dim);
        let mut settings = settings(k, if tied { 1.0 } else { 0.0 }, seed);
        settings.init = if kbins { Init::KBins } else { Init::KMeans };
        if newton {
            settings.update = BasisUpdate::Newton;
            settings.sweeps = BasisUpdate::Newton.default_sweeps();
        }
        if squarem {
            settings.acceleration = Acceleration::Squarem;
        }
        let (_, report) = train(&data, &settings).unwrap();
        prop_assert!(non_decreasing(&report.objective), "{:?}", report.objective);
    }

    #[test]
    fn without_a_regulariser_the_log_likelihood_itself_never_decreases(seed in any::<u64>(), k in 1..4usize) {
        let data = clusters(seed, 2);
        let mut settings = settings(k, 0.0, seed);
        settings.cov_reg = 0.0;
        let (_, report) = train(&data, &settings).unwrap();
        prop_assert_eq!(&report.log_likelihood, &report.objective);
        prop_assert!(non_decreasing(&report.log_likelihood), "{:?}", report.log_likelihood);
    }
}

/// Responsibilities and log-likelihood from explicit Gaussian densities multiplied over the
/// frames (Eq. 12), for comparison with the evaluator.
fn brute_force(model: &TpGmm, data: &Observations) -> (DMatrix<f64>, f64) {
    let (k, n) = (model.components(), data.points());
    let mut joint = DMatrix::zeros(k, n);
    for i in 0..k {
        for t in 0..n {
            let mut value = model.priors[i].ln();
            for (j, frame) in model.frames.iter().enumerate() {
                let gaussian = Gaussian::new(frame.means[i].clone(), frame.covariances[i].clone());
                value += gaussian
                    .log_density(&data.frame(j).column(t).into_owned())
                    .unwrap();
            }
            joint[(i, t)] = value;
        }
    }
    let mut total = 0.0;
    let mut gamma = DMatrix::zeros(k, n);
    for t in 0..n {
        let lse = log_sum_exp(joint.column(t).as_slice());
        total += lse;
        for i in 0..k {
            gamma[(i, t)] = (joint[(i, t)] - lse).exp();
        }
    }
    (gamma, total)
}

#[test]
fn the_e_step_equals_explicit_densities_over_frames() {
    for alpha in [0.0, 0.5, 1.0] {
        let data = clusters(5, 3);
        let (model, _) = train(&data, &settings(3, alpha, 5)).unwrap();
        let evaluator = Evaluator::new(&model, false).unwrap();
        let log_priors: Vec<f64> = model.priors.iter().map(|p| p.ln()).collect();
        let (gamma, total) =
            taskc_runtime::gmm::responsibilities(&evaluator.log_joint(&data, &log_priors)).unwrap();
        let (expected_gamma, expected_total) = brute_force(&model, &data);
        assert!(
            (total - expected_total).abs() < 1e-8 * expected_total.abs(),
            "alpha {alpha}"
        );
        // Pairs below e^-60 of the largest are zero in ours, tiny in the brute force.
        assert!((gamma - expected_gamma).amax() < 1e-12, "alpha {alpha}");
        assert!(
            (model.log_likelihood(&data).unwrap() - expected_total).abs()
                < 1e-8 * expected_total.abs()
        );
    }
}

#[test]
fn one_component_semi_tied_equals_the_full_fit() {
    let data = clusters(9, 4);
    let mut full = settings(1, 0.0, 1);
    full.min_iter = 2;
    full.max_iter = 2;
    let mut tied = full.clone();
    tied.alpha = 1.0;
    tied.sweeps = 400;
    let (full_model, _) = train(&data, &full).unwrap();
    let (tied_model, _) = train(&data, &tied).unwrap();
    for (a, b) in full_model.frames.iter().zip(&tied_model.frames) {
        assert!((&a.means[0] - &b.means[0]).amax() < 1e-12);
        assert!((&a.covariances[0] - &b.covariances[0]).amax() < 1e-8 * a.covariances[0].amax());
    }
}

fn layout() -> Layout {
    Layout::new(
        vec![
            Block {
                name: "p".into(),
                space: Space::Euclidean(3),
            },
            Block {
                name: "q".into(),
                space: Space::Quaternion,
            },
        ],
        1,
    )
    .unwrap()
}

#[test]
fn moving_data_and_frames_together_leaves_the_local_model_unchanged() {
    let demos = common::valve_demos(&[1, 2, 3]);
    let motion = Pose::new([0.3, -0.2, 0.5], quat::normalize([0.9, 0.1, -0.3, 0.2])).unwrap();
    let motion_frame = Frame::new(motion);
    let moved: Vec<Demonstration> = demos
        .iter()
        .map(|demo| {
            let mut trajectory = demo.trajectory.clone();
            for (source, mut target) in demo
                .trajectory
                .column_iter()
                .zip(trajectory.column_iter_mut())
            {
                motion_frame.to_global(&layout(), source.as_slice(), target.as_mut_slice());
            }
            let frames = demo
                .frames
                .iter()
                .map(|poses| {
                    let FramePoses::Constant(frame) = poses else {
                        panic!("valve frames are constant")
                    };
                    let p = quat::rotation_matrix(motion.quat())
                        * nalgebra::Vector3::from(frame.pose().unwrap().position())
                        + nalgebra::Vector3::from(motion.position());
                    FramePoses::Constant(Frame::new(
                        Pose::new(
                            p.into(),
                            quat::multiply(motion.quat(), frame.pose().unwrap().quat()),
                        )
                        .unwrap(),
                    ))
                })
                .collect();
            Demonstration { trajectory, frames }
        })
        .collect();
    let original = Observations::from_demonstrations(&layout(), &demos).unwrap();
    let transformed = Observations::from_demonstrations(&layout(), &moved).unwrap();
    for (a, b) in original.frames().iter().zip(transformed.frames()) {
        assert!((a - b).amax() < 1e-9, "the frames see the same data");
    }
    let mut settings = EmSettings::new(5);
    settings.seed = 3;
    settings.max_iter = 10;
    let (a, _) = train(&original, &settings).unwrap();
    let (b, _) = train(&transformed, &settings).unwrap();
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        for (ma, mb) in fa.means.iter().zip(&fb.means) {
            assert!(
                (ma - mb).amax() < 1e-6,
                "means differ by {}",
                (ma - mb).amax()
            );
        }
    }
}

#[test]
fn errors_say_what_to_change() {
    let data = clusters(1, 2);
    let too_many = train(&data, &settings(200, 1.0, 1)).unwrap_err();
    assert_eq!(too_many, TrainError::TooFewPoints { k: 200, points: 90 });
    assert!(too_many.to_string().contains("reduce K"));
    let mut short = settings(40, 1.0, 1);
    short.init = Init::KBins;
    assert!(matches!(
        train(&data, &short).unwrap_err(),
        TrainError::ShortDemonstration { length: 30, k: 40 }
    ));
    // A component whose responsibilities have all gone to the others.
    let mut gamma = DMatrix::from_element(3, 90, 0.5);
    gamma.row_mut(1).fill(0.0);
    let error =
        taskc_runtime::gmm::m_step(&data, &gamma, &settings(3, 0.0, 1), None, 4).unwrap_err();
    assert_eq!(
        error,
        TrainError::EmptyComponent {
            component: 2,
            iteration: 4
        }
    );
    assert_eq!(
        error.to_string(),
        "component 2 lost all support at iteration 4: reduce K or change the initialisation"
    );
    let mut bad = EmSettings::new(2);
    bad.alpha = 1.5;
    assert!(matches!(train(&data, &bad), Err(TrainError::Settings(_))));
    let nan = DMatrix::from_element(2, 3, f64::NAN);
    assert!(matches!(
        Observations::new(vec![nan], vec![3]),
        Err(TrainError::NonFiniteData {
            frame: 0,
            point: 0,
            coordinate: 0
        })
    ));
}
