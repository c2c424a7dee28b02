//! Running the `taskc` binary from the end-to-end tests.

// Each test file is its own crate and uses only some of these.
#![allow(dead_code)]

use std::process::{Command, Output};

/// `taskc ARGS`, with colours off so that messages compare as plain text.
pub fn taskc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_taskc"))
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .expect("taskc runs")
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `taskc ARGS`, which must exit 0; its standard output.
pub fn succeed(args: &[&str]) -> String {
    let output = taskc(args);
    assert_eq!(
        output.status.code(),
        Some(0),
        "taskc {args:?}: {}{}",
        text(&output.stdout),
        text(&output.stderr)
    );
    text(&output.stdout)
}
