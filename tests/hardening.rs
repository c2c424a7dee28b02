//! The inputs of the hardening issue (#13), each a regression test: crashes, hangs,
//! unbounded output, inputs that are not files, outputs that are not regular files, caps
//! that did not hold, and command-line cases. Each must end with exit 1 and a located,
//! coded error (or work), quickly: the wall-clock bound here is generous, a guard against a
//! hang rather than a benchmark.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::text;

/// Far above the second each of these takes with a release build: a hang guard.
const HANG_GUARD: Duration = Duration::from_secs(30);

fn taskc_in(dir: &Path, args: &[&str]) -> Output {
    let started = Instant::now();
    let output = Command::new(env!("CARGO_BIN_EXE_taskc"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .output()
        .expect("taskc runs");
    assert!(
        started.elapsed() < HANG_GUARD,
        "taskc {args:?} took {:?}",
        started.elapsed()
    );
    output
}

fn exits(output: &Output, code: i32, what: &str) {
    assert_eq!(
        output.status.code(),
        Some(code),
        "{what}: stdout {}\nstderr {}",
        text(&output.stdout),
        text(&output.stderr)
    );
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A valve task in `dir` whose demonstrations are the bundled ones, with `edit` applied to
/// the bundled text.
fn valve_task(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let source = std::fs::read_to_string(repo().join("tasks/valve.task")).unwrap();
    let data = repo().join("data/baxter_valve/demo_*.csv");
    let source = source.replace(
        "\"../data/baxter_valve/demo_*.csv\"",
        &format!("\"{}\"", data.display()),
    );
    let path = dir.join("valve.task");
    std::fs::write(&path, edit(source)).unwrap();
    path
}

#[test]
fn a_long_chain_of_constants_checks_without_overflowing_the_stack() {
    let dir = tempfile::tempdir().unwrap();
    for count in [22_000, 50_000] {
        let mut source = String::new();
        for i in 1..count {
            source.push_str(&format!("let a{i} = a{}\n", i + 1));
        }
        source.push_str(&format!("let a{count} = 1 m\n"));
        std::fs::write(dir.path().join("chain.task"), &source).unwrap();
        let output = taskc_in(dir.path(), &["check", "chain.task"]);
        exits(&output, 0, "a library of chained constants");
        assert!(text(&output.stdout).contains("(library)"));
    }
}

#[test]
fn a_long_line_renders_a_window_instead_of_panicking() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("spaces.task"),
        format!("{}$\n", " ".repeat(65_536)),
    )
    .unwrap();
    let output = taskc_in(dir.path(), &["check", "spaces.task"]);
    exits(&output, 1, "a `$` after 65,536 spaces");
    let stderr = text(&output.stderr);
    assert!(stderr.contains("E0001"), "{stderr}");
    assert!(stderr.contains("spaces.task:1:65537"), "{stderr}");
    assert!(stderr.len() < 4_000, "{} bytes", stderr.len());
}

#[test]
fn many_errors_print_fifty_diagnostics_and_a_count() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("lines.task"), "$\n".repeat(100_000)).unwrap();
    std::fs::write(dir.path().join("one.task"), "$".repeat(20_000) + "\n").unwrap();
    for (file, total) in [("lines.task", 100_000), ("one.task", 20_000)] {
        let output = taskc_in(dir.path(), &["check", file]);
        exits(&output, 1, file);
        let stderr = text(&output.stderr);
        assert_eq!(stderr.matches("E0001").count(), 50, "{file}");
        assert!(
            stderr.contains(&format!("and {} more diagnostics", total - 50)),
            "{file}: {}",
            &stderr[stderr.len().saturating_sub(300)..]
        );
        assert!(stderr.len() < 100_000, "{file}: {} bytes", stderr.len());
        let json = taskc_in(dir.path(), &["check", "--format", "json", file]);
        assert_eq!(text(&json.stdout).lines().count(), 50, "{file}");
    }
}

#[cfg(unix)]
fn make_fifo(path: &Path) {
    let status = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(status.success());
}

