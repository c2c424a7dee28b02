//! The human-like teacher measured on its own output: fifty valve demonstrations give back
//! the statistics it was given, within the sampling error of fifty, and the label-free
//! measurement of EXPERIMENTS.md gives the recordings' numbers within the stated margins.
//! Every human-like demonstration of both scenes passes the scene's check.

use nalgebra::Vector3;
use taskc_sim::arm::Arm;
use taskc_sim::calibration::{self, Recording, Summary};
use taskc_sim::execute::{TRACKING_STEP, execute};
use taskc_sim::pick_place::PickPlaceScene;
use taskc_sim::style::{HUMAN, Spread, Teacher};
use taskc_sim::teacher::{
    demonstrate_pick_place, demonstrate_valve, perform, pick_place_scenes, pick_place_variation,
    valve_angles, valve_variation,
};
use taskc_sim::valve::ValveScene;

const COUNT: usize = 50;

/// Mean and standard deviation.
fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// `values` drawn with this mean and standard deviation, to within three standard errors
/// (of the mean: sigma / sqrt(n); of the deviation: about sigma / sqrt(2 n)) and `slack`.
fn assert_drawn(what: &str, values: &[f64], mean: f64, deviation: f64, slack: f64) {
    let n = values.len() as f64;
    let (m, s) = mean_std(values);
    let mean_error = 3.0 * deviation / n.sqrt() + slack;
    let deviation_error = 3.0 * deviation / (2.0 * n).sqrt() + slack;
    assert!(
        (m - mean).abs() <= mean_error,
        "{what}: mean {m:.5}, given {mean:.5} (within {mean_error:.5})"
    );
    assert!(
        (s - deviation).abs() <= deviation_error,
        "{what}: deviation {s:.5}, given {deviation:.5} (within {deviation_error:.5})"
    );
}

fn assert_spread(what: &str, values: &[f64], spread: &Spread) {
    // A move lasts a whole number of tracking steps.
    assert_drawn(
        what,
        values,
        spread.mean,
        spread.mean * spread.cv,
        TRACKING_STEP,
    );
}

/// The valve scenes of the test: the paper's angles, repeated.
fn scenes() -> Vec<ValveScene> {
    valve_angles(COUNT, true, 0)
        .into_iter()
        .map(ValveScene::new)
        .collect()
}

#[test]
fn the_human_teachers_timing_is_the_one_it_was_given() {
    let arm = Arm::baxter_right();
    let mut by_phase: Vec<Vec<f64>> = vec![Vec::new(); 9];
    let mut turn_factors = Vec::new();
    let mut turn_stops = 0usize;
    for (seed, scene) in scenes().iter().enumerate() {
        let variation = valve_variation(Teacher::Human, seed as u64);
        let steps = scene.teacher_moves(&arm, &variation).unwrap();
        let performed = perform(&arm, &scene.home, &steps).unwrap();
        let mut seconds = [0.0; 9];
        // The first sample is the start, before any move.
        for &phase in &performed.phases[1..] {
            seconds[phase] += TRACKING_STEP;
        }
        for (phase, value) in seconds.iter().enumerate() {
            by_phase[phase].push(*value);
        }
        let [base, per_half_turn] = HUMAN.turn_seconds;
        let nominal = base + per_half_turn * scene.initial_angle.abs() / std::f64::consts::PI;
        let stop = variation.turn_stop.map_or(0.0, |(_, seconds)| seconds);
        turn_stops += usize::from(variation.turn_stop.is_some());
        turn_factors.push((seconds[4] - stop) / nominal);
    }
    let sum = |a: usize, b: usize| -> Vec<f64> {
        by_phase[a]
            .iter()
            .zip(&by_phase[b])
            .map(|(x, y)| x + y)
            .collect()
    };
    assert_spread("rest at the start", &by_phase[0], &HUMAN.rest_start);
    assert_spread("reach and approach", &sum(1, 2), &HUMAN.go);
    assert_spread("grasp", &by_phase[3], &HUMAN.grasp);
    assert_spread("hold", &by_phase[5], &HUMAN.hold);
    assert_spread("release and return", &sum(6, 7), &HUMAN.retreat);
    assert_spread("rest at the end", &by_phase[8], &HUMAN.rest_end);
    assert_drawn(
        "turn, as a factor of its nominal duration",
        &turn_factors,
        HUMAN.turn.mean,
        HUMAN.turn.mean * HUMAN.turn.cv,
        0.01,
    );
    let share = turn_stops as f64 / COUNT as f64;
    let binomial = 3.0 * (HUMAN.stop_turn * (1.0 - HUMAN.stop_turn) / COUNT as f64).sqrt();
    assert!((share - HUMAN.stop_turn).abs() <= binomial, "{share}");
}

