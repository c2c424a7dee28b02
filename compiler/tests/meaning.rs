//! What checked task files mean: values in SI, defaults left to the runtime, names resolved.
//! One helper, `task`, runs the checker on in-memory files.

use std::path::Path;

use taskc_compiler::task::{
    Acceleration, BasisUpdate, ControlWeight, FrameSource, Init, LimitTarget, SceneKind, Solver,
    Space, Task,
};
use taskc_compiler::{MemoryLoader, check_path};

const BASE: &str = "task t\ndt = 0.1 s\nstate { position = R3, orientation = quat }\nframe goal { from = columns }\ndemos { files = \"demos/*.csv\" }\nmodel { k = 3 }\n";

/// Checks `main.task` holding `source` (with `lib.task` beside it) and returns the task,
/// failing the test with the diagnostics if there are any.
fn task(source: &str, lib: &str) -> Task {
    let loader = MemoryLoader::default()
        .with("main.task", source)
        .with("lib.task", lib);
    let compilation = check_path(Path::new("main.task"), &loader).unwrap();
    let codes: Vec<_> = compilation
        .diagnostics
        .iter()
        .map(|d| (d.diagnostic.code, d.diagnostic.message.clone()))
        .collect();
    assert!(codes.is_empty(), "{codes:?}");
    compilation.task.expect("a task")
}

fn codes(source: &str) -> Vec<&'static str> {
    let loader = MemoryLoader::default().with("main.task", source);
    let compilation = check_path(Path::new("main.task"), &loader).unwrap();
    assert!(compilation.task.is_none() || compilation.diagnostics.is_empty());
    compilation
        .diagnostics
        .iter()
        .map(|d| d.diagnostic.code)
        .collect()
}

#[test]
fn the_bundled_valve_task_means_what_the_paper_says() {
    let loader = taskc_compiler::FsLoader;
    let compilation = check_path(Path::new("../tasks/valve.task"), &loader).unwrap();
    let task = compilation.task.expect("valve checks clean");
    assert_eq!(task.name, "valve");
    assert_eq!(task.dt, 0.1);
    assert_eq!(task.dimension(), 14);
    assert_eq!(task.blocks[0].space, Space::Euclidean(3));
    assert_eq!(task.blocks[1].space, Space::Quaternion);
    let names = |columns: &[taskc_compiler::task::Column]| {
        columns.iter().map(|c| c.name.clone()).collect::<Vec<_>>()
    };
    assert_eq!(names(&task.blocks[1].columns), ["qw", "qx", "qy", "qz"]);
    assert_eq!(
        names(task.blocks[0].rate_columns.as_ref().unwrap()),
        ["dx", "dy", "dz"]
    );
    assert_eq!(task.frames.len(), 2);
    assert_eq!(
        task.frames[0].source,
        FrameSource::Columns {
            prefix: "valve_start".into(),
            varying: false
        }
    );
    assert_eq!(
        task.demos
            .train
            .as_ref()
            .unwrap()
            .iter()
            .map(|i| i.number)
            .collect::<Vec<_>>(),
        [1, 2, 3, 4]
    );
    assert_eq!(
        task.demos.test.iter().map(|i| i.number).collect::<Vec<_>>(),
        [5, 6, 7, 8]
    );
    assert_eq!(task.model.k, 7);
    assert_eq!(task.model.alpha, Some(1.0));
    assert_eq!(task.model.init, Some(Init::KBins));
    assert_eq!(task.model.b0, Some(0.1));
    assert_eq!(task.model.d_max.map(|(steps, _)| steps), Some(100));
    assert_eq!(task.controller.horizon.map(|(steps, _)| steps), Some(200));
    assert_eq!(task.controller.r, Some(ControlWeight::Uniform(9.0)));
    assert_eq!(task.controller.solver, Some(Solver::Riccati));
}

#[test]
fn defaults_are_left_to_the_runtime_and_columns_follow_the_layout() {
    let task = task(BASE, "");
    assert_eq!(task.derivatives, 1);
    assert_eq!(task.model.alpha, None);
    assert_eq!(task.controller.horizon, None);
    assert!(task.demos.train.is_none());
    let columns: Vec<_> = task.blocks[0]
        .columns
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(columns, ["position.x", "position.y", "position.z"]);
    let quaternion: Vec<_> = task.blocks[1]
        .columns
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(
        quaternion,
        [
            "orientation.w",
            "orientation.x",
            "orientation.y",
            "orientation.z"
        ]
    );
    assert!(task.blocks[0].rate_columns.is_none());
}

#[test]
fn quantities_are_converted_to_si_and_durations_to_steps() {
    let source = format!(
        "{BASE}controller {{\n  horizon = 12 s\n  limits {{ position = {{ min = [-50, -50, 0] cm, max = 1 m }} }}\n  rate_limits {{ position = {{ abs = 250 mm/s }} }}\n  control_limits {{ orientation = {{ abs = 3 }} }}\n}}\n"
    );
    let task = task(&source, "");
    assert_eq!(task.controller.horizon.map(|(steps, _)| steps), Some(120));
    let limits = &task.controller.limits;
    assert_eq!(limits.len(), 3);
    assert_eq!(limits[0].target, LimitTarget::Value);
    assert_eq!(limits[0].min, [-0.5, -0.5, 0.0]);
    assert_eq!(limits[0].max, [1.0, 1.0, 1.0]);
    assert_eq!(limits[1].target, LimitTarget::Rate);
    assert_eq!(limits[1].min, [-0.25, -0.25, -0.25]);
    assert_eq!(limits[2].block, "orientation");
    assert_eq!(limits[2].max, [3.0; 4]);
    let half_open = task_with_limits("limits { position = { min = 0 m } }");
    assert_eq!(half_open.max, [f64::INFINITY; 3]);
}

