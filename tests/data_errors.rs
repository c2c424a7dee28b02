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
