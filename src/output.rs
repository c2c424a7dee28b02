//! Printing diagnostics and results, and writing output files.

use std::io::{IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;
use std::sync::OnceLock;

use serde_json::json;
use taskc_compiler::Compilation;
use taskc_lang::{Diagnostic, RenderStyle, Severity, line_col, render};

/// How a command prints its report and its diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// For people; `table` is accepted for the same.
    #[default]
    #[value(alias = "table")]
    Text,
    /// One JSON document (or one JSON object per diagnostic and line).
    Json,
}

/// When diagnostics are coloured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Color {
    /// On a terminal, unless `NO_COLOR` is set.
    #[default]
    Auto,
    Always,
    Never,
}

static COLOR: OnceLock<Color> = OnceLock::new();

/// Sets `--color` once, before anything is printed.
pub fn set_color(color: Color) {
    let _ = COLOR.set(color);
}

/// Colour as `--color` says; by default on a terminal, unless `NO_COLOR` is set.
pub fn stderr_style() -> RenderStyle {
    let colour = match COLOR.get().copied().unwrap_or_default() {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none(),
    };
    if colour {
        RenderStyle::Colour
    } else {
        RenderStyle::Plain
    }
}

/// Every diagnostic of a compilation, then a line per file whose diagnostics were cut.
pub fn print_diagnostics(compilation: &Compilation, format: Format) {
    for item in &compilation.diagnostics {
        let file = compilation.file(item.file);
        match format {
            Format::Text => print_text(&item.diagnostic, &file.path, &file.text),
            Format::Json => print_json(&item.diagnostic, &file.path, &file.text),
        }
    }
    for (file, count) in &compilation.omitted {
        let path = &compilation.file(*file).path;
        let plural = if *count == 1 { "" } else { "s" };
        eprintln!(
            "note: and {count} more diagnostic{plural} in {}, not shown: fix the ones above first",
            path.display()
        );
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

/// An error that is no diagnostic of a file (a file that cannot be read, a failed
/// training), as a JSON line of the same shape with `code` and the position `null`.
pub fn print_json_error(message: &str, file: Option<&Path>) {
    print_json_coded(None, message, file);
}

/// [`print_json_error`] with the error's code, for a runtime error about a command-line
/// flag rather than a place in a file.
pub fn print_json_coded(code: Option<&str>, message: &str, file: Option<&Path>) {
    let object = json!({
        "file": file.map(|path| path.display().to_string()),
        "line": null,
        "column": null,
        "end_line": null,
        "end_column": null,
        "severity": "error",
        "code": code,
        "message": message,
        "help": null,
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

/// Writes `text` to `path` (see `taskc_runtime::output`: atomically for a file, straight
/// into a FIFO or a device, `-` for standard output), or to standard output.
pub fn emit(path: Option<&Path>, text: &str) -> Result<ExitCode, String> {
    match path {
        Some(path) => taskc_runtime::output::write(path, text.as_bytes())
            .map_err(|error| error.to_string())?,
        None => stdout(text),
    }
    Ok(ExitCode::SUCCESS)
}

/// A number of seconds as people write it: `4.1 s`, not `4.1000000000000005 s`.
pub fn seconds(value: f64) -> String {
    let text = format!("{value:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    format!("{text} s")
}

/// A number for a table, or `—` when there is none (a test MSE without a test split).
pub fn table_number(value: f64, width: usize, precision: usize) -> String {
    if value.is_finite() {
        format!("{value:>width$.precision$}")
    } else {
        format!("{:>width$}", "—")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_are_printed_as_written() {
        assert_eq!(seconds(41.0 * 0.1), "4.1 s");
        assert_eq!(seconds(20.0), "20 s");
        assert_eq!(seconds(0.000_25), "0.00025 s");
    }

    #[test]
    fn missing_numbers_are_a_dash() {
        assert_eq!(table_number(f64::NAN, 5, 2), "    —");
        assert_eq!(table_number(0.5, 5, 2), " 0.50");
    }
}