fn task_with_limits(limits: &str) -> taskc_compiler::task::Limit {
    task(&format!("{BASE}controller {{ {limits} }}\n"), "")
        .controller
        .limits
        .remove(0)
}

#[test]
fn constant_poses_and_rpy() {
    let source = BASE.replace(
        "frame goal { from = columns }",
        "frame table { from = pose, position = [60, -20, 0] cm, rpy = [0, 0, 90] deg }\nframe world { from = identity }",
    );
    let task = task(&source, "");
    let FrameSource::Pose { pose } = task.frames[0].source else {
        panic!("a pose")
    };
    let (position, quat) = (pose.position(), pose.quat());
    assert_eq!(position, [0.6, -0.2, 0.0]);
    let half = std::f64::consts::FRAC_1_SQRT_2;
    assert!((quat[0] - half).abs() < 1e-15 && (quat[3] - half).abs() < 1e-15);
    assert_eq!(task.frames[1].source, FrameSource::Identity);
}

#[test]
fn constants_resolve_through_namespaces_and_chains() {
    let lib = "let speed = 25 cm/s\nlet top = speed\n";
    let source = format!(
        "use \"lib.task\" as robot\nlet reach = [0.9, 0.9, 0.9] m\nlet far = reach\n{BASE}controller {{\n  limits {{ position = {{ max = far }} }}\n  rate_limits {{ position = {{ abs = robot.top }} }}\n}}\n"
    );
    let task = task(&source, lib);
    assert_eq!(task.controller.limits[0].max, [0.9; 3]);
    assert_eq!(task.controller.limits[1].max, [0.25; 3]);
}

#[test]
fn per_block_weights_must_cover_the_layout() {
    let source = format!("{BASE}controller {{ r {{ position = 9, orientation = 4 }} }}\n");
    let weights = task(&source, "").controller.r;
    assert_eq!(
        weights,
        Some(ControlWeight::PerBlock(vec![
            ("position".into(), 9.0),
            ("orientation".into(), 4.0)
        ]))
    );
    assert_eq!(
        codes(&format!("{BASE}controller {{ r {{ position = 9 }} }}\n")),
        ["E0101"]
    );
}

#[test]
fn scenes() {
    let source = format!(
        "{BASE}scene {{ seed = 3, valve {{ radius = 12 cm, initial_angle = 90 deg, axis = [0, 1, 0] }} }}\n"
    );
    let scene = task(&source, "").scene.unwrap();
    assert_eq!(scene.seed, Some(3));
    let SceneKind::Valve(valve) = scene.kind else {
        panic!("a valve")
    };
    assert_eq!(valve.radius, Some(0.12));
    assert_eq!(valve.initial_angle, Some(std::f64::consts::FRAC_PI_2));
    assert_eq!(
        codes(&format!("{BASE}scene {{ valve {{}}, pick_place {{}} }}\n")),
        ["E0110"]
    );
}

#[test]
fn one_mistake_gives_one_diagnostic() {
    // A wrong `dt` does not also make every duration an error.
    let source = BASE.replace("dt = 0.1 s", "dt = 0.1 m")
        + "controller { horizon = 10 s }\nmodel_extra = 1\n";
    assert_eq!(codes(&source), ["E0102", "E0010"]);
    // A misspelt section is one unknown key, not also a missing `model`... and a missing one.
    assert_eq!(codes(&BASE.replace("model {", "modle {")), ["E0010"]);
    // A bad block space does not make limits on that block unknown names.
    let bad_space = BASE.replace("quat }", "quaternion }")
        + "controller { limits { orientation = { abs = 1 } } }\n";
    assert_eq!(codes(&bad_space), ["E0109"]);
}

/// The checker's names for EM's acceleration are the schema's options, and each means the
/// runtime scheme of the same name; an unknown one is one error.
#[test]
fn every_acceleration_option_names_the_runtime_scheme() {
    for name in taskc_lang::schema::ACCELERATION_OPTIONS {
        let source = BASE.replace(
            "model { k = 3 }",
            &format!("model {{ k = 3\n em {{ acceleration = {name} }} }}"),
        );
        let acceleration: Acceleration = task(&source, "")
            .model
            .acceleration
            .expect("an acceleration");
        assert_eq!(acceleration.name(), *name);
    }
    let unknown = BASE.replace(
        "model { k = 3 }",
        "model { k = 3\n em { acceleration = anderson } }",
    );
    assert_eq!(codes(&unknown).len(), 1);
}

/// The checker's names for the semi-tied basis update are the schema's options, and each
/// means the runtime update that prints under the same name.
#[test]
fn every_basis_update_option_names_the_runtime_update() {
    for name in taskc_lang::schema::UPDATE_OPTIONS {
        let source = BASE.replace(
            "model { k = 3 }",
            &format!("model {{ k = 3\n semi_tied {{ update = {name} }} }}"),
        );
        let update: BasisUpdate = task(&source, "").model.update.expect("an update");
        assert_eq!(update.name(), *name);
    }
    let unknown = BASE.replace(
        "model { k = 3 }",
        "model { k = 3\n semi_tied { update = lbfgs } }",
    );
    assert_eq!(codes(&unknown).len(), 1);
}
