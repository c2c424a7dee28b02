//! The simulator through the `taskc` binary: the teacher's demonstrations, a skill learned
//! from them executed and checked in the scene (`run --sim`), success rates in unseen
//! situations (`eval --trials`) and the whole-body generator (`sim dance`).

mod common;

use common::{succeed, taskc, text};

use std::path::Path;

#[test]
fn the_bundled_demonstrations_are_regenerated_bit_for_bit() {
    for (scene, bundled) in [
        ("valve", "data/valve_sim"),
        ("pick_place", "data/pick_place"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().to_str().unwrap();
        succeed(&[
            "sim", "demos", scene, "--preset", "paper", "-n", "8", "-o", out,
        ]);
        for i in 1..=8 {
            let name = format!("demo_{i}.csv");
            let kept = std::fs::read(Path::new(bundled).join(&name)).unwrap();
            let fresh = std::fs::read(dir.path().join(&name)).unwrap();
            assert!(
                kept == fresh,
                "{bundled}/{name} differs from a fresh run of the teacher"
            );
        }
    }
}

#[test]
fn the_scripted_teacher_is_still_there_and_differs_from_the_human_one() {
    let dir = tempfile::tempdir().unwrap();
    let write = |teacher: &str| {
        let out = dir.path().join(teacher);
        succeed(&[
            "sim",
            "demos",
            "valve",
            "--preset",
            "paper",
            "-n",
            "1",
            "--teacher",
            teacher,
            "-o",
            out.to_str().unwrap(),
        ]);
        std::fs::read_to_string(out.join("demo_1.csv")).unwrap()
    };
    let (human, scripted) = (write("human"), write("scripted"));
    assert_eq!(human.lines().next(), scripted.lines().next());
    assert_ne!(human, scripted);
    // The default is the human-like teacher, the one the bundled data were made with.
    let bundled = std::fs::read_to_string("data/valve_sim/demo_1.csv").unwrap();
    assert_eq!(human, bundled);
    let output = taskc(&["sim", "demos", "valve", "--teacher", "robotic", "-o", "x"]);
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn a_skill_learned_from_the_teacher_succeeds_in_the_scene() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("valve_sim.model.json");
    let model = model.to_str().unwrap();
    succeed(&["train", "tasks/valve_sim.task", "-o", model]);
    let report = succeed(&["run", "tasks/valve_sim.task", "--model", model, "--sim"]);
    for criterion in ["tracked", "grasped", "turned", "released", "home"] {
        assert!(
            report
                .lines()
                .any(|l| l.starts_with("ok") && l.contains(criterion)),
            "{criterion}:\n{report}"
        );
    }
    assert!(report.trim_end().ends_with("success"), "{report}");
    // Far beyond the demonstrated angles the arm cannot follow: a report and exit 1.
    let output = taskc(&[
        "run",
        "tasks/valve_sim.task",
        "--model",
        model,
        "--sim",
        "--initial-angle",
        "-90",
    ]);
    assert_eq!(output.status.code(), Some(1), "{}", text(&output.stdout));
    assert!(text(&output.stdout).contains("FAIL"));
    assert!(text(&output.stderr).contains("failed the scene's check"));
    let output = taskc(&[
        "run",
        "tasks/valve_sim.task",
        "--model",
        model,
        "--sim",
        "--horizon",
        "1",
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("at least two"),
        "{}",
        text(&output.stderr)
    );
}

#[test]
fn eval_reports_success_inside_and_beyond_the_demonstrated_range() {
    let output = succeed(&[
        "eval",
        "tasks/valve_sim.task",
        "--alphas",
        "1",
        "--trials",
        "40",
        "--format",
        "json",
    ]);
    let value: serde_json::Value = serde_json::from_str(&output).unwrap();
    let row = &value["rows"][0];
    let inside = row["success_inside"].as_f64().unwrap();
    let beyond = row["success_beyond"].as_f64().unwrap();
    assert!(inside >= 0.95, "{output}");
    // Up to 45 deg past either end of the demonstrated angles: the grasp still holds
    // (EXPERIMENTS.md, "Beyond the range with the human-like teacher").
    assert!(beyond >= 0.9, "{output}");
    let table = succeed(&[
        "eval",
        "tasks/valve_sim.task",
        "--alphas",
        "1",
        "--trials",
        "5",
    ]);
    assert!(table.contains("success inside"), "{table}");
}

#[test]
fn a_pick_and_place_skill_succeeds_in_unseen_situations() {
    let output = succeed(&[
        "eval",
        "tasks/pick_place.task",
        "--alphas",
        "1",
        "--trials",
        "40",
        "--format",
        "json",
    ]);
    let value: serde_json::Value = serde_json::from_str(&output).unwrap();
    let row = &value["rows"][0];
    let inside = row["success_inside"].as_f64().unwrap();
    assert!(inside >= 0.95, "{output}");
    // Boxes up to 6 cm beyond the demonstrated heights: the skill still gets over them.
    let beyond = row["success_beyond"].as_f64().unwrap();
    assert!(beyond >= 0.9, "{output}");
}

#[test]
fn the_simulator_refuses_tasks_without_a_scene() {
    let output = taskc(&["eval", "tasks/valve.task", "--alphas", "1", "--trials", "3"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("has none"),
        "{}",
        text(&output.stderr)
    );
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("valve.model.json");
    let model = model.to_str().unwrap();
    succeed(&["train", "tasks/valve.task", "-o", model]);
    let output = taskc(&["run", "tasks/valve.task", "--model", model, "--sim"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("has no scene"),
        "{}",
        text(&output.stderr)
    );
}

#[test]
fn bad_simulator_requests_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for (args, says) in [
        (
            vec!["sim", "demos", "valve", "-n", "0", "-o", out],
            "-n is 0",
        ),
        (
            vec!["sim", "demos", "valve", "--steps", "1", "-o", out],
            "--steps is 1",
        ),
        (
            vec!["sim", "demos", "valve", "--dt", "0", "-o", out],
            "--dt is 0",
        ),
        (vec!["sim", "dance", "--steps", "1", "-o", out], "steps"),
    ] {
        let output = taskc(&args);
        assert_eq!(output.status.code(), Some(1), "{args:?}");
        assert!(
            text(&output.stderr).contains(says),
            "{args:?}: {}",
            text(&output.stderr)
        );
    }
}

#[test]
fn the_dance_is_two_subjects_of_94_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let listed = succeed(&["sim", "dance", "-o", out, "--steps", "50", "--seed", "3"]);
    assert_eq!(listed.lines().count(), 2);
    for name in ["subject_1.csv", "subject_2.csv"] {
        let content = std::fs::read_to_string(dir.path().join(name)).unwrap();
        let header = content.lines().next().unwrap();
        assert_eq!(header.split(',').count(), 94);
        assert!(header.starts_with("t,root.x,root.y,root.z"));
        assert_eq!(content.lines().count(), 51);
    }
}

/// The joint-space valve task with its joint limits tightened until they bind: the QP
/// solution keeps every joint inside them at every step, where the unconstrained solution
/// of the same task crosses them.
#[cfg(feature = "qp")]
#[test]
fn joint_limits_hold_when_tightened_until_they_bind() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::env::current_dir().unwrap();
    let task = std::fs::read_to_string("tasks/valve_joints.task")
        .unwrap()
        .replace(
            "\"robots/baxter.task\"",
            &format!("\"{}\"", root.join("tasks/robots/baxter.task").display()),
        )
        .replace(
            "\"../data/valve_sim/demo_*.csv\"",
            &format!("\"{}\"", root.join("data/valve_sim/demo_*.csv").display()),
        )
        // s1 may not rise above -0.35 rad, nor e0 above 0.3 rad: the demonstrations do.
        .replace(
            "joints { min = baxter.joint_min, max = baxter.joint_max }",
            "joints { min = baxter.joint_min, max = [1.7017, -0.35, 0.3, 2.618, 3.059, 2.094, 3.059] rad }",
        );
    let path = dir.path().join("tight.task");
    std::fs::write(&path, task).unwrap();
    let path = path.to_str().unwrap();
    let model = dir.path().join("tight.model.json");
    let model = model.to_str().unwrap();
    succeed(&["train", path, "-o", model]);
    let column = |csv: &str, name: &str| -> Vec<f64> {
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let index = header.iter().position(|h| *h == name).unwrap();
        lines
            .map(|line| line.split(',').nth(index).unwrap().parse().unwrap())
            .collect()
    };
    let constrained = succeed(&["run", path, "--model", model, "--demo", "1"]);
    let free = succeed(&[
        "run", path, "--model", model, "--demo", "1", "--solver", "riccati",
    ]);
    for (joint, max) in [("s1", -0.35), ("e0", 0.3)] {
        let held = column(&constrained, joint)
            .into_iter()
            .fold(f64::MIN, f64::max);
        let crossed = column(&free, joint).into_iter().fold(f64::MIN, f64::max);
        assert!(held <= max + 1e-5, "{joint}: {held} above {max}");
        assert!(
            crossed > max + 0.05,
            "{joint}: the limit does not bind ({crossed})"
        );
    }
    for (joint, speed) in [("ds0", 2.0), ("ds1", 2.0), ("dw2", 4.0)] {
        let fastest = column(&constrained, joint)
            .into_iter()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(fastest <= speed + 1e-5, "{joint}: {fastest} rad/s");
    }
}

#[test]
fn pick_and_place_demonstrations_are_deterministic_and_carry_both_frames() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str| {
        let out = dir.path().join(name);
        succeed(&[
            "sim",
            "demos",
            "pick_place",
            "--preset",
            "paper",
            "-n",
            "2",
            "-o",
            out.to_str().unwrap(),
        ]);
        std::fs::read_to_string(out.join("demo_2.csv")).unwrap()
    };
    let first = write("a");
    assert_eq!(first, write("b"));
    let header = first.lines().next().unwrap();
    assert!(
        header.contains("object.p.x") && header.contains("obstacle.q.z"),
        "{header}"
    );
    assert_eq!(first.lines().count(), 201);
    // Fewer demonstrations into the same folder: the set is replaced whole, so none is left
    // over from the larger one, and a file that is not a demonstration stays.
    std::fs::write(dir.path().join("a").join("notes.txt"), "mine").unwrap();
    let again = dir.path().join("a");
    let output = taskc(&[
        "sim",
        "demos",
        "pick_place",
        "-n",
        "1",
        "-o",
        again.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    assert!(again.join("demo_1.csv").exists());
    assert!(!again.join("demo_2.csv").exists());
    assert_eq!(
        std::fs::read_to_string(again.join("notes.txt")).unwrap(),
        "mine"
    );
}
