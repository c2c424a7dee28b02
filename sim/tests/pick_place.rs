//! The pick-and-place scene: its teacher against its success check, and the check against
//! deliberately bad motions.

use nalgebra::Vector3;
use taskc_sim::arm::{Arm, Pose};
use taskc_sim::execute::execute;
use taskc_sim::path::{self, Segment};
use taskc_sim::pick_place::{ObjectRanges, PickPlaceScene, Variation};
use taskc_sim::report::Report;
use taskc_sim::teacher::{demonstrate_pick_place, pick_place_scenes};

fn executed(scene: &PickPlaceScene, poses: &[Pose]) -> Report {
    let arm = Arm::baxter_right();
    let execution = execute(&arm, &scene.home, poses, 0.1).unwrap();
    scene.check(&execution)
}

#[test]
fn the_teachers_demonstrations_pass_the_check() {
    let arm = Arm::baxter_right();
    for (i, scene) in pick_place_scenes(8, true, 0).iter().enumerate() {
        let variation = Variation::random(i as u64, 0.15, 2.0);
        let demonstration = demonstrate_pick_place(&arm, scene, &variation, 200).unwrap();
        let report = executed(scene, &demonstration.poses);
        assert!(report.success(), "demo {}:\n{report}", i + 1);
    }
}

#[test]
fn the_check_fails_bad_motions_for_the_right_reason() {
    let arm = Arm::baxter_right();
    let scene = PickPlaceScene::new().with_height(0.14);
    let good = demonstrate_pick_place(&arm, &scene, &Variation::none(), 200).unwrap();
    // Stopping half way: picked, never placed, the object still hanging above the table.
    let report = executed(&scene, &good.poses[..100]);
    assert!(report.failed().contains(&"placed"), "{report}");
    assert!(report.criterion("picked").unwrap().passed, "{report}");
    let hanging = good.poses[99].position.z - scene.target.z;
    assert!(
        report.criterion("placed").unwrap().value >= hanging,
        "{report}"
    );
    // The motion demonstrated over a low box, run with a high one: through the box.
    let low =
        demonstrate_pick_place(&arm, &scene.with_height(0.06), &Variation::none(), 200).unwrap();
    let report = executed(&scene.with_height(0.2), &low.poses);
    assert_eq!(report.failed(), ["clear"], "{report}");
    // The object moved 5 cm after the demonstration: nothing picked, nothing placed.
    let mut moved = scene.clone();
    moved.object += Vector3::new(0.05, 0.0, 0.0);
    let report = executed(&moved, &good.poses);
    assert!(report.failed().contains(&"picked"), "{report}");
    // Placed 4 cm off the cross.
    let mut elsewhere = scene.clone();
    elsewhere.target += Vector3::new(0.0, 0.04, 0.0);
    let report = executed(&elsewhere, &good.poses);
    assert_eq!(report.failed(), ["placed"], "{report}");
}

#[test]
fn the_box_distance_is_zero_inside_and_euclidean_outside() {
    let scene = PickPlaceScene::new().with_height(0.1);
    let top = scene.obstacle;
    assert_eq!(
        scene.box_distance(&(top - Vector3::new(0.0, 0.0, 0.05))),
        0.0
    );
    assert!((scene.box_distance(&(top + Vector3::new(0.0, 0.0, 0.07))) - 0.07).abs() < 1e-12);
    let corner = top + Vector3::new(0.1 + 0.03, 0.05 + 0.04, 0.0);
    assert!((scene.box_distance(&corner) - 0.05).abs() < 1e-12);
    // A straight path through the box fails the clearance criterion of a pose sequence.
    let through = path::sample(
        &[Segment::line(
            Pose {
                position: top + Vector3::new(0.0, -0.2, -0.05),
                orientation: PickPlaceScene::down(0.0),
            },
            Pose {
                position: top + Vector3::new(0.0, 0.2, -0.05),
                orientation: PickPlaceScene::down(0.0),
            },
            1.0,
        )],
        0.01,
    );
    let contact = scene.contact(&through);
    assert_eq!(contact.clearance, 0.0);
}

#[test]
fn the_paper_preset_trains_on_the_corners_of_the_object_poses_and_tests_inside() {
    let nominal = PickPlaceScene::new();
    let scenes = pick_place_scenes(8, true, 0);
    let offsets: Vec<[f64; 3]> = scenes.iter().map(|s| s.object_offset(&nominal)).collect();
    let training: Vec<[f64; 3]> = offsets.iter().step_by(2).copied().collect();
    let spanned = ObjectRanges::spanning(&training);
    let protocol = ObjectRanges::protocol();
    for (got, want) in [
        (spanned.x, protocol.x),
        (spanned.y, protocol.y),
        (spanned.yaw, protocol.yaw),
    ] {
        assert!((got.0 - want.0).abs() < 1e-12 && (got.1 - want.1).abs() < 1e-12);
    }
    for offset in offsets.iter().skip(1).step_by(2) {
        assert!(
            offset[0].abs() < 0.04 && offset[1].abs() < 0.04,
            "{offset:?}"
        );
        assert!(offset[2].abs() < 30f64.to_radians(), "{offset:?}");
    }
    // The box is raised in successive demonstrations.
    let heights: Vec<f64> = scenes.iter().map(|s| s.obstacle_size.z).collect();
    assert!(
        heights.windows(2).all(|pair| pair[1] > pair[0]),
        "{heights:?}"
    );
    // Situations drawn within a range stay inside it.
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
    for _ in 0..50 {
        let [x, y, yaw] = nominal.moved(&mut rng, &spanned).object_offset(&nominal);
        assert!(x.abs() <= 0.04 && y.abs() <= 0.04 && yaw.abs() <= 30f64.to_radians());
    }
}
