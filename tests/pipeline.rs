//! The pipeline end to end through the `taskc` binary, on the paper's valve demonstrations:
//! `compile` (snapshotted), `train`, `run` and `eval`, and the files they write.

mod common;

use common::{succeed, taskc, text};

use std::path::Path;

fn snapshot(name: &str, value: &str) {
    insta::with_settings!({
        omit_expression => true,
        prepend_module_to_snapshot => false,
        snapshot_path => "snapshots/pipeline",
    }, {
        insta::assert_snapshot!(name, value);
    });
}

/// Every bundled task, by the stem of its `.task` and `.toml` files.
const BUNDLED: [&str; 7] = [
    "valve",
    "valve_sim",
    "valve_joints",
    "pick_place",
    "tp_affine",
    "tp_gmr",
    "dance",
];

/// What `taskc compile` says of every bundled task, in both forms: the plan, or the
/// diagnostics of a task whose data are not bundled yet.
#[test]
fn compile_snapshots_of_every_bundled_task() {
    for task in BUNDLED {
        for (format, suffix) in [("text", "txt"), ("json", "json")] {
            let path = format!("tasks/{task}.task");
            let output = taskc(&["compile", &path, "--format", format]);
            let shown = match output.status.code() {
                Some(0) => text(&output.stdout),
                _ => format!("exit {:?}\n{}", output.status.code(), text(&output.stderr)),
            };
            snapshot(&format!("compile_{task}_{suffix}"), &shown);
        }
    }
}

#[test]
fn task_and_toml_twins_lower_to_identical_plans() {
    for task in BUNDLED {
        let dsl = taskc(&["compile", &format!("tasks/{task}.task"), "--format", "json"]);
        let toml = taskc(&["compile", &format!("tasks/{task}.toml"), "--format", "json"]);
        assert_eq!(dsl.status.code(), toml.status.code(), "{task}");
        if dsl.status.code() == Some(0) {
            assert_eq!(text(&dsl.stdout), text(&toml.stdout), "{task}");
        }
    }
}

#[test]
fn compile_writes_the_plan_to_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("valve.plan.json");
    succeed(&[
        "compile",
        "tasks/valve.task",
        "--format",
        "json",
        "-o",
        plan.to_str().unwrap(),
    ]);
    let value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(value["plan"]["version"], 1);
    assert_eq!(value["plan"]["model"]["k"], 7);
    assert_eq!(
        value["program"]["controller"]["control_weight"]
            .as_array()
            .unwrap()
            .len(),
        7
    );
}

/// Table I on the real valve data: three tying factors, the paper's parameter counts,
/// finite errors, and semi-tying no worse on the test demonstrations.
#[test]
fn eval_reproduces_table_one_on_the_valve_data() {
    let json = succeed(&[
        "eval",
        "tasks/valve.task",
        "--alphas",
        "0,0.5,1",
        "--format",
        "json",
    ]);
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(value["task"], "valve");
    let rows = value["rows"].as_array().unwrap();
    let field = |row: &serde_json::Value, key: &str| row[key].as_f64().unwrap_or(f64::NAN);
    let counts: Vec<f64> = rows.iter().map(|row| field(row, "cov_params")).collect();
    assert_eq!(counts, [1470.0, 1470.0, 588.0]);
    for row in rows {
        for key in [
            "alpha",
            "train_mse",
            "test_mse",
            "train_seconds",
            "iterations",
        ] {
            assert!(field(row, key).is_finite(), "{key} in {row}");
        }
    }
    let (full, tied) = (field(&rows[0], "test_mse"), field(&rows[2], "test_mse"));
    assert!(tied <= full && tied < 0.0100, "{json}");
    let table = succeed(&["eval", "tasks/valve.task", "--alphas", "1"]);
    assert!(
        table.contains("paper: train MSE") && table.contains("0.0119"),
        "{table}"
    );
}

