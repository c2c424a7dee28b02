//! The simulated Baxter right arm against the real robot's recorded valve logs, and its
//! Jacobian and inverse kinematics against its own forward kinematics.

use std::path::PathBuf;

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use taskc_runtime::quat;
use taskc_sim::arm::pose_error;
use taskc_sim::{Arm, DOF, IkError, IkSettings, Joints, Pose, TrackSettings};

/// One row of a bundled raw log: time, joint angles and the tool pose the robot reported.
struct Sample {
    t: f64,
    joints: Joints,
    pose: Pose,
}

/// The bundled subsets of the raw logs (every 50th row, 10 Hz).
const LOGS: [&str; 3] = ["raw_demo_1_part1", "raw_demo_1_part2", "raw_demo_4_part1"];

fn recorded(name: &str) -> Vec<Sample> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../data/baxter_valve/raw")
        .join(format!("{name}.csv"));
    let mut reader = csv::Reader::from_path(&path).expect("bundled raw log");
    let headers = reader.headers().expect("header row").clone();
    let column = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{}: no column {name}", path.display()))
    };
    let joints = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"].map(column);
    let position = ["x", "y", "z"].map(column);
    // The logged quaternion `qa, qb, qc, qd` is w, x, y, z.
    let orientation = ["qa", "qb", "qc", "qd"].map(column);
    let time = column("t");
    reader
        .records()
        .map(|record| {
            let record = record.expect("csv row");
            let value = |i: usize| record[i].parse::<f64>().expect("number");
            Sample {
                t: value(time),
                joints: Joints::from_fn(|i, _| value(joints[i])),
                pose: Pose {
                    position: Vector3::from(position.map(value)),
                    orientation: orientation.map(value),
                },
            }
        })
        .collect()
}

fn angle_between(a: quat::Quat, b: quat::Quat) -> f64 {
    2.0 * quat::dot(a, b).abs().min(1.0).acos()
}

fn random_joints(arm: &Arm, rng: &mut ChaCha8Rng) -> Joints {
    Joints::from_fn(|i, _| rng.random_range(arm.limits.lower[i]..arm.limits.upper[i]))
}

fn within_limits(arm: &Arm, q: &Joints) -> bool {
    arm.limits.check(q).is_ok()
}

