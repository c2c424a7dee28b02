//! Runtime errors as a user sees them: training (E03xx), reproduction, control and QP
//! (E04xx) and the simulator (E05xx), each lifted onto the task-file key it is about and
//! rendered with miette, from the fixtures in `tests/fixtures/runtime/` (one task file per
//! code, named after it, sharing the demonstrations in `data/`).
//!
//! Where a task file can produce the error, the fixture does: it is trained for real and
//! the error it gives is the one rendered. The others are errors the compiler's checks keep
//! a task file from reaching (a plan built by hand, a setting out of range, a solver that
//! fails on other data); for those the test builds the runtime's error value and lifts it
//! onto the fixture, which is how a library user's error or a rarer failure would show.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use taskc_compiler::{Compilation, FsLoader, compile_path, lift};
use taskc_lang::{RenderStyle, render};
use taskc_runtime::error::{PlanError, SettingsError};
use taskc_runtime::hsmm::PlanningError;
use taskc_runtime::lqt::LqtError;
use taskc_runtime::model_file::ModelFileError;
use taskc_runtime::pog::PogError;
use taskc_runtime::{Coded, RunError, TrainError};
use taskc_sim::{IkError, SimError};

const FIXTURES: &str = "tests/fixtures/runtime";

fn fixtures() -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(FIXTURES)
        .expect("fixture directory")
        .map(|entry| entry.expect("fixture entry").path())
        .filter(|path| path.extension().is_some_and(|ext| ext == "task"))
        .collect();
    paths.sort();
    paths
}

/// The error value of a code no task file can reach.
fn sample(code: &str) -> Option<Box<dyn Coded>> {
    let error: Box<dyn Coded> = match code {
        "E0301" => Box::new(TrainError::Settings(SettingsError::Alpha(1.5))),
        "E0302" => Box::new(TrainError::Plan(PlanError::Columns {
            block: "p".into(),
            found: 1,
            expected: 2,
        })),
        "E0303" => Box::new(TrainError::Plan(PlanError::MissingDemonstration(3))),
        "E0304" => Box::new(TrainError::NoData),
        "E0305" => Box::new(TrainError::NonFiniteData {
            frame: 0,
            point: 12,
            coordinate: 1,
        }),
        "E0306" => Box::new(TrainError::TooFewPoints { k: 100, points: 90 }),
        "E0307" => Box::new(TrainError::ShortDemonstration { length: 2, k: 3 }),
        "E0308" => Box::new(TrainError::EmptyComponent {
            component: 3,
            iteration: 7,
        }),
        "E0311" => Box::new(TrainError::NonFiniteLikelihood { iteration: 4 }),
        "E0312" => Box::new(TrainError::DMax {
            d_max: 20,
            longest: 10,
            limit: 10,
        }),
        "E0313" => Box::new(ModelFileError::Shape(
            "the covariance of component 2 in frame 1 is not positive definite".into(),
        )),
        "E0401" => Box::new(RunError::Frames { model: 2, given: 1 }),
        "E0402" => Box::new(RunError::State {
            expected: 2,
            found: 3,
        }),
        "E0403" => Box::new(RunError::Horizon {
            horizon: 25,
            observed: 30,
        }),
        "E0404" => Box::new(RunError::QpUnavailable),
        "E0405" => Box::new(RunError::Planning(PlanningError::Work {
            states: 1000,
            d_max: 100_000,
            horizon: 25,
            work: 2_500_000_000,
        })),
        "E0406" => Box::new(RunError::Planning(PlanningError::Memory {
            states: 1000,
            d_max: 10_000,
            horizon: 25,
            values: 30_025_000,
        })),
        "E0407" => Box::new(RunError::Pog(PogError { component: 2 })),
        "E0408" => Box::new(RunError::Lqt(LqtError::NotPositiveDefinite { index: 4 })),
        "E0409" => Box::new(RunError::Lqt(LqtError::ControlWeight)),
        "E0410" => Box::new(RunError::Lqt(LqtError::Shape {
            expected: 4,
            found: 6,
        })),
        "E0411" => Box::new(RunError::Lqt(LqtError::EmptyLimit {
            coordinate: 1,
            what: "position",
            min: 2.0,
            max: 1.0,
        })),
        "E0412" => Box::new(RunError::Lqt(LqtError::StartOutsideLimits {
            coordinate: 0,
            what: "position",
            value: 0.0,
            min: 0.5,
            max: f64::INFINITY,
        })),
        "E0413" => Box::new(RunError::Lqt(LqtError::Infeasible)),
        "E0415" => Box::new(RunError::Temporal {
            model: taskc_runtime::plan::Temporal::None,
            task: taskc_runtime::plan::Temporal::Hsmm,
        }),
        "E0416" => Box::new(RunError::Takeover("gmr")),
        "E0417" => Box::new(RunError::Regression(2)),
        "E0418" => Box::new(RunError::NotFinite { step: 3, index: 1 }),
        "E0419" => Box::new(RunError::Step {
            step: 24,
            first: 0,
            last: 23,
        }),
        "E0414" => Box::new(RunError::Lqt(LqtError::Solver(
            "maximum iterations reached".into(),
        ))),
        "E0501" => Box::new(SimError::Kinematics(IkError::InvalidTarget)),
        "E0502" => Box::new(SimError::EmptyTrajectory),
        "E0503" => Box::new(SimError::Infeasible {
            worst: 0.0123,
            limit: 0.005,
        }),
        "E0504" => Box::new(SimError::Layout),
        "E0505" => Box::new(SimError::Frames { task: 1, scene: 2 }),
        "E0506" => Box::new(SimError::Scene),
        "E0507" => Box::new(SimError::Setting {
            what: "the training demonstrations",
            expected: "at least one with the scene's frames",
            found: "none".into(),
        }),
        _ => return None,
    };
    Some(error)
}

