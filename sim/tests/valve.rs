//! The valve scene against the paper's recordings, its teacher against its success check,
//! and the check against deliberately bad motions.

use std::path::PathBuf;

use taskc_runtime::quat::angle_between as orientation_error;
use taskc_sim::arm::{Arm, Pose};
use taskc_sim::execute::execute;
use taskc_sim::report::Report;
use taskc_sim::style::Teacher;
use taskc_sim::teacher::{DemoSet, demonstrate_valve, valve_angles, write_valve_demos};
use taskc_sim::valve::{PAPER_ANGLES, ValveScene, Variation};

fn scene(degrees: f64) -> ValveScene {
    ValveScene::new(degrees.to_radians())
}

/// The first row's frame columns of a bundled recording: (valve_start, valve_goal).
fn recorded_frames(demo: usize) -> (Pose, Pose) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../data/baxter_valve/demo_{demo}.csv"));
    let mut reader = csv::Reader::from_path(path).unwrap();
    let headers = reader.headers().unwrap().clone();
    let row = reader.records().next().unwrap().unwrap();
    let value = |name: &str| {
        row[headers.iter().position(|h| h == name).unwrap()]
            .parse()
            .unwrap()
    };
    let pose = |frame: &str| Pose {
        position: ["x", "y", "z"]
            .map(|c| value(&format!("{frame}.p.{c}")))
            .into(),
        orientation: ["w", "x", "y", "z"].map(|c| value(&format!("{frame}.q.{c}"))),
    };
    (pose("valve_start"), pose("valve_goal"))
}

#[test]
fn the_scene_has_the_geometry_of_the_recordings() {
    for (i, degrees) in PAPER_ANGLES.iter().enumerate() {
        let (start, goal) = recorded_frames(i + 1);
        let frames = scene(*degrees).frames();
        let position = (frames[0].pose.position - start.position).norm();
        let angle = orientation_error(frames[0].pose.orientation, start.orientation).to_degrees();
        // The recorded frames are where a person grasped the handle: within 5 cm and
        // 16 deg of the scene's handle (demonstrations 7 and 8 grasped furthest off).
        assert!(
            position < 0.05 && angle < 16.0,
            "demo {}: {position} m, {angle} deg",
            i + 1
        );
        let goal_position = (frames[1].pose.position - goal.position).norm();
        assert!(goal_position < 0.01, "goal {goal_position} m");
        assert!(orientation_error(frames[1].pose.orientation, goal.orientation) < 0.01);
    }
}

#[test]
fn the_teachers_demonstrations_pass_the_check() {
    let arm = Arm::baxter_right();
    for (i, degrees) in PAPER_ANGLES.iter().enumerate() {
        let scene = scene(*degrees);
        let variation = Variation::random(i as u64, 0.15, 2.0, 2.0);
        let demonstration = demonstrate_valve(&arm, &scene, &variation, 200).unwrap();
        assert_eq!(demonstration.poses.len(), 200);
        let execution = execute(&arm, &scene.home, &demonstration.poses, 0.1).unwrap();
        let report = scene.check(&execution, &arm);
        println!("{degrees} deg:\n{report}");
        assert!(report.success(), "{degrees} deg:\n{report}");
    }
}

/// The teacher's demonstration of `demonstrated` deg, executed in the scene of `actual` deg.
fn executed_report(demonstrated: &ValveScene, actual: &ValveScene, keep: f64) -> Report {
    let arm = Arm::baxter_right();
    let demonstration = demonstrate_valve(&arm, demonstrated, &Variation::none(), 200).unwrap();
    let kept = (demonstration.poses.len() as f64 * keep) as usize;
    let execution = execute(&arm, &actual.home, &demonstration.poses[..kept], 0.1).unwrap();
    actual.check(&execution, &arm)
}

#[test]
fn the_check_fails_bad_motions_for_the_right_reason() {
    // Turning only half way: the wheel stops 45 deg short of open.
    let mut half = scene(90.0);
    half.goal_angle = 45f64.to_radians();
    let report = executed_report(&half, &scene(90.0), 1.0);
    assert_eq!(report.failed(), ["turned"], "{report}");
    let turned = report.criterion("turned").unwrap();
    assert!((turned.value - 45.0).abs() < 2.0, "{report}");
    // The motion for a valve at 90 deg, run with the valve at 135 deg: no grasp.
    let report = executed_report(&scene(90.0), &scene(135.0), 1.0);
    assert!(report.failed().contains(&"grasped"), "{report}");
    assert!(report.failed().contains(&"turned"), "{report}");
    // Stopping on the way back: released, but not home.
    let report = executed_report(&scene(90.0), &scene(90.0), 0.85);
    assert_eq!(report.failed(), ["home"], "{report}");
}

#[test]
fn demonstrations_are_deterministic_for_a_seed() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, seed: u64| {
        let set = DemoSet {
            count: 2,
            paper: true,
            seed,
            steps: 200,
            dt: 0.1,
            teacher: Teacher::Human,
        };
        let files = write_valve_demos(&dir.path().join(name), &set).unwrap();
        files
            .iter()
            .map(|f| std::fs::read_to_string(f).unwrap())
            .collect::<Vec<_>>()
    };
    let first = write("a", 3);
    assert_eq!(first, write("b", 3));
    assert_ne!(first, write("c", 4));
    let header = first[0].lines().next().unwrap();
    assert!(header.starts_with("t,x,y,z,qw,qx,qy,qz,dx,dy,dz,dqw,dqx,dqy,dqz,valve_start.p.x"));
    assert_eq!(first[0].lines().count(), 201);
    assert_eq!(valve_angles(8, true, 0)[2], 90f64.to_radians());
    let random = valve_angles(100, false, 0);
    assert!(
        random
            .iter()
            .all(|a| (0.0..=std::f64::consts::PI).contains(a))
    );
}
