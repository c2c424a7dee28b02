//! Printing diagnostics and writing results.

use std::io::{IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;

use serde_json::json;
use taskc_lang::{Diagnostic, RenderStyle, Severity, line_col, render};

/// Colour on a terminal, unless `NO_COLOR` is set.
pub fn stderr_style() -> RenderStyle {
    if std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none() {
        RenderStyle::Colour
    } else {
        RenderStyle::Plain
    }
}

/// One diagnostic as drawn for people.
pub fn print_text(diagnostic: &Diagnostic, path: &Path, source: &str) {
    eprint!(
        "{}",
        render(
            diagnostic,
            &path.display().to_string(),
            source,
            stderr_style()
        )
    );
}

/// One diagnostic as a JSON line for editors: 1-based lines and columns.
pub fn print_json(diagnostic: &Diagnostic, path: &Path, source: &str) {
    let span = diagnostic.primary_span();
    let (line, column) = line_col(source, span.start);
    let (end_line, end_column) = line_col(source, span.end);
    let severity = match diagnostic.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    };
    let object = json!({
        "file": path.display().to_string(),
        "line": line,
        "column": column,
        "end_line": end_line,
        "end_column": end_column,
        "severity": severity,
        "code": diagnostic.code,
        "message": diagnostic.message,
        "help": diagnostic.help,
    });
    stdout(&format!("{object}\n"));
}

/// Prints to standard output. A closed pipe (`taskc check --format json | head`) ends the
/// output quietly instead of crashing.
pub fn stdout(text: &str) {
    let mut handle = std::io::stdout().lock();
    let _ = handle
        .write_all(text.as_bytes())
        .and_then(|()| handle.flush());
}

/// Writes `text` to `path` atomically, or to standard output.
pub fn emit(path: Option<&Path>, text: &str) -> Result<ExitCode, String> {
    match path {
        Some(path) => taskc_runtime::atomic_write::write_atomic(path, text.as_bytes())
            .map_err(|error| format!("cannot write {}: {error}", path.display()))?,
        None => stdout(text),
    }
    Ok(ExitCode::SUCCESS)
}
