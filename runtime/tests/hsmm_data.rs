//! The HMM and HSMM trained on data: Baum-Welch on the valve demonstrations, durations
//! recovered from sequences of known durations, and a takeover on a synthetic task.

mod common;

use nalgebra::{DMatrix, DVector};
use taskc_runtime::em::Termination;
use taskc_runtime::hmm;
use taskc_runtime::hsmm::{Forward, Hsmm, log_emissions, plan, run_lengths};
use taskc_runtime::observations::Observations;
use taskc_runtime::plan::{EmSettings, Init, Topology};
use taskc_runtime::pog;

fn non_decreasing(values: &[f64]) -> bool {
    values
        .windows(2)
        .all(|pair| pair[1] >= pair[0] - 1e-10 * pair[0].abs().max(1.0))
}

#[test]
fn baum_welch_never_decreases_its_objective_on_the_valve_data() {
    let data = common::valve_training();
    for alpha in [0.0, 1.0] {
        let mut settings = EmSettings::new(7);
        settings.alpha = alpha;
        settings.seed = 1;
        settings.init = Init::KBins;
        settings.max_iter = 30;
        let (model, report) = hmm::train(&data, &settings, Topology::LeftRight).unwrap();
        assert!(
            non_decreasing(&report.objective),
            "alpha {alpha}: {:?}",
            report.objective
        );
        // Left-right stays left-right.
        for i in 0..7 {
            for j in 0..7 {
                if j != i && j != i + 1 {
                    assert_eq!(model.transitions[(i, j)], 0.0);
                }
            }
        }
        assert_eq!(model.initial[0], 1.0);
    }
}

/// `count` demonstrations of a left-right task in 2-D whose K phases sit at well separated
/// points and last `durations[i]` steps (varied by +-1), with small noise.
fn phases(durations: &[usize], count: usize, seed: u64) -> Observations {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut columns = Vec::new();
    let mut lengths = Vec::new();
    for demo in 0..count {
        let mut length = 0;
        for (i, &duration) in durations.iter().enumerate() {
            let steps = (duration as i64 + (demo as i64 % 3) - 1) as usize;
            for _ in 0..steps {
                columns.push([
                    i as f64 * 5.0 + rng.random_range(-0.2..0.2),
                    (i % 2) as f64 * 3.0 + rng.random_range(-0.2..0.2),
                ]);
            }
            length += steps;
        }
        lengths.push(length);
    }
    let data = DMatrix::from_fn(2, columns.len(), |r, t| columns[t][r]);
    Observations::new(vec![data], lengths).unwrap()
}

fn settings(k: usize) -> EmSettings {
    let mut settings = EmSettings::new(k);
    settings.init = Init::KBins;
    settings.alpha = 0.0;
    settings.cov_reg = 1e-3;
    settings
}

#[test]
fn durations_are_recovered_from_sequences_of_known_durations() {
    let durations = [12, 30, 8, 20];
    let data = phases(&durations, 6, 3);
    let (hmm, _) = hmm::train(&data, &settings(4), Topology::LeftRight).unwrap();
    let hsmm = Hsmm::from_hmm(hmm, &data, 0.0, None).unwrap();
    for (fitted, &true_duration) in hsmm.durations.iter().zip(&durations) {
        // The demonstrations vary each phase by -1, 0, +1 steps around the true duration.
        assert!(
            (fitted.mean - true_duration as f64).abs() < 0.5,
            "{fitted:?} vs {true_duration}"
        );
        assert!(fitted.std < 1.5, "{fitted:?}");
    }
    assert_eq!(hsmm.transitions[(0, 1)], 1.0);
    assert_eq!(hsmm.d_max, 60, "twice the longest mean duration");
}

#[test]
fn a_takeover_cut_inside_a_phase_continues_with_its_successors() {
    let durations = [15, 25, 15, 20];
    let data = phases(&durations, 6, 4);
    let (hmm, _) = hmm::train(&data, &settings(4), Topology::LeftRight).unwrap();
    let hsmm = Hsmm::from_hmm(hmm, &data, 0.5, None).unwrap();
    // One identity frame: the adapted components are the frame's own Gaussians.
    let layout = taskc_runtime::layout::Layout::new(
        vec![taskc_runtime::layout::Block {
            name: "x".into(),
            space: taskc_runtime::layout::Space::Euclidean(2),
        }],
        0,
    )
    .unwrap();
    let components = pog::adapt(
        &hsmm.hmm.emissions,
        &layout,
        &[taskc_runtime::frames::Frame::identity()],
    )
    .unwrap();
    // The operator moved through phase 0 and 12 steps into phase 1 (of 25).
    let first_demo = data.frame(0).columns(0, data.lengths()[0]);
    let cut = 14 + 12;
    let observed: Vec<DVector<f64>> = (0..cut)
        .map(|t| first_demo.column(t).into_owned())
        .collect();
    let mut forward = Forward::with_elapsed(&hsmm);
    for x in &observed {
        forward.step(Some(&log_emissions(&components, x)));
    }
    let (state, lasted) = forward.current();
    assert_eq!(state, 1);
    let lasted = lasted.unwrap();
    assert!((lasted - 12.0).abs() <= 1.0, "lasted {lasted}");
    let reproduction = plan(&layout, &hsmm, &components, &observed, cut + 60);
    let ahead = &reproduction.states[cut..];
    let runs = run_lengths(ahead, &[ahead.len()], 4);
    assert!(ahead.windows(2).all(|pair| pair[1] >= pair[0]), "{ahead:?}");
    assert!(runs[0].is_empty(), "{ahead:?}");
    // What remains of phase 1 (about 25 - 12 = 13 steps), then phases 2 and 3.
    assert!((runs[1][0] as i64 - 13).abs() <= 2, "{ahead:?}");
    assert!((runs[2][0] as i64 - 15).abs() <= 2, "{ahead:?}");
    assert_eq!(ahead[ahead.len() - 1], 3);
}

#[test]
fn baum_welch_stops_before_a_state_loses_all_its_data() {
    let data = phases(&[10, 10, 10], 4, 5);
    let (mut mixture, _) = taskc_runtime::gmm::train(&data, &settings(3)).unwrap();
    // A fourth component far from every datapoint: the first re-estimation would leave it
    // with nothing.
    let frame = &mut mixture.frames[0];
    frame
        .means
        .push(nalgebra::DVector::from_vec(vec![1000.0, 1000.0]));
    frame.covariances.push(nalgebra::DMatrix::identity(2, 2));
    mixture.priors = vec![0.25; 4];
    let start = hmm::hmm_from(&data, mixture, Topology::Ergodic).unwrap();
    let (model, report) = hmm::train_from(&data, &settings(4), start.clone()).unwrap();
    assert_eq!(
        report.termination,
        Termination::LostSupport { component: 4 }
    );
    assert_eq!(report.iterations, 0);
    assert_eq!(
        model, start,
        "the model kept is the last one with every state in use"
    );
}
