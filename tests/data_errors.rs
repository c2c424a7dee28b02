//! The data-dependent checks of the lowering, rendered as a user sees them, from the
//! fixtures in `tests/fixtures/data/`: each folder holds a `task.task` and its
//! demonstrations, and is named after the code it exists for. Errors inside a
//! demonstration point at its row and column; the others at the task file.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use taskc_compiler::{FsLoader, compile_path};
use taskc_lang::{RenderStyle, render};

const FIXTURES: &str = "tests/fixtures/data";

fn fixtures() -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(FIXTURES)
        .expect("fixture directory")
        .map(|entry| entry.expect("fixture entry").path())
        .filter(|path| path.is_dir())
        .collect();
    paths.sort();
    paths
}

fn compile(dir: &Path) -> (String, Vec<&'static str>, bool) {
    let compiled = compile_path(&dir.join("task.task"), &FsLoader).expect("fixture is readable");
    let compilation = &compiled.compilation;
    let mut out = String::new();
    let mut codes = Vec::new();
    for item in &compilation.diagnostics {
        let file = compilation.file(item.file);
        out.push_str(&render(
            &item.diagnostic,
            &file.path.display().to_string(),
            &file.text,
            RenderStyle::Plain,
        ));
        codes.push(item.diagnostic.code);
    }
    (out, codes, compiled.lowered.is_some())
}

#[test]
fn every_data_fixture_reports_its_code_at_its_place() {
    let mut seen = BTreeSet::new();
    for dir in fixtures() {
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        let expected = &name[..5];
        let (rendered, codes, lowered) = compile(&dir);
        assert!(!lowered, "{name} lowered despite its error");
        assert!(
            codes.contains(&expected),
            "{name} should report {expected}, reported {codes:?}:\n{rendered}"
        );
        seen.extend(codes);
        insta::with_settings!({
            omit_expression => true,
            prepend_module_to_snapshot => false,
            snapshot_path => "snapshots/data",
        }, {
            insta::assert_snapshot!(name, rendered);
        });
    }
    let all: BTreeSet<&str> = taskc_compiler::errors::DATA_CODES.iter().copied().collect();
    let missing: Vec<_> = all.difference(&seen).collect();
    assert!(missing.is_empty(), "codes without a fixture: {missing:?}");
}

#[test]
fn every_data_code_is_documented() {
    let docs = std::fs::read_to_string("docs/errors.md").expect("docs/errors.md");
    for code in taskc_compiler::errors::DATA_CODES {
        assert!(
            docs.contains(&format!("## {code}:")),
            "docs/errors.md has no entry for {code}"
        );
    }
}

/// The message and help of each diagnostic, unwrapped.
fn messages(dir: &Path) -> Vec<(String, String)> {
    let compiled = compile_path(&dir.join("task.task"), &FsLoader).expect("fixture is readable");
    compiled
        .compilation
        .diagnostics
        .into_iter()
        .map(|item| {
            let diagnostic = item.diagnostic;
            (diagnostic.message, diagnostic.help.unwrap_or_default())
        })
        .collect()
}

/// The same error in several files is one diagnostic that names them.
#[test]
fn an_error_shared_by_six_files_is_reported_once() {
    let found = messages(&Path::new(FIXTURES).join("E0217_missing_in_six"));
    assert_eq!(found.len(), 1, "{found:?}");
    let (message, help) = &found[0];
    assert!(
        message.starts_with("`demo_1.csv`, `demo_2.csv` and 4 more in `"),
        "{message}"
    );
    assert!(
        help.starts_with("there is a column `goal.qw` for `goal.q.w`: did you mean it?"),
        "{help}"
    );
}

/// A demonstration that is a dangling symbolic link is not dropped from the matches (which
/// would leave a gap that the numbering reports anyway): it is an error naming it.
#[cfg(unix)]
#[test]
fn a_dangling_link_among_the_demonstrations_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let from = Path::new(FIXTURES).join("E0207_split_out_of_range");
    for name in ["demo_1.csv", "demo_2.csv", "demo_3.csv"] {
        std::fs::copy(from.join(name), dir.path().join(name)).unwrap();
    }
    let task = std::fs::read_to_string(from.join("task.task"))
        .unwrap()
        .replace("test = [3, 9]", "test = [3]");
    std::fs::write(dir.path().join("task.task"), task).unwrap();
    std::os::unix::fs::symlink(dir.path().join("moved.csv"), dir.path().join("demo_4.csv"))
        .unwrap();
    let (rendered, codes, lowered) = compile(dir.path());
    assert!(!lowered);
    assert_eq!(codes, ["E0202"], "{rendered}");
    let (message, _) = &messages(dir.path())[0];
    assert!(
        message.ends_with("demo_4.csv`: it is a symbolic link whose target does not exist"),
        "{message}"
    );
    std::fs::remove_file(dir.path().join("demo_4.csv")).unwrap();
    let (rendered, codes, lowered) = compile(dir.path());
    assert!(lowered, "{rendered}");
    assert!(codes.is_empty(), "{rendered}");
}

/// A demonstration file the runtime's CSV reader refuses carries the code the compiler
/// reports for it, which the Python package raises for the same fault in arrays.
#[test]
fn the_runtime_reader_codes_its_errors_as_the_compiler_does() {
    let mut checked = 0;
    for dir in fixtures() {
        let (_, codes, _) = compile(&dir);
        for entry in std::fs::read_dir(&dir).expect("fixture directory") {
            let path = entry.expect("fixture entry").path();
            if path.extension().is_none_or(|ext| ext != "csv") {
                continue;
            }
            if let Err(error) = taskc_runtime::data::CsvTable::read(&path) {
                assert!(
                    codes.contains(&error.code()),
                    "{}: the reader says {} ({error}), the compiler {codes:?}",
                    path.display(),
                    error.code()
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 5, "only {checked} fixture files fail to read");
}