#[test]
fn eval_reports_a_failing_alpha_in_its_row_and_measures_the_others() {
    // No regulariser and 60 components of about three datapoints each: every tying factor
    // fails, each for its own reason, and each is still tried after the one before failed.
    let dir = tempfile::tempdir().unwrap();
    let root = std::env::current_dir().unwrap();
    let task = std::fs::read_to_string("tasks/valve.task")
        .unwrap()
        .replace(
            "\"../data/baxter_valve/demo_*.csv\"",
            &format!(
                "\"{}\"",
                root.join("data/baxter_valve/demo_*.csv").display()
            ),
        )
        .replace("cov_reg = 1e-4", "cov_reg = 0")
        .replace("k = 7 #", "k = 60 #");
    let path = dir.path().join("starved.task");
    std::fs::write(&path, task).unwrap();
    let path = path.to_str().unwrap();
    let output = taskc(&["eval", path]);
    assert_eq!(output.status.code(), Some(1));
    let table = text(&output.stdout);
    let failed: Vec<&str> = table.lines().filter(|l| l.contains("failed:")).collect();
    assert_eq!(failed.len(), 3, "{table}");
    assert!(
        failed[0].starts_with("0 ") && failed[0].contains("cov_reg"),
        "{table}"
    );
    assert!(
        text(&output.stderr).contains("evaluation failed for alpha 0, 0.5, 1"),
        "{}",
        text(&output.stderr)
    );
    let output = taskc(&["eval", path, "--alphas", "0", "--format", "json"]);
    assert_eq!(output.status.code(), Some(1));
    let value: serde_json::Value = serde_json::from_str(&text(&output.stdout)).unwrap();
    let row = &value["rows"][0];
    assert_eq!(row["alpha"], 0.0);
    assert!(
        row["error"]
            .as_str()
            .unwrap()
            .contains("not positive definite")
    );
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let header = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_string)
        .collect();
    let rows = reader
        .records()
        .map(|record| {
            record
                .unwrap()
                .iter()
                .map(|value| value.parse().unwrap())
                .collect()
        })
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|column| column == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn position(header: &[String], row: &[f64]) -> Vec<f64> {
    ["x", "y", "z"]
        .iter()
        .map(|name| row[column(header, name)])
        .collect()
}

/// Train, write the model, and reproduce every demonstration through `run`: finite
/// trajectories that start at the demonstration's first state and end near its last pose.
#[test]
fn train_then_run_reproduces_every_demonstration() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("valve.model.json");
    let report = succeed(&["train", "tasks/valve.task", "-o", model.to_str().unwrap()]);
    assert!(report.contains("588 covariance"), "{report}");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    assert_eq!(file["format"], "taskc-model");
    assert_eq!(file["training"]["cov_params"], 588);
    for number in 1..=8 {
        let out = dir.path().join(format!("run_{number}.csv"));
        let args = [
            "run",
            "tasks/valve.task",
            "--model",
            model.to_str().unwrap(),
            "--demo",
            &number.to_string(),
            "-o",
            out.to_str().unwrap(),
        ];
        succeed(&args);
        let (header, rows) = read_csv(&out);
        let (demo_header, demo) =
            read_csv(Path::new(&format!("data/baxter_valve/demo_{number}.csv")));
        assert_eq!(rows.len(), demo.len());
        assert!(rows.iter().flatten().all(|value| value.is_finite()));
        for name in ["x", "y", "z", "qw", "qx", "qy", "qz", "dx", "dqz"] {
            let (ours, theirs) = (
                rows[0][column(&header, name)],
                demo[0][column(&demo_header, name)],
            );
            assert!(
                (ours - theirs).abs() < 1e-9,
                "demo {number} starts with {name} = {ours}, not {theirs}"
            );
        }
        // The valve data's final (home) poses vary by 25 cm in ways neither frame encodes:
        // "near" is within half the distance the demonstration travels from start to end.
        let (last, demo_last) = (rows.last().unwrap(), demo.last().unwrap());
        let error = distance(&position(&header, last), &position(&demo_header, demo_last));
        let travel = distance(
            &position(&demo_header, &demo[0]),
            &position(&demo_header, demo_last),
        );
        assert!(
            error < 0.5 * travel,
            "demo {number}: ends {error:.3} m from its last pose, travels {travel:.3} m"
        );
    }
}

#[test]
fn takeover_keeps_the_operators_steps_and_gains_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("valve.model.json");
    succeed(&["train", "tasks/valve.task", "-o", model.to_str().unwrap()]);
    let out = dir.path().join("takeover.csv");
    let gains = dir.path().join("gains.json");
    let m = model.to_str().unwrap();
    succeed(&[
        "run",
        "tasks/valve.task",
        "--model",
        m,
        "--demo",
        "6",
        "--takeover",
        "50",
        "-o",
        out.to_str().unwrap(),
        "--gains",
        gains.to_str().unwrap(),
    ]);
    let (header, rows) = read_csv(&out);
    let (demo_header, demo) = read_csv(Path::new("data/baxter_valve/demo_6.csv"));
    for t in 0..50 {
        for name in ["x", "qw", "dz"] {
            assert!(
                (rows[t][column(&header, name)] - demo[t][column(&demo_header, name)]).abs() < 1e-9,
                "step {t}, {name}"
            );
        }
    }
    let gains: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&gains).unwrap()).unwrap();
    assert_eq!(gains["format"], "taskc-gains");
    // One control per step from the last observed state to the one before the end.
    assert_eq!(gains["steps"].as_array().unwrap().len(), 200 - 50);
    // The same inputs give the same bits.
    let again = dir.path().join("again.csv");
    succeed(&[
        "run",
        "tasks/valve.task",
        "--model",
        m,
        "--demo",
        "6",
        "--takeover",
        "50",
        "-o",
        again.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&again).unwrap());
}