#[cfg(unix)]
#[test]
fn devices_and_fifos_as_inputs_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    make_fifo(&dir.path().join("fifo"));
    for (args, says) in [
        (vec!["check", "/dev/zero"], "character device"),
        (vec!["check", "fifo"], "FIFO"),
    ] {
        let output = taskc_in(dir.path(), &args);
        exits(&output, 1, &format!("{args:?}"));
        assert!(
            text(&output.stderr).contains(says),
            "{}",
            text(&output.stderr)
        );
    }
    for target in ["/dev/zero", "fifo"] {
        std::fs::write(
            dir.path().join("uses.task"),
            format!("use \"{target}\" as z\nlet a = 1 m\n"),
        )
        .unwrap();
        let output = taskc_in(dir.path(), &["check", "uses.task"]);
        exits(&output, 1, target);
        let stderr = text(&output.stderr);
        assert!(stderr.contains("E0114"), "{stderr}");
        assert!(stderr.contains("not a regular file"), "{stderr}");
    }
    let (task, model) = trained_valve(dir.path());
    let (task, model) = (task.to_str().unwrap(), model.to_str().unwrap());
    let demo = repo().join("data/baxter_valve/demo_1.csv");
    let demo = demo.to_str().unwrap();
    for (flag, args) in [
        (
            "--model",
            vec!["run", task, "--model", "/dev/zero", "--demo", "1"],
        ),
        (
            "--frames",
            vec!["run", task, "--model", model, "--frames", "/dev/zero"],
        ),
        (
            "--start",
            vec![
                "run",
                task,
                "--model",
                model,
                "--frames",
                demo,
                "--start",
                "/dev/zero",
            ],
        ),
    ] {
        let output = taskc_in(dir.path(), &args);
        exits(&output, 1, flag);
        assert!(
            text(&output.stderr).contains("not a regular file"),
            "{flag}: {}",
            text(&output.stderr)
        );
    }
}

#[test]
fn more_than_sixty_four_frames_is_a_located_error() {
    let dir = tempfile::tempdir().unwrap();
    let mut source = String::from(
        "task t\ndt = 0.1 s\nstate { p = R3 }\ndemos { files = \"*.csv\" }\nmodel { k = 2 }\n",
    );
    for i in 0..20_001 {
        source.push_str(&format!("frame f{i} {{ from = identity }}\n"));
    }
    std::fs::write(dir.path().join("frames.task"), source).unwrap();
    let output = taskc_in(dir.path(), &["check", "frames.task"]);
    exits(&output, 1, "20,001 frames");
    let stderr = text(&output.stderr);
    assert!(stderr.contains("E0118"), "{stderr}");
    assert!(stderr.contains("at most 64"), "{stderr}");
}

#[test]
fn settings_past_their_bounds_are_range_errors() {
    let dir = tempfile::tempdir().unwrap();
    for (edit, code) in [
        (("cov_reg = 1e-4", "cov_reg = 1e300"), "E0104"),
        (("dt = 0.1 s", "dt = 1e300 s"), "E0104"),
    ] {
        let task = valve_task(dir.path(), |source| source.replace(edit.0, edit.1));
        let output = taskc_in(dir.path(), &["check", task.to_str().unwrap()]);
        exits(&output, 1, edit.1);
        assert!(
            text(&output.stderr).contains(code),
            "{}",
            text(&output.stderr)
        );
    }
    let task = valve_task(dir.path(), |source| {
        source.replace(
            "hsmm { d_max = 100 steps, duration_floor = 1 steps }",
            "hsmm { duration_floor = 100000 steps }",
        )
    });
    let output = taskc_in(dir.path(), &["compile", task.to_str().unwrap()]);
    exits(&output, 1, "a duration floor longer than any demonstration");
    assert!(
        text(&output.stderr).contains("E0209"),
        "{}",
        text(&output.stderr)
    );
}

