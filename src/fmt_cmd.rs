//! `taskc fmt FILE... [--to task|toml] [--check] [-o OUT | --in-place] [--format text|json]`

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use similar::TextDiff;
use taskc_lang::Syntax;

use crate::SyntaxArg;
use crate::output::{Format, emit, print_json, print_json_error, print_text, stdout};

#[derive(clap::Args)]
pub struct Options {
    /// `.task` or `.toml` files; several with --check or --in-place.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// The syntax to write; default the file's own.
    #[arg(long, value_enum)]
    pub to: Option<SyntaxArg>,
    /// Only check that the files are formatted: print a unified diff of each that is not
    /// to standard output, and exit 1 if any is not.
    #[arg(long, conflicts_with_all = ["output", "in_place"])]
    pub check: bool,
    /// Write to this file (atomically) instead of standard output; one FILE only.
    #[arg(short, long, conflicts_with = "in_place")]
    pub output: Option<PathBuf>,
    /// Rewrite the file itself (atomically).
    #[arg(short, long)]
    pub in_place: bool,
    /// How diagnostics and `--check`'s findings are reported: `text`, or `json` (a line
    /// `{"file", "formatted", "diff"}` per file with `--check`).
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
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
                match options.format {
                    Format::Text => eprintln!("error: {message}"),
                    Format::Json => print_json_error(&message, Some(path)),
                }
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
    if let Some(output) = &options.output {
        // `-o FILE` names another file: over its own input is what --in-place is for.
        crate::pipeline::check_outputs(&[path.to_path_buf()], &[("-o", output)]).map_err(
            |failure| match failure {
                crate::pipeline::Failure::Message(message) => message,
                crate::pipeline::Failure::Reported => String::new(),
            },
        )?;
    }
    let source = read_source(path)?;
    let parsed = taskc_lang::parse(&source, own);
    if parsed.has_errors() {
        let shown = taskc_compiler::MAX_DIAGNOSTICS_PER_FILE;
        for diagnostic in parsed.diagnostics.iter().take(shown) {
            match options.format {
                Format::Text => print_text(diagnostic, path, &source),
                Format::Json => print_json(diagnostic, path, &source),
            }
        }
        if parsed.diagnostics.len() > shown {
            eprintln!(
                "note: and {} more diagnostics in {}, not shown",
                parsed.diagnostics.len() - shown,
                path.display()
            );
        }
        eprintln!(
            "error: {} has syntax errors; it was not formatted",
            path.display()
        );
        return Ok(Outcome::Failed);
    }
    let formatted = taskc_lang::format(&parsed.ast, target);
    if options.check {
        return Ok(check(path, &source, &formatted, options.format));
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
/// the file as it is to the file as `fmt` would write it. With `--format json`, every file
/// gets a line `{"file", "formatted", "diff"}` (`diff` null when it is formatted).
fn check(path: &Path, source: &str, formatted: &str, format: Format) -> Outcome {
    let name = path.display().to_string();
    let canonical = formatted == source;
    let diff = (!canonical).then(|| {
        TextDiff::from_lines(source, formatted)
            .unified_diff()
            .context_radius(3)
            .header(&name, &format!("{name} (formatted)"))
            .to_string()
    });
    match format {
        Format::Json => stdout(&format!(
            "{}\n",
            serde_json::json!({ "file": name, "formatted": canonical, "diff": diff })
        )),
        Format::Text => {
            if let Some(diff) = &diff {
                stdout(diff);
                eprintln!("{name} is not formatted; run `taskc fmt --in-place {name}`");
            }
        }
    }
    if canonical {
        Outcome::Done
    } else {
        Outcome::Failed
    }
}

/// A task file through the bounded reader: a regular file of at most 1 MiB of UTF-8.
fn read_source(path: &Path) -> Result<String, String> {
    taskc_runtime::input::read_text(path, taskc_runtime::caps::MAX_TASK_FILE_BYTES)
        .map_err(|error| format!("cannot read {}: {error}", path.display()))
}

/// Writes the formatted text to `destination` (atomically) or to standard output.
fn write_result(destination: Option<&Path>, text: &str) -> Result<(), String> {
    emit(destination, text).map(|_| ())
}
