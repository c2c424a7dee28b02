//! Every diagnostic code, rendered as a user sees it, from the fixtures in
//! `tests/fixtures/diagnostics/`. One test drives them all: each fixture is named after the
//! code it exists for, and its snapshot holds the source and the rendered report.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use taskc_compiler::{FsLoader, check_path};
use taskc_lang::{RenderStyle, render};

const FIXTURES: &str = "tests/fixtures/diagnostics";

fn fixtures() -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(FIXTURES)
        .expect("fixture directory")
        .map(|entry| entry.expect("fixture entry").path())
        .filter(|path| path.is_file())
        .collect();
    paths.sort();
    paths
}

/// All diagnostics of a file, rendered without colour, and the codes they carry.
fn check(path: &Path) -> (String, Vec<&'static str>) {
    let compilation = check_path(path, &FsLoader).expect("fixture is readable");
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
    (out, codes)
}

#[test]
fn every_fixture_reports_its_code() {
    let mut seen = BTreeSet::new();
    for path in fixtures() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let expected_code = &name[..5];
        let source = std::fs::read_to_string(&path).unwrap();
        let (rendered, codes) = check(&path);
        assert!(
            codes.contains(&expected_code),
            "{name} should report {expected_code}, reported {codes:?}:\n{rendered}"
        );
        seen.extend(codes);
        // The source goes into the snapshot so that a reviewer reads input and output together.
        let snapshot = format!("{source}\n{}\n{rendered}", "-".repeat(40));
        insta::with_settings!({
            omit_expression => true,
            prepend_module_to_snapshot => false,
            snapshot_path => "snapshots/diagnostics",
        }, {
            insta::assert_snapshot!(name, snapshot);
        });
    }
    let all: BTreeSet<&str> = taskc_lang::errors::CODES
        .iter()
        .chain(taskc_compiler::errors::CODES)
        .copied()
        .collect();
    let missing: Vec<_> = all.difference(&seen).collect();
    assert!(missing.is_empty(), "codes without a fixture: {missing:?}");
}

#[test]
fn every_code_is_documented() {
    let docs = std::fs::read_to_string("docs/errors.md").expect("docs/errors.md");
    for code in taskc_lang::errors::CODES
        .iter()
        .chain(taskc_compiler::errors::CODES)
    {
        assert!(
            docs.contains(&format!("## {code}:")),
            "docs/errors.md has no entry for {code}"
        );
    }
}