#[test]
fn a_demonstration_longer_than_any_plan_is_refused_at_compile() {
    let dir = tempfile::tempdir().unwrap();
    let mut rows = String::from("p\n");
    for t in 0..100_001 {
        rows.push_str(&format!("{}\n", t as f64 * 1e-3));
    }
    std::fs::write(dir.path().join("demo_1.csv"), rows).unwrap();
    std::fs::write(
        dir.path().join("long.task"),
        "task long\ndt = 0.1 s\nstate { p = R1 }\nframe world { from = identity }\ndemos { files = \"demo_*.csv\" }\nmodel { k = 2 }\n",
    )
    .unwrap();
    let output = taskc_in(dir.path(), &["compile", "long.task"]);
    exits(&output, 1, "100,001 rows");
    assert!(
        text(&output.stderr).contains("E0213"),
        "{}",
        text(&output.stderr)
    );
}

/// The bundled valve task trained once into `dir`.
fn trained_valve(dir: &Path) -> (PathBuf, PathBuf) {
    let task = valve_task(dir, |source| source);
    let model = dir.join("valve.model.json");
    let output = taskc_in(
        dir,
        &[
            "train",
            task.to_str().unwrap(),
            "-o",
            model.to_str().unwrap(),
        ],
    );
    exits(&output, 0, "training the valve");
    (task, model)
}

#[test]
fn outputs_never_overwrite_inputs_or_each_other() {
    let dir = tempfile::tempdir().unwrap();
    let (task, model) = trained_valve(dir.path());
    let task = task.to_str().unwrap();
    let before = std::fs::read(task).unwrap();
    let output = taskc_in(dir.path(), &["train", task, "-o", task]);
    exits(&output, 1, "train -o TASK");
    assert!(text(&output.stderr).contains("which this command reads"));
    assert_eq!(
        std::fs::read(task).unwrap(),
        before,
        "the task file is untouched"
    );
    let model = model.to_str().unwrap();
    let both = [
        "run", task, "--model", model, "--demo", "6", "--gains", "x.json", "-o", "x.json",
    ];
    let output = taskc_in(dir.path(), &both);
    exits(&output, 1, "--gains X -o X");
    assert!(
        text(&output.stderr).contains("both name"),
        "{}",
        text(&output.stderr)
    );
    let output = taskc_in(
        dir.path(),
        &["run", task, "--model", model, "--demo", "6", "-o", model],
    );
    exits(&output, 1, "-o MODEL");
    // `-o -` is standard output, not a file named `-`.
    let output = taskc_in(
        dir.path(),
        &["run", task, "--model", model, "--demo", "6", "-o", "-"],
    );
    exits(&output, 0, "-o -");
    assert!(text(&output.stdout).starts_with("t,"));
    assert!(!dir.path().join("-").exists());
}

#[cfg(unix)]
#[test]
fn devices_fifos_and_links_stay_what_they_are_and_get_the_bytes() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let (task, model) = trained_valve(dir.path());
    let (task, model) = (task.to_str().unwrap(), model.to_str().unwrap());
    let run = |target: &str| {
        taskc_in(
            dir.path(),
            &["run", task, "--model", model, "--demo", "6", "-o", target],
        )
    };
    // A character device: /dev/null, or one made with mknod when running as root.
    let device = dir.path().join("null");
    let made = Command::new("mknod")
        .args([device.to_str().unwrap(), "c", "1", "3"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|status| status.success());
    let device = if made {
        device
    } else {
        PathBuf::from("/dev/null")
    };
    exits(&run(device.to_str().unwrap()), 0, "-o DEVICE");
    assert!(
        std::fs::symlink_metadata(&device)
            .unwrap()
            .file_type()
            .is_char_device()
    );
    if Path::new("/dev/full").exists() {
        let output = run("/dev/full");
        exits(&output, 1, "-o /dev/full");
        assert!(
            text(&output.stderr).contains("No space left"),
            "{}",
            text(&output.stderr)
        );
    }
    // A FIFO with a reader.
    let fifo = dir.path().join("fifo");
    make_fifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    exits(&run(fifo.to_str().unwrap()), 0, "-o FIFO");
    let received = text(&reader.join().unwrap());
    assert!(
        received.starts_with("t,x,y,z"),
        "{}",
        &received[..received.len().min(80)]
    );
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    // A symbolic link: the link stays, its target gets the trajectory.
    let target = dir.path().join("target.csv");
    std::fs::write(&target, "old").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    exits(&run(link.to_str().unwrap()), 0, "-o LINK");
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&target)
            .unwrap()
            .starts_with("t,x,y,z")
    );
    let stray: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|entry| entry.unwrap().file_name().to_string_lossy().to_string())
        .filter(|name| name.contains(".taskc-"))
        .collect();
    assert!(stray.is_empty(), "temporaries left: {stray:?}");
}