/// A write that fails leaves nothing behind: not a partial model, not a temporary file.
#[test]
fn a_failed_model_write_leaves_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let occupied = dir.path().join("model.json");
    std::fs::create_dir(&occupied).unwrap();
    let output = taskc(&[
        "train",
        "tasks/valve.task",
        "-o",
        occupied.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("cannot write"),
        "{}",
        text(&output.stderr)
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|entry| entry.unwrap().file_name())
        .collect();
    assert_eq!(names, ["model.json"], "a temporary file was left behind");
    assert!(occupied.is_dir());
}

#[test]
fn run_refuses_what_it_cannot_do_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("none.json");
    let output = taskc(&[
        "run",
        "tasks/valve.task",
        "--model",
        missing.to_str().unwrap(),
        "--demo",
        "1",
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("taskc train"),
        "{}",
        text(&output.stderr)
    );
    let model = dir.path().join("valve.model.json");
    succeed(&["train", "tasks/valve.task", "-o", model.to_str().unwrap()]);
    let m = model.to_str().unwrap();
    for (args, expected) in [
        (vec!["--demo", "9"], "demonstrations 1 to 8"),
        (vec!["--demo", "1", "--takeover", "200"], "--takeover 200"),
        (
            vec!["--demo", "1", "--solver", "batch", "--gains", "g.json"],
            "Riccati",
        ),
        (
            vec!["--demo", "1", "--horizon", "18446744073709551615"],
            "horizon",
        ),
        (vec!["--demo", "1", "--horizon", "1"], "at least two"),
        (
            vec!["--demo", "1", "--horizon", "1900", "--solver", "batch"],
            "dense",
        ),
    ] {
        let mut all = vec!["run", "tasks/valve.task", "--model", m];
        all.extend(args);
        let output = taskc(&all);
        assert_eq!(output.status.code(), Some(1), "{all:?}");
        let stderr = text(&output.stderr);
        assert!(
            stderr.contains(expected) && !stderr.contains("panicked"),
            "{all:?}: {stderr}"
        );
    }
    let qp = taskc(&[
        "run",
        "tasks/valve.task",
        "--model",
        m,
        "--demo",
        "1",
        "--solver",
        "qp",
    ]);
    if cfg!(feature = "qp") {
        assert_eq!(qp.status.code(), Some(0), "{}", text(&qp.stderr));
    } else {
        assert_eq!(qp.status.code(), Some(1));
        assert!(
            text(&qp.stderr).contains("--features qp"),
            "{}",
            text(&qp.stderr)
        );
    }
}

/// A new situation from files: the frames of demonstration 7, with and without a start state.
#[test]
fn run_in_a_situation_given_by_files() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("valve.model.json");
    succeed(&["train", "tasks/valve.task", "-o", model.to_str().unwrap()]);
    let (header, demo) = read_csv(Path::new("data/baxter_valve/demo_7.csv"));
    let pick = |prefix: &str, row: &[f64]| -> (Vec<String>, Vec<String>) {
        header
            .iter()
            .enumerate()
            .filter(|(_, name)| name.starts_with(prefix))
            .map(|(i, name)| (name.clone(), row[i].to_string()))
            .unzip()
    };
    let write = |name: &str, columns: (Vec<String>, Vec<String>)| {
        let path = dir.path().join(name);
        std::fs::write(
            &path,
            format!("{}\n{}\n", columns.0.join(","), columns.1.join(",")),
        )
        .unwrap();
        path
    };
    let frames = write("frames.csv", pick("valve_", &demo[0]));
    let state: Vec<&str> = vec!["x", "y", "z", "qw", "qx", "qy", "qz"];
    let (names, values): (Vec<String>, Vec<String>) = state
        .iter()
        .map(|name| (name.to_string(), demo[0][column(&header, name)].to_string()))
        .unzip();
    let start = write("start.csv", (names, values));
    let m = model.to_str().unwrap();
    for extra in [vec![], vec!["--start", start.to_str().unwrap()]] {
        let out = dir.path().join("new.csv");
        let mut args = vec![
            "run",
            "tasks/valve.task",
            "--model",
            m,
            "--frames",
            frames.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend(extra.iter().copied());
        succeed(&args);
        let (out_header, rows) = read_csv(&out);
        assert_eq!(rows.len(), 200, "the task's horizon");
        assert!(rows.iter().flatten().all(|value| value.is_finite()));
        if !extra.is_empty() {
            assert_eq!(position(&out_header, &rows[0]), position(&header, &demo[0]));
            // The start file has no rates: a single row starts at rest.
            assert_eq!(rows[0][column(&out_header, "dx")], 0.0);
        }
        let error = distance(
            &position(&out_header, rows.last().unwrap()),
            &position(&header, demo.last().unwrap()),
        );
        assert!(
            error < 0.3,
            "ends {error:.3} m from demonstration 7's last pose"
        );
    }
}
