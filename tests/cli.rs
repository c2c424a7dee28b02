//! The `taskc` binary end to end: exit codes, output formats, and that a broken task file
//! gives a located message rather than a crash.

mod common;

use common::{taskc, text};

use std::path::Path;
use std::process::Output;

/// Runs `taskc check` on `source` written to a file named `name` in a fresh directory.
fn check_text(name: &str, source: &str) -> Output {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, source).unwrap();
    taskc(&["check", path.to_str().unwrap()])
}

fn assert_located_failure(what: &str, output: &Output, code: &str, name: &str) {
    let stderr = text(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{what}: {stderr}");
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    assert!(stderr.contains(code), "{what}: expected {code}:\n{stderr}");
    // miette draws the location as `file:line:column`.
    assert!(
        stderr.contains(&format!("{name}:")),
        "{what}: no location:\n{stderr}"
    );
}

#[test]
fn bundled_tasks_check_clean() {
    let output = taskc(&[
        "check",
        "tasks/valve.task",
        "tasks/valve.toml",
        "tasks/pick_place.task",
        "tasks/pick_place.toml",
        "tasks/robots/baxter.task",
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains("ok tasks/valve.task: task valve, D = 14, 2 frames, K = 7"),
        "{stdout}"
    );
    assert!(
        stdout.contains("ok tasks/robots/baxter.task (library)"),
        "{stdout}"
    );
}

#[test]
fn breaking_a_bundled_file_gives_a_located_error() {
    let valve = std::fs::read_to_string("tasks/valve.task").unwrap();
    let valve_toml = std::fs::read_to_string("tasks/valve.toml").unwrap();
    let cases = [
        (
            "unknown key",
            valve.replace("alpha = 1", "alpah = 1"),
            "E0010",
        ),
        (
            "wrong unit",
            valve.replace("dt = 0.1 s", "dt = 0.1 m"),
            "E0102",
        ),
        (
            "truncated",
            valve[..valve.find("model {").unwrap() + 12].to_string(),
            "E0007",
        ),
        (
            "duplicated name",
            valve.replace("frame valve_goal", "frame valve_start"),
            "E0011",
        ),
    ];
    for (what, source, code) in cases {
        let output = check_text("valve.task", &source);
        assert_located_failure(what, &output, code, "valve.task");
    }
    let toml_cases = [
        (
            "unknown key",
            valve_toml.replace("alpha = 1", "alpah = 1"),
            "E0010",
        ),
        (
            "wrong unit",
            valve_toml.replace("\"0.1 s\"", "\"0.1 m\""),
            "E0102",
        ),
        (
            "truncated",
            valve_toml[..valve_toml.find("[model]").unwrap() + 9].to_string(),
            "E0009",
        ),
        (
            "duplicated name",
            valve_toml.replace("[frame.valve_goal]", "[frame.valve_start]"),
            "E0009",
        ),
    ];
    for (what, source, code) in toml_cases {
        let output = check_text("valve.toml", &source);
        assert_located_failure(what, &output, code, "valve.toml");
    }
}

#[test]
fn json_diagnostics_are_one_object_per_line() {
    let output = taskc(&[
        "check",
        "--format",
        "json",
        "tests/fixtures/diagnostics/E0111_empty_range.task",
    ]);
    assert_eq!(output.status.code(), Some(1));
    let stdout = text(&output.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{stdout}");
    let value: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(value["code"], "E0111");
    assert_eq!(
        value["file"],
        "tests/fixtures/diagnostics/E0111_empty_range.task"
    );
    assert_eq!(value["line"], 8);
    assert_eq!(value["column"], 31);
    assert!(value["message"].as_str().unwrap().contains("leave no room"));
}

#[test]
fn a_missing_file_is_an_error_and_a_bad_flag_a_usage_error() {
    let output = taskc(&["check", "no/such.task"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("cannot read no/such.task: there is no such file"));
    let output = taskc(&["check", "--format", "xml", "tasks/valve.task"]);
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn fmt_checks_converts_and_writes() {
    for file in [
        "tasks/valve.task",
        "tasks/valve.toml",
        "tasks/pick_place.task",
        "tasks/pick_place.toml",
    ] {
        let output = taskc(&["fmt", "--check", file]);
        assert_eq!(
            output.status.code(),
            Some(0),
            "{file}: {}",
            text(&output.stderr)
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let messy = dir.path().join("messy.task");
    std::fs::write(&messy, "task t\ndt=0.1 s\nmodel{k=3}\n").unwrap();
    let output = taskc(&["fmt", "--check", messy.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("is not formatted"));

    let output = taskc(&["fmt", messy.to_str().unwrap()]);
    assert_eq!(
        text(&output.stdout),
        "task t\ndt = 0.1 s\n\nmodel {\n  k = 3\n}\n"
    );

    let converted = dir.path().join("valve.toml");
    let output = taskc(&[
        "fmt",
        "tasks/valve.task",
        "--to",
        "toml",
        "-o",
        converted.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let toml = std::fs::read_to_string(&converted).unwrap();
    let from_toml = taskc_lang::parse(&toml, taskc_lang::Syntax::Toml);
    let from_task = taskc_lang::parse(
        &std::fs::read_to_string("tasks/valve.task").unwrap(),
        taskc_lang::Syntax::Dsl,
    );
    assert!(from_toml.diagnostics.is_empty());
    assert_eq!(from_toml.ast, from_task.ast);

    let output = taskc(&["fmt", "--in-place", messy.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0));
    assert_eq!(
        taskc(&["fmt", "--check", messy.to_str().unwrap()])
            .status
            .code(),
        Some(0)
    );

    let broken = dir.path().join("broken.task");
    std::fs::write(&broken, "task t\ndt = = 1\n").unwrap();
    let output = taskc(&["fmt", "--in-place", broken.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    assert_eq!(
        std::fs::read_to_string(&broken).unwrap(),
        "task t\ndt = = 1\n",
        "a broken file is left alone"
    );
}

#[test]
fn the_committed_schema_is_what_taskc_schema_prints() {
    let output = taskc(&["schema"]);
    assert_eq!(output.status.code(), Some(0));
    let committed = std::fs::read_to_string("docs/task.schema.json").unwrap();
    assert_eq!(
        text(&output.stdout),
        committed,
        "run `taskc schema -o docs/task.schema.json`"
    );
    let schema: serde_json::Value = serde_json::from_str(&committed).unwrap();
    assert_eq!(
        schema["properties"]["model"]["properties"]["init"]["enum"],
        serde_json::json!(["kmeans", "kbins"])
    );
    for file in [
        "tasks/valve.toml",
        "tasks/valve_sim.toml",
        "tasks/valve_joints.toml",
        "tasks/tp_affine.toml",
        "tasks/tp_gmr.toml",
        "tasks/dance.toml",
        "tasks/pick_place.toml",
    ] {
        let first = std::fs::read_to_string(file).unwrap();
        assert!(
            first.starts_with("#:schema ../docs/task.schema.json\n"),
            "{file} does not point at the schema"
        );
        assert!(Path::new("tasks").join("../docs/task.schema.json").exists());
    }
}

#[test]
fn the_readme_key_table_is_the_schema() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let start =
        readme.find("<!-- keys:start -->\n").expect("start marker") + "<!-- keys:start -->\n".len();
    let end = readme.find("<!-- keys:end -->").expect("end marker");
    let expected = taskc_lang::schema::reference_markdown();
    assert_eq!(
        &readme[start..end],
        expected,
        "the README's key table is out of date: paste the output of `cargo run -p taskc-lang --example reference`"
    );
}

#[test]
fn the_readme_starts_with_the_two_commands() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let head: Vec<&str> = readme.lines().take(6).collect();
    assert!(
        head.iter()
            .any(|line| line.starts_with("cargo run --release -- ")),
        "{head:?}"
    );
    assert!(
        head.iter()
            .any(|line| line.starts_with("cargo test --workspace")),
        "{head:?}"
    );
    let ci = std::fs::read_to_string(".ci/run").unwrap();
    assert!(
        ci.contains("cargo test --workspace"),
        ".ci/run must run the README's test command"
    );
}

#[test]
fn the_readme_tour_is_the_bundled_valve_task() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let start = readme.find("```task\n").expect("a task snippet") + "```task\n".len();
    let end = start + readme[start..].find("```").unwrap();
    let snippet = taskc_lang::parse(&readme[start..end], taskc_lang::Syntax::Dsl);
    assert!(snippet.diagnostics.is_empty(), "{:?}", snippet.diagnostics);
    let valve = taskc_lang::parse(
        &std::fs::read_to_string("tasks/valve.task").unwrap(),
        taskc_lang::Syntax::Dsl,
    );
    assert_eq!(
        snippet.ast, valve.ast,
        "the README's tour differs from tasks/valve.task"
    );
}