#[test]
fn a_frames_file_shorter_than_the_horizon_needs_hold_last() {
    let dir = tempfile::tempdir().unwrap();
    let (task, model) = trained_valve(dir.path());
    // Frame columns that vary per row, in a file of 5 rows.
    let source = std::fs::read_to_string(&task).unwrap().replace(
        "frame valve_start { from = columns }",
        "frame valve_start { from = columns, varying = true }",
    );
    std::fs::write(&task, source).unwrap();
    let demo = std::fs::read_to_string(repo().join("data/baxter_valve/demo_6.csv")).unwrap();
    let short: String = demo
        .lines()
        .take(6)
        .map(|line| format!("{line}\n"))
        .collect();
    std::fs::write(dir.path().join("short.csv"), short).unwrap();
    let (task, model) = (task.to_str().unwrap(), model.to_str().unwrap());
    let train = taskc_in(dir.path(), &["train", task, "-o", model]);
    exits(&train, 0, "training with a varying frame");
    let args = [
        "run",
        task,
        "--model",
        model,
        "--frames",
        "short.csv",
        "-o",
        "out.csv",
    ];
    let output = taskc_in(dir.path(), &args);
    exits(&output, 1, "5 rows of frames for 200 steps");
    assert!(
        text(&output.stderr).contains("--hold-last"),
        "{}",
        text(&output.stderr)
    );
    let mut held = args.to_vec();
    held.push("--hold-last");
    exits(&taskc_in(dir.path(), &held), 0, "--hold-last");
}

#[test]
fn command_line_values_are_read_as_users_write_them() {
    let dir = tempfile::tempdir().unwrap();
    let (task, model) = trained_valve(dir.path());
    let (task, model) = (task.to_str().unwrap(), model.to_str().unwrap());
    let output = taskc_in(dir.path(), &["eval", task, "--alphas", "-1"]);
    exits(&output, 1, "--alphas -1");
    assert!(
        text(&output.stderr).contains("between 0 and 1"),
        "{}",
        text(&output.stderr)
    );
    let output = taskc_in(
        dir.path(),
        &["eval", task, "--alphas", "0 1", "--format", "json"],
    );
    exits(&output, 0, "--alphas \"0 1\"");
    let value: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(value["rows"].as_array().unwrap().len(), 2);
    let output = taskc_in(
        dir.path(),
        &["eval", task, "--alphas", "1", "--format", "table"],
    );
    exits(&output, 0, "--format table");
    let args = [
        "run",
        task,
        "--model",
        model,
        "--demo",
        "6",
        "--horizon",
        "5 s",
        "-o",
        "five.csv",
    ];
    exits(&taskc_in(dir.path(), &args), 0, "--horizon \"5 s\"");
    let rows = std::fs::read_to_string(dir.path().join("five.csv")).unwrap();
    assert_eq!(rows.lines().count(), 51, "a header and 50 steps");
    let output = taskc_in(dir.path(), &["run", task, "--model", model]);
    exits(&output, 2, "no situation");
    let stderr = text(&output.stderr);
    for flag in ["--demo", "--frames", "--sim"] {
        assert!(stderr.contains(flag), "{flag}: {stderr}");
    }
    let output = taskc_in(
        dir.path(),
        &["run", task, "--demo", "6", "--initial-angle", "5"],
    );
    exits(&output, 1, "--initial-angle without --sim");
    assert!(
        text(&output.stderr).contains("needs --sim"),
        "{}",
        text(&output.stderr)
    );
    let output = taskc_in(dir.path(), &["check", "--format", "json", "missing.task"]);
    exits(&output, 1, "check a missing file");
    let line: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(line["severity"], "error");
    assert!(line["message"].as_str().unwrap().contains("no such file"));
}

