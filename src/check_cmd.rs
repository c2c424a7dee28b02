//! `taskc check FILE... [--format text|json]`

use std::path::PathBuf;
use std::process::ExitCode;

use taskc_compiler::{FsLoader, check_path};

use crate::output::{Format, print_diagnostics, print_json_error, stdout};

pub fn run(files: &[PathBuf], format: Format) -> Result<ExitCode, String> {
    let mut failed = false;
    for path in files {
        let compilation = match check_path(path, &FsLoader) {
            Ok(compilation) => compilation,
            Err(error) => {
                match format {
                    Format::Text => eprintln!("error: {error}"),
                    Format::Json => print_json_error(&error.to_string(), Some(path)),
                }
                failed = true;
                continue;
            }
        };
        print_diagnostics(&compilation, format);
        if compilation.has_errors() {
            failed = true;
        } else if format == Format::Text {
            stdout(&format!("ok {}{}\n", path.display(), summary(&compilation)));
        }
    }
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// `: task valve, D = 14, 2 frames, K = 7`, or nothing for a library.
fn summary(compilation: &taskc_compiler::Compilation) -> String {
    match &compilation.task {
        Some(task) => format!(
            ": task {}, D = {}, {} frame{}, K = {}",
            task.name,
            task.dimension(),
            task.frames.len(),
            if task.frames.len() == 1 { "" } else { "s" },
            task.model.k
        ),
        None => " (library)".to_string(),
    }
}
