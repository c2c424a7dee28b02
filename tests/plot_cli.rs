//! `taskc plot`, `taskc report` and `taskc run --states` from the command line, and the
//! valve figure committed under docs/ (regenerated here, so that it cannot drift).

mod common;

use std::path::Path;

use common::{taskc, text};

/// Trains `task` into `dir` and returns the model's path.
fn train(task: &str, dir: &Path) -> String {
    let model = dir.join("model.json");
    let output = taskc(&["train", task, "-o", model.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    model.to_str().unwrap().to_string()
}

#[test]
fn plot_writes_every_figure_that_applies_and_lists_them() {
    let dir = tempfile::tempdir().unwrap();
    let model = train("tasks/valve.task", dir.path());
    let figures = dir.path().join("figures");
    let output = taskc(&[
        "plot",
        "tasks/valve.task",
        "--model",
        &model,
        "-o",
        figures.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let listed: Vec<String> = text(&output.stdout).lines().map(String::from).collect();
    let names = [
        "frames",
        "model",
        "reproduction",
        "states",
        "durations",
        "correlation",
    ];
    assert_eq!(listed.len(), names.len(), "{listed:?}");
    for (line, name) in listed.iter().zip(names) {
        assert!(line.ends_with(&format!("{name}.svg")), "{line}");
        let svg = std::fs::read_to_string(line).unwrap();
        roxmltree::Document::parse(&svg).unwrap();
    }
}

/// A situation from a frames file, and two models' correlations side by side.
#[test]
fn plot_from_a_frames_file_and_of_two_models() {
    let dir = tempfile::tempdir().unwrap();
    let tied = train("tasks/valve.task", dir.path());
    let full = dir.path().join("full.json");
    let output = taskc(&[
        "train",
        "tasks/valve.task",
        "--alpha",
        "0",
        "-o",
        full.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let out = dir.path().to_str().unwrap();
    let output = taskc(&[
        "plot",
        "tasks/valve.task",
        "--model",
        &tied,
        "--frames",
        "data/baxter_valve/demo_1.csv",
        "--what",
        "model,states",
        "-o",
        out,
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let svg = std::fs::read_to_string(dir.path().join("model.svg")).unwrap();
    assert!(svg.contains("the frames of data/baxter_valve/demo_1.csv"));
    let output = taskc(&[
        "plot",
        "tasks/valve.task",
        "--model",
        full.to_str().unwrap(),
        "--model",
        &tied,
        "--what",
        "correlation",
        "-o",
        out,
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let svg = std::fs::read_to_string(dir.path().join("correlation.svg")).unwrap();
    for label in [
        "alpha = 0, frame `valve_start`",
        "alpha = 1, frame `valve_goal`",
    ] {
        assert!(svg.contains(label), "{label}");
    }
}

#[test]
fn plot_requests_that_cannot_apply_exit_1_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let model = train("tasks/tp_gmr.task", dir.path());
    let out = dir.path().to_str().unwrap();
    let output = taskc(&[
        "plot",
        "tasks/tp_gmr.task",
        "--model",
        &model,
        "--what",
        "durations",
        "-o",
        out,
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("temporal = none"),
        "{}",
        text(&output.stderr)
    );
    let output = taskc(&[
        "plot",
        "tasks/tp_gmr.task",
        "--model",
        &model,
        "--what",
        "ellipses",
        "-o",
        out,
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("no figure `ellipses`"),
        "{}",
        text(&output.stderr)
    );
    let output = taskc(&[
        "plot",
        "tasks/tp_gmr.task",
        "--model",
        &model,
        "--dims",
        "x",
        "-o",
        out,
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("two coordinates"),
        "{}",
        text(&output.stderr)
    );
    let output = taskc(&[
        "plot",
        "tasks/tp_gmr.task",
        "--what",
        "sweep",
        "--sweep",
        "tasks/tp_gmr.task",
        "-o",
        out,
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("not JSON"),
        "{}",
        text(&output.stderr)
    );
    let missing = dir.path().join("missing.json");
    let output = taskc(&[
        "plot",
        "tasks/tp_gmr.task",
        "--model",
        missing.to_str().unwrap(),
        "-o",
        out,
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("cannot read the model"),
        "{}",
        text(&output.stderr)
    );
}

/// The report is one page with every figure inline, the eval table, and nothing it would
/// have to fetch or run.
#[test]
fn the_report_is_self_contained() {
    let dir = tempfile::tempdir().unwrap();
    let model = train("tasks/valve.task", dir.path());
    let eval = dir.path().join("eval.json");
    let output = taskc(&["eval", "tasks/valve.task", "--format", "json"]);
    assert_eq!(output.status.code(), Some(0));
    std::fs::write(&eval, &output.stdout).unwrap();
    let page = dir.path().join("report.html");
    let output = taskc(&[
        "report",
        "tasks/valve.task",
        "--model",
        &model,
        "--eval",
        eval.to_str().unwrap(),
        "-o",
        page.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let html = std::fs::read_to_string(&page).unwrap();
    assert_eq!(html.matches("<svg").count(), 7, "six figures and the table");
    assert!(html.contains("<h2>Table I</h2>"));
    assert!(html.contains("paper: train MSE"));
    for forbidden in ["<script", "src=", "href=", "<?xml", "@import", "url("] {
        assert!(!html.contains(forbidden), "{forbidden}");
    }
}

/// `--states`: a row per step whose forward variable sums to one, whose largest entry is
/// the planned state, which is the trajectory's `state` column; from the start and after
/// a takeover.
#[test]
fn run_writes_the_forward_variable_per_step() {
    let dir = tempfile::tempdir().unwrap();
    for (task, extra) in [
        ("tasks/valve.task", vec![]),
        ("tasks/valve.task", vec!["--takeover", "60"]),
        ("tasks/tp_gmr.task", vec![]),
    ] {
        let model = train(task, dir.path());
        let trajectory = dir.path().join("trajectory.csv");
        let states = dir.path().join("states.csv");
        let mut args = vec![
            "run",
            task,
            "--model",
            &model,
            "--demo",
            "2",
            "-o",
            trajectory.to_str().unwrap(),
            "--states",
            states.to_str().unwrap(),
        ];
        args.extend(extra.iter().copied());
        let output = taskc(&args);
        assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
        let mut plan = csv::Reader::from_path(&states).unwrap();
        let header = plan.headers().unwrap().clone();
        assert_eq!(&header[0], "t");
        assert_eq!(&header[1], "state");
        assert!(
            header
                .iter()
                .skip(2)
                .enumerate()
                .all(|(i, h)| h == format!("h.{}", i + 1))
        );
        let mut motion = csv::Reader::from_path(&trajectory).unwrap();
        let state_column = motion
            .headers()
            .unwrap()
            .iter()
            .position(|h| h == "state")
            .unwrap();
        let planned: Vec<String> = motion
            .records()
            .map(|r| r.unwrap()[state_column].to_string())
            .collect();
        let mut rows = 0;
        for (record, planned) in plan.records().zip(&planned) {
            let record = record.unwrap();
            let h: Vec<f64> = record.iter().skip(2).map(|v| v.parse().unwrap()).collect();
            let total: f64 = h.iter().sum();
            assert!((total - 1.0).abs() < 1e-9, "{task}: {total}");
            let argmax = h
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .unwrap()
                .0;
            assert_eq!(
                record[1].parse::<usize>().unwrap(),
                argmax + 1,
                "{task} at {}",
                &record[0]
            );
            assert_eq!(&record[1], planned);
            rows += 1;
        }
        assert_eq!(rows, planned.len());
    }
}

/// docs/figures/valve_model.svg is what the README's command writes.
#[test]
fn the_documented_valve_figure_is_what_the_command_draws() {
    let dir = tempfile::tempdir().unwrap();
    let model = train("tasks/valve.task", dir.path());
    let output = taskc(&[
        "plot",
        "tasks/valve.task",
        "--model",
        &model,
        "--what",
        "model",
        "-o",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let drawn = std::fs::read_to_string(dir.path().join("model.svg")).unwrap();
    let committed = Path::new("docs/figures/valve_model.svg");
    if std::env::var_os("TASKC_UPDATE_DOCS").is_some() {
        std::fs::write(committed, &drawn).unwrap();
    }
    let committed = std::fs::read_to_string(committed).unwrap_or_default();
    assert!(
        same_drawing(&committed, &drawn),
        "docs/figures/valve_model.svg is not what `taskc plot tasks/valve.task --what model` draws; \
         regenerate it with `TASKC_UPDATE_DOCS=1 cargo test --test plot_cli`"
    );
}

/// Two SVG texts that differ at most by one in each whole number (a pixel coordinate a
/// last-bit difference of another CPU's arithmetic may round the other way), and nowhere
/// else.
fn same_drawing(a: &str, b: &str) -> bool {
    let (a, b) = (tokens(a), tokens(b));
    a.len() == b.len()
        && a.iter().zip(&b).all(|pair| match pair {
            (Token::Number(x), Token::Number(y)) => x.abs_diff(*y) <= 1,
            (x, y) => x == y,
        })
}

#[derive(PartialEq)]
enum Token<'a> {
    Number(i64),
    Text(&'a str),
}

fn tokens(text: &str) -> Vec<Token<'_>> {
    let mut out = Vec::new();
    let mut start = 0;
    let bytes = text.as_bytes();
    while start < bytes.len() {
        let digit = bytes[start].is_ascii_digit();
        let end = (start..bytes.len())
            .find(|&i| bytes[i].is_ascii_digit() != digit)
            .unwrap_or(bytes.len());
        let piece = &text[start..end];
        out.push(match digit {
            true => piece.parse().map_or(Token::Text(piece), Token::Number),
            false => Token::Text(piece),
        });
        start = end;
    }
    out
}

#[test]
fn drawings_that_differ_by_a_pixel_are_the_same() {
    assert!(same_drawing(
        "points=\"10,20 30,41\"",
        "points=\"11,20 30,40\""
    ));
    assert!(!same_drawing("points=\"10,20\"", "points=\"12,20\""));
    assert!(!same_drawing("<text>a</text>", "<text>b</text>"));
    assert!(!same_drawing("1,2", "1,2 3"));
}
