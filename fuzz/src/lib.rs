//! What the fuzz targets run, one function per target, so that the targets, the regression
//! test (`tests/regressions.rs`) and any debugging session share one definition.
//!
//! Each function takes the fuzzer's bytes and panics only on a finding: a panic inside the
//! code under test, or a broken round-trip property.

use std::path::Path;

use taskc_compiler::{MemoryLoader, check_path};
use taskc_lang::{RenderStyle, Syntax, format, parse, render};
use taskc_runtime::data::{CsvTable, demonstration, frames_of, states_of};
use taskc_runtime::plan::{Columns, FORMAT_VERSION, FramePlan, FrameSource, TaskSpec};
use taskc_runtime::layout::{Block, Layout, Space};
use taskc_runtime::model_file::ModelFile;

/// Libraries a fuzzed task may `use`, at the paths the bundled tasks and the diagnostics
/// fixtures name them, relative to the fuzzed file.
const LIBRARIES: &[(&str, &str)] = &[
    (
        "robots/baxter.task",
        include_str!("../../tasks/robots/baxter.task"),
    ),
    (
        "lib/robot.task",
        include_str!("../../tests/fixtures/diagnostics/lib/robot.task"),
    ),
    (
        "lib/cycle_a.task",
        include_str!("../../tests/fixtures/diagnostics/lib/cycle_a.task"),
    ),
    (
        "lib/cycle_b.task",
        include_str!("../../tests/fixtures/diagnostics/lib/cycle_b.task"),
    ),
];

/// The `dsl` and `toml` targets: the bytes as UTF-8 text in `syntax`, checked through an
/// in-memory loader with every diagnostic rendered; when the text parses without errors,
/// it is printed in both syntaxes and each print must parse cleanly to an equal AST.
pub fn front_end(data: &[u8], syntax: Syntax) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let name = format!("t.{}", syntax.extension());
    let mut loader = MemoryLoader::default().with(name.as_str(), text);
    for (path, library) in LIBRARIES {
        loader = loader.with(*path, *library);
    }
    let compilation = check_path(Path::new(&name), &loader).expect("the file is in memory");
    // Rendering (miette's graphical report, wrapped) costs far more than checking, so only
    // the first two diagnostics and the last are rendered: enough to try every kind of span
    // a file's errors have, at several times the executions per second.
    let count = compilation.diagnostics.len();
    for (index, item) in compilation.diagnostics.iter().enumerate() {
        if index < 2 || index + 1 == count {
            let file = compilation.file(item.file);
            let _ = render(&item.diagnostic, "fuzz", &file.text, RenderStyle::Plain);
        }
    }

    let parsed = parse(text, syntax);
    if parsed.has_errors() {
        return;
    }
    for target in [Syntax::Dsl, Syntax::Toml] {
        let printed = format(&parsed.ast, target);
        let again = parse(&printed, target);
        assert!(
            !again.has_errors(),
            "the {target:?} print of a clean file has errors: {:?}\n--- printed:\n{printed}",
            again.diagnostics
        );
        assert!(
            again.ast == parsed.ast,
            "the {target:?} print reads back to another AST\n--- printed:\n{printed}\n\
             --- original AST:\n{:#?}\n--- read back:\n{:#?}",
            parsed.ast,
            again.ast
        );
    }
}

/// The task of the `csv` target: position R3 and orientation quat with first derivatives,
/// read from the columns the data fixtures use, and one constant frame `goal` read from
/// `goal.p.x` .. `goal.q.z`.
fn csv_spec() -> TaskSpec {
    let layout = Layout::new(
        vec![
            Block {
                name: "position".into(),
                space: Space::Euclidean(3),
            },
            Block {
                name: "orientation".into(),
                space: Space::Quaternion,
            },
        ],
        1,
    )
    .expect("a valid layout");
    let names = |names: &[&str]| {
        names
            .iter()
            .map(|name| name.to_string())
            .collect::<Vec<_>>()
    };
    TaskSpec {
        version: FORMAT_VERSION,
        task: "csv".into(),
        dt: 0.1,
        layout,
        frames: vec![FramePlan {
            name: "goal".into(),
            kind: taskc_runtime::frames::FrameKind::Pose,
            acts_on: vec![],
            source: FrameSource::Columns {
                prefix: "goal".into(),
                varying: false,
            },
        }],
        columns: Columns {
            values: vec![names(&["x", "y", "z"]), names(&["qw", "qx", "qy", "qz"])],
            rates: vec![None, None],
            clocks: vec![],
        },
        inputs: vec![],
        temporal: taskc_runtime::plan::Temporal::Hsmm,
    }
}

/// The `csv` target: the bytes as UTF-8 text read as a demonstration file; errors are
/// expected, panics are findings.
pub fn csv(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(table) = CsvTable::parse(Path::new("demo.csv"), text) else {
        return;
    };
    let spec = csv_spec();
    let _ = demonstration(&table, &spec);
    let _ = frames_of(&table, &spec);
    let _ = states_of(&table, &spec);
}

/// The `model` target: the bytes as a model file, turned into a skill; a file that reads
/// must also write back to a file that reads to the same model.
pub fn model(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(file) = ModelFile::from_json(text) else {
        return;
    };
    let _ = file.to_skill();
    let written = file.to_json();
    let again = ModelFile::from_json(&written).expect("a written model file reads back");
    assert!(
        again == file,
        "the model file changes when written and read back"
    );
}