/// The fixture's task, compiled with its demonstrations.
fn compile(path: &Path) -> (Compilation, taskc_compiler::Lowered) {
    let compiled = compile_path(path, &FsLoader).expect("fixture is readable");
    let lowered = compiled
        .lowered
        .unwrap_or_else(|| panic!("{} should compile", path.display()));
    (compiled.compilation, lowered)
}

/// The error the fixture's task gives when it is trained, for a code a task can reach.
fn trained(lowered: &taskc_compiler::Lowered) -> Box<dyn Coded> {
    let error = taskc_runtime::skill::train(&lowered.plan, &lowered.demonstrations, None)
        .expect_err("the fixture's training fails");
    Box::new(error)
}

fn rendered(error: &dyn Coded, compilation: &Compilation) -> String {
    let lifted = lift(error, compilation);
    let file = compilation.file(lifted.file);
    render(
        &lifted.diagnostic,
        &file.path.display().to_string(),
        &file.text,
        RenderStyle::Plain,
    )
}

#[test]
fn every_runtime_fixture_reports_its_code_at_its_key() {
    let mut seen = BTreeSet::new();
    for path in fixtures() {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let code = &name[..5];
        let (compilation, lowered) = compile(&path);
        let error = sample(code).unwrap_or_else(|| trained(&lowered));
        assert_eq!(error.code(), code, "{name}: {error}");
        let text = rendered(error.as_ref(), &compilation);
        seen.insert(code.to_string());
        insta::with_settings!({
            omit_expression => true,
            prepend_module_to_snapshot => false,
            snapshot_path => "snapshots/runtime",
        }, {
            insta::assert_snapshot!(name, text);
        });
    }
    let all: BTreeSet<String> = taskc_runtime::error::CODES
        .iter()
        .chain(taskc_sim::CODES)
        .map(|code| code.to_string())
        .collect();
    let missing: Vec<_> = all.difference(&seen).collect();
    assert!(missing.is_empty(), "codes without a fixture: {missing:?}");
    let unknown: Vec<_> = seen.difference(&all).collect();
    assert!(
        unknown.is_empty(),
        "fixtures of unlisted codes: {unknown:?}"
    );
}

#[test]
fn every_runtime_code_is_documented() {
    let docs = std::fs::read_to_string("docs/errors.md").expect("docs/errors.md");
    for code in taskc_runtime::error::CODES.iter().chain(taskc_sim::CODES) {
        assert!(
            docs.contains(&format!("## {code}:")),
            "docs/errors.md has no entry for {code}"
        );
    }
}

/// The acceptance case of the issue: `taskc train` on a task whose `cov_reg` is too small
/// for its data prints a located E03xx diagnostic on `cov_reg`, as text and as JSON.
#[test]
fn train_points_at_cov_reg_when_it_is_too_small_for_the_data() {
    let task = Path::new(FIXTURES).join("E0309_not_positive_definite.task");
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    let train = |flags: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_taskc"))
            .args(["--color", "never", "train"])
            .args(flags)
            .arg(&task)
            .arg("-o")
            .arg(&model)
            .output()
            .unwrap()
    };
    let output = train(&[]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("E0309"), "{stderr}");
    assert!(stderr.contains("22 │   cov_reg = 0"), "{stderr}");
    assert!(stderr.contains("this `cov_reg`"), "{stderr}");
    assert!(!model.exists(), "no model is written");
    let output = train(&["--format", "json"]);
    assert_eq!(output.status.code(), Some(1));
    let line: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(line["code"], "E0309");
    assert_eq!(line["line"], 22);
    assert_eq!(line["column"], 3);
}
