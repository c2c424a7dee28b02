//! `taskc fmt FILE [--to task|toml] [--check] [-o OUT | --in-place]`

use std::path::PathBuf;
use std::process::ExitCode;

use taskc_lang::Syntax;

use crate::SyntaxArg;
use crate::output::{emit, print_text};

pub struct Options {
    pub file: PathBuf,
    pub to: Option<SyntaxArg>,
    pub check: bool,
    pub output: Option<PathBuf>,
    pub in_place: bool,
}

pub fn run(options: Options) -> Result<ExitCode, String> {
    let path = &options.file;
    let source = std::fs::read_to_string(path)
        .map_err(|error| format!("cannot read {}: {error}", path.display()))?;
    let own = Syntax::from_path(path)
        .ok_or_else(|| format!("{} is neither a `.task` nor a `.toml` file", path.display()))?;
    let target = match options.to {
        Some(SyntaxArg::Task) => Syntax::Dsl,
        Some(SyntaxArg::Toml) => Syntax::Toml,
        None => own,
    };
    if target != own && (options.check || options.in_place) {
        return Err(format!(
            "--to {} writes a different syntax: use it with -o or standard output, not with --check or --in-place",
            target.extension()
        ));
    }
    let parsed = taskc_lang::parse(&source, own);
    if parsed.has_errors() {
        for diagnostic in &parsed.diagnostics {
            print_text(diagnostic, path, &source);
        }
        eprintln!(
            "error: {} has syntax errors; it was not formatted",
            path.display()
        );
        return Ok(ExitCode::from(1));
    }
    let formatted = taskc_lang::format(&parsed.ast, target);
    if options.check {
        if formatted == source {
            return Ok(ExitCode::SUCCESS);
        }
        eprintln!(
            "{} is not formatted; run `taskc fmt --in-place {}`",
            path.display(),
            path.display()
        );
        return Ok(ExitCode::from(1));
    }
    if options.in_place {
        return emit(Some(path), &formatted);
    }
    emit(options.output.as_deref(), &formatted)
}