#[test]
fn the_human_teachers_grasp_and_jitter_are_the_ones_it_was_given() {
    let arm = Arm::baxter_right();
    let mut offsets: Vec<Vector3<f64>> = Vec::new();
    let mut tilts: Vec<Vector3<f64>> = Vec::new();
    let mut tremors = Vec::new();
    for (seed, scene) in scenes().iter().enumerate() {
        let variation = valve_variation(Teacher::Human, seed as u64);
        // The grasp as performed (a short stay may fall between two recorded rows) ...
        let steps = scene.teacher_moves(&arm, &variation).unwrap();
        let performed = perform(&arm, &scene.home, &steps).unwrap();
        let handle = scene.frames()[0].pose;
        let grasp = performed
            .poses
            .iter()
            .zip(&performed.phases)
            .filter(|&(_, &phase)| phase == 3)
            .map(|(pose, _)| pose);
        offsets.push(calibration::mean_position_in(grasp.clone(), &handle));
        tilts.push(calibration::mean_rotation_in(grasp, &handle));
        // ... and the jitter as recorded, in the stays on the handle.
        let shown = demonstrate_valve(&arm, scene, &variation, 200).unwrap();
        let held: Vec<usize> = (0..200)
            .filter(|&k| shown.phases[k] == 3 || shown.phases[k] == 5)
            .collect();
        if !held.is_empty() {
            tremors.push(calibration::tremor(&shown.poses, &held).0);
        }
    }
    // The arm tracks the grasp to within a fraction of a millimetre.
    let tracked = 2e-4;
    for axis in 0..3 {
        let values: Vec<f64> = offsets.iter().map(|o| o[axis]).collect();
        let spread = HUMAN.grasp_spread[axis];
        // Draws further than 15 mm from the handle are drawn again: a few per cent less.
        assert_drawn(
            &format!("grasp offset, axis {axis}"),
            &values,
            HUMAN.grasp_bias[axis],
            spread,
            tracked + 0.05 * spread,
        );
        let values: Vec<f64> = tilts.iter().map(|t| t[axis]).collect();
        assert_drawn(
            &format!("grasp tilt, axis {axis}"),
            &values,
            HUMAN.grasp_tilt[axis],
            HUMAN.grasp_turn,
            1e-3,
        );
    }
    // White noise of deviation s per axis leaves a 5-point quadratic smoother's residual of
    // s sqrt(630 / 1225) per axis.
    let expected = HUMAN.jitter_position * (3.0 * 630.0 / 1225.0f64).sqrt();
    let (tremor, _) = mean_std(&tremors);
    assert!(
        (tremor - expected).abs() < 0.1 * expected,
        "jitter {tremor:.6} m, expected {expected:.6} m"
    );
}

/// The label-free statistics of EXPERIMENTS.md, on the fifty demonstrations, against the
/// eight recordings': phase means within 15 % (and 0.2 s), the grasp's spread and bias
/// within 2 mm, the stop rates within 20 points, the jitter within 15 %.
#[test]
fn the_human_teacher_measures_like_the_recordings() {
    let arm = Arm::baxter_right();
    let scenes = scenes();
    let measured: Vec<_> = scenes
        .iter()
        .enumerate()
        .map(|(seed, scene)| {
            let variation = valve_variation(Teacher::Human, seed as u64);
            let shown = demonstrate_valve(&arm, scene, &variation, 200).unwrap();
            let recording = Recording {
                poses: shown.poses,
                start_handle: shown.frames[0].pose,
                goal_handle: shown.frames[1].pose,
                dt: 0.1,
            };
            calibration::measure(&recording).expect("the phases are told apart")
        })
        .collect();
    let turns: Vec<f64> = scenes.iter().map(|s| s.initial_angle.abs()).collect();
    let summary = Summary::of(&measured, &turns);
    // EXPERIMENTS.md, "The recordings against the teacher" (data/baxter_valve).
    let recorded = [1.61, 5.10, 1.32, 4.85, 1.11, 4.36, 1.64];
    for (p, expected) in recorded.iter().enumerate() {
        let (mean, _) = summary.durations[p];
        assert!(
            (mean - expected).abs() <= (0.15 * expected).max(0.2),
            "{}: {mean:.2} s against {expected:.2} s",
            calibration::PHASES[p]
        );
    }
    assert!((summary.grasp_spread - 0.0076).abs() < 0.002, "{summary:?}");
    assert!(
        (summary.grasp_bias.norm() - 0.0053).abs() < 0.002,
        "{summary:?}"
    );
    assert!((summary.hold_spread - 0.0067).abs() < 0.002, "{summary:?}");
    for (share, expected) in summary.stopping.iter().zip([0.125, 0.375, 0.5]) {
        assert!((share - expected).abs() <= 0.2, "{summary:?}");
    }
    assert!(
        (summary.tremor - 0.00063).abs() < 0.15 * 0.00063,
        "{summary:?}"
    );
}

#[test]
fn every_human_demonstration_passes_the_scenes_check() {
    let arm = Arm::baxter_right();
    for (seed, scene) in scenes().iter().enumerate().take(16) {
        let variation = valve_variation(Teacher::Human, seed as u64);
        let shown = demonstrate_valve(&arm, scene, &variation, 200).unwrap();
        let execution = execute(&arm, &scene.home, &shown.poses, 0.1).unwrap();
        let report = scene.check(&execution, &arm);
        assert!(report.success(), "valve, seed {seed}:\n{report}");
    }
    let scenes: Vec<PickPlaceScene> = pick_place_scenes(16, true, 0);
    for (seed, scene) in scenes.iter().enumerate() {
        let variation = pick_place_variation(Teacher::Human, seed as u64);
        let shown = demonstrate_pick_place(&arm, scene, &variation, 200).unwrap();
        let execution = execute(&arm, &scene.home, &shown.poses, 0.1).unwrap();
        let report = scene.check(&execution);
        assert!(report.success(), "pick-and-place, seed {seed}:\n{report}");
    }
}