#[test]
fn an_evaluation_without_a_test_split_prints_a_dash_and_null() {
    let dir = tempfile::tempdir().unwrap();
    let task = valve_task(dir.path(), |source| {
        source.replace("  test = [5, 6, 7, 8]\n", "")
    });
    let task = task.to_str().unwrap();
    let output = taskc_in(dir.path(), &["eval", task, "--alphas", "1"]);
    exits(&output, 0, "eval without test");
    let stdout = text(&output.stdout);
    assert!(stdout.contains('—') && !stdout.contains("NaN"), "{stdout}");
    let output = taskc_in(
        dir.path(),
        &["eval", task, "--alphas", "1", "--format", "json"],
    );
    let value: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!(value["rows"][0]["test_mse"].is_null(), "{value}");
}

#[test]
fn a_killed_sim_demos_leaves_the_old_set_or_the_new() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demos");
    let out_arg = out.to_str().unwrap().to_string();
    let write = |seed: &str| {
        Command::new(env!("CARGO_BIN_EXE_taskc"))
            .args([
                "sim", "demos", "valve", "-n", "3", "--steps", "40", "--seed", seed, "-o", &out_arg,
            ])
            .stdout(Stdio::null())
            .status()
            .unwrap()
    };
    assert!(write("1").success());
    let snapshot = |dir: &Path| -> Vec<(String, Vec<u8>)> {
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|entry| {
                let entry = entry.unwrap();
                (
                    entry.file_name().to_string_lossy().to_string(),
                    std::fs::read(entry.path()).unwrap(),
                )
            })
            .collect();
        files.sort();
        files
    };
    let old = snapshot(&out);
    assert!(write("2").success());
    let new = snapshot(&out);
    assert_ne!(old, new);
    assert!(write("1").success());
    for delay_ms in [0u64, 5, 10, 20, 40, 80, 160] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_taskc"))
            .args([
                "sim", "demos", "valve", "-n", "3", "--steps", "40", "--seed", "2", "-o", &out_arg,
            ])
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        let now = snapshot(&out);
        assert!(
            now == old || now == new,
            "after a kill at {delay_ms} ms: a mixed set"
        );
        if now == new {
            assert!(write("1").success());
        }
    }
}

#[test]
fn the_simulator_reports_its_files_as_json() {
    let dir = tempfile::tempdir().unwrap();
    let output = taskc_in(
        dir.path(),
        &[
            "sim", "dance", "-o", "dance", "--steps", "20", "--format", "json",
        ],
    );
    exits(&output, 0, "sim dance --format json");
    let value: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let files = value["files"].as_array().unwrap();
    assert_eq!(files.len(), 2, "{value}");
    for file in files {
        assert!(dir.path().join(file.as_str().unwrap()).is_file(), "{file}");
    }
}

#[test]
fn fmt_check_reports_each_file_as_json() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.task"), "task a\n").unwrap();
    std::fs::write(dir.path().join("b.task"), "task   b\n").unwrap();
    let output = taskc_in(
        dir.path(),
        &["fmt", "--check", "--format", "json", "a.task", "b.task"],
    );
    exits(&output, 1, "one file is not formatted");
    let lines: Vec<serde_json::Value> = text(&output.stdout)
        .lines()
        .map(|line| serde_json::from_str(line).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["formatted"], true);
    assert!(lines[0]["diff"].is_null());
    assert_eq!(lines[1]["formatted"], false);
    assert!(lines[1]["diff"].as_str().unwrap().contains("+task b"));
}
