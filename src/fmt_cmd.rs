//! `taskc fmt FILE... [--to task|toml] [--check] [-o OUT | --in-place]`

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use similar::TextDiff;
use taskc_lang::Syntax;

use crate::SyntaxArg;
use crate::output::{emit, print_text, stdout};

pub struct Options {
    pub files: Vec<PathBuf>,
    pub to: Option<SyntaxArg>,
    pub check: bool,
    pub output: Option<PathBuf>,
    pub in_place: bool,
}

/// What became of one file.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Outcome {
    /// Formatted, written, or found canonical by `--check`.
    Done,
    /// Not formatted: it has syntax errors, or `--check` found it not canonical.
    Failed,
}

pub fn run(options: Options) -> Result<ExitCode, String> {
    if options.files.len() > 1 && options.output.is_some() {
        return Err("-o writes one file: give a single FILE, or use --in-place".to_string());
    }
    if options.files.len() > 1 && !options.check && !options.in_place {
        return Err(
            "several files are formatted with --check or --in-place; standard output takes one"
                .to_string(),
        );
    }
    // Every file is looked at, so that one run reports all that need work.
    let mut failed = false;
    for path in &options.files {
        match format_file(path, &options) {
            Ok(Outcome::Done) => {}
            Ok(Outcome::Failed) => failed = true,
            Err(message) => {
                eprintln!("error: {message}");
                failed = true;
            }
        }
    }
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn format_file(path: &Path, options: &Options) -> Result<Outcome, String> {
    let own = Syntax::from_path(path)
        .ok_or_else(|| format!("{} is neither a `.task` nor a `.toml` file", path.display()))?;
    let target = match options.to {
        Some(SyntaxArg::Task) => Syntax::Dsl,
        Some(SyntaxArg::Toml) => Syntax::Toml,
        None => own,
    };
    if target != own && (options.check || options.in_place) {
        return Err(format!(
            "--to {} writes a different syntax than {}: use it with -o or standard output, not with --check or --in-place",
            target.extension(),
            path.display()
        ));
    }
    let source = read_source(path)?;
    let parsed = taskc_lang::parse(&source, own);
    if parsed.has_errors() {
        for diagnostic in &parsed.diagnostics {
            print_text(diagnostic, path, &source);
        }
        eprintln!(
            "error: {} has syntax errors; it was not formatted",
            path.display()
        );
        return Ok(Outcome::Failed);
    }
    let formatted = taskc_lang::format(&parsed.ast, target);
    if options.check {
        return Ok(check(path, &source, &formatted));
    }
    let destination = if options.in_place {
        Some(path)
    } else {
        options.output.as_deref()
    };
    write_result(destination, &formatted)?;
    Ok(Outcome::Done)
}

/// `--check`: a file that is not canonical gets a unified diff to standard output, from
/// the file as it is to the file as `fmt` would write it.
fn check(path: &Path, source: &str, formatted: &str) -> Outcome {
    if formatted == source {
        return Outcome::Done;
    }
    let name = path.display().to_string();
    let diff = TextDiff::from_lines(source, formatted)
        .unified_diff()
        .context_radius(3)
        .header(&name, &format!("{name} (formatted)"))
        .to_string();
    stdout(&diff);
    eprintln!("{name} is not formatted; run `taskc fmt --in-place {name}`");
    Outcome::Failed
}

/// Reads one task file. Kept apart so that the reader can be swapped for a bounded one.
fn read_source(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|error| format!("cannot read {}: {error}", path.display()))
}

/// Writes the formatted text to `destination` (atomically) or to standard output.
fn write_result(destination: Option<&Path>, text: &str) -> Result<(), String> {
    emit(destination, text).map(|_| ())
}