#[test]
fn forward_kinematics_reproduces_the_recorded_robot() {
    let arm = Arm::baxter_right();
    let (mut position_errors, mut angle_errors) = (Vec::new(), Vec::new());
    for sample in LOGS.iter().flat_map(|name| recorded(name)) {
        let pose = arm.forward(&sample.joints);
        position_errors.push((pose.position - sample.pose.position).norm());
        angle_errors.push(angle_between(pose.orientation, sample.pose.orientation));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let (mean_mm, max_mm) = (mean(&position_errors) * 1e3, max(&position_errors) * 1e3);
    assert!(
        position_errors.len() > 100,
        "{} samples",
        position_errors.len()
    );
    assert!(
        mean_mm <= 5.0,
        "position error mean {mean_mm:.4} mm, max {max_mm:.4} mm"
    );
    // The calibration reproduces the logs to 0.02 mm: more means its constants changed.
    assert!(
        max_mm <= 0.1,
        "position error mean {mean_mm:.4} mm, max {max_mm:.4} mm"
    );
    let (mean_deg, max_deg) = (
        mean(&angle_errors).to_degrees(),
        max(&angle_errors).to_degrees(),
    );
    assert!(
        max_deg <= 0.05,
        "orientation error mean {mean_deg:.4} deg, max {max_deg:.4} deg"
    );
}

#[test]
fn jacobian_matches_finite_differences_of_forward_kinematics() {
    let arm = Arm::baxter_right();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let h = 1e-6;
    for _ in 0..50 {
        let q = random_joints(&arm, &mut rng);
        let jacobian = arm.jacobian(&q);
        for joint in 0..DOF {
            let mut ahead = q;
            let mut behind = q;
            ahead[joint] += h;
            behind[joint] -= h;
            // Position difference and rotation vector between the two poses: the twist.
            let twist = pose_error(&arm.tool_frame(&ahead), &arm.tool_frame(&behind)) / (2.0 * h);
            let column = jacobian.column(joint);
            let linear = (twist.fixed_rows::<3>(0) - column.fixed_rows::<3>(0)).norm();
            let angular = (twist.fixed_rows::<3>(3) - column.fixed_rows::<3>(3)).norm();
            assert!(
                linear < 1e-6 && angular < 1e-6,
                "joint {joint} at {q:?}: linear {linear:e}, angular {angular:e}"
            );
        }
    }
}

#[test]
fn inverse_kinematics_reaches_random_reachable_poses_within_limits() {
    let arm = Arm::baxter_right();
    let settings = IkSettings::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let trials = 100;
    let mut from_seed = 0;
    for _ in 0..trials {
        let goal = random_joints(&arm, &mut rng);
        let seed = random_joints(&arm, &mut rng);
        let target = arm.forward(&goal);
        let solution = arm
            .solve(&target, &seed, &settings)
            .unwrap_or_else(|e| panic!("goal {goal:?} from seed {seed:?}: {e}"));
        assert!(within_limits(&arm, &solution.joints), "{solution:?}");
        let reached = arm.forward(&solution.joints);
        let position_error = (reached.position - target.position).norm();
        let angle_error = angle_between(reached.orientation, target.orientation);
        assert!(
            position_error <= 1e-3 && angle_error <= 0.5f64.to_radians(),
            "goal {goal:?}: {position_error} m, {angle_error} rad"
        );
        from_seed += usize::from(solution.restarts == 0);
    }
    // Random seeds are often far from any solution, across joint limits: without restarts
    // about 60 % converge; fewer than a third would mean the local descent got worse.
    assert!(
        from_seed * 3 >= trials,
        "{from_seed} of {trials} without restarts"
    );
}

#[test]
fn inverse_kinematics_reports_an_unreachable_pose() {
    let arm = Arm::baxter_right();
    let seed = arm.limits.middle();
    let mut target = arm.forward(&seed);
    target.position += Vector3::new(3.0, 0.0, 0.0);
    match arm.solve(&target, &seed, &IkSettings::default()) {
        Err(IkError::Unreachable { position_error, .. }) => {
            assert!(position_error > 1.0, "{position_error}")
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
}

#[test]
fn inverse_kinematics_rejects_bad_input() {
    let arm = Arm::baxter_right();
    let seed = arm.limits.middle();
    let mut target = arm.forward(&seed);
    let mut outside = seed;
    outside[3] = -0.2;
    assert!(matches!(
        arm.solve(&target, &outside, &IkSettings::default()),
        Err(IkError::OutsideLimits { joint: "e1", .. })
    ));
    target.position.x = f64::NAN;
    assert_eq!(
        arm.solve(&target, &seed, &IkSettings::default()),
        Err(IkError::InvalidTarget)
    );
}

/// Every step of `joints` (from `start`, every `dt`) within Baxter's joint velocity limits of
/// 2, 2, 2, 2, 4, 4, 4 rad/s (s0..w2), and every configuration within the position limits.
fn assert_within_velocity_limits(arm: &Arm, start: &Joints, joints: &[Joints], dt: f64) {
    let mut previous = *start;
    for (k, q) in joints.iter().enumerate() {
        assert!(within_limits(arm, q), "step {k}: {q:?}");
        for i in 0..DOF {
            let speed = (q[i] - previous[i]).abs() / dt;
            assert!(
                speed <= arm.limits.velocity[i] * (1.0 + 1e-9),
                "step {k}, joint {i}: {speed} rad/s"
            );
        }
        previous = *q;
    }
}

#[test]
fn tracking_follows_a_recorded_demonstration() {
    let arm = Arm::baxter_right();
    assert_eq!(
        arm.limits.velocity.as_slice(),
        &[2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0]
    );
    let samples = recorded("raw_demo_1_part1");
    let dt = (samples[samples.len() - 1].t - samples[0].t) / (samples.len() - 1) as f64;
    let targets: Vec<Pose> = samples.iter().map(|s| s.pose).collect();
    let settings = TrackSettings {
        dt,
        ..TrackSettings::default()
    };
    let start = samples[0].joints;
    let tracking = arm.track(&targets, &start, &settings).expect("tracking");
    assert_eq!(tracking.joints.len(), targets.len());
    assert_within_velocity_limits(&arm, &start, &tracking.joints, dt);
    let worst_position = tracking.position_errors.iter().copied().fold(0.0, f64::max);
    let worst_angle = tracking.angle_errors.iter().copied().fold(0.0, f64::max);
    assert!(
        worst_position <= 1e-3 && worst_angle <= 0.5f64.to_radians(),
        "worst {worst_position} m, {worst_angle} rad"
    );
}

#[test]
fn tracking_a_too_fast_trajectory_stays_within_velocity_limits() {
    let arm = Arm::baxter_right();
    let start = Joints::from([0.3, -0.5, -0.3, 1.5, 1.0, -0.9, 0.0]);
    let end = start + Joints::from([0.5, 0.4, 0.3, -0.5, 0.6, 0.5, 0.8]);
    let (from, to) = (arm.forward(&start), arm.forward(&end));
    // The whole motion in 0.1 s, then held for 1.4 s.
    let dt = 0.01;
    let targets: Vec<Pose> = (1..=150)
        .map(|k| {
            let s = (k as f64 / 10.0).min(1.0);
            Pose {
                position: from.position.lerp(&to.position, s),
                orientation: quat::slerp(from.orientation, to.orientation, s),
            }
        })
        .collect();
    let settings = TrackSettings {
        dt,
        ..TrackSettings::default()
    };
    let tracking = arm.track(&targets, &start, &settings).expect("tracking");
    assert_within_velocity_limits(&arm, &start, &tracking.joints, dt);
    let lag = tracking.position_errors[9];
    assert!(lag > 0.05, "the arm kept up with {lag} m of error");
    let last = tracking.position_errors.len() - 1;
    assert!(
        tracking.position_errors[last] <= 1e-3 && tracking.angle_errors[last] <= 1e-2,
        "still {} m, {} rad away at the end",
        tracking.position_errors[last],
        tracking.angle_errors[last]
    );
}
