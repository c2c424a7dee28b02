//! `taskc check FILE...`

use std::path::PathBuf;
use std::process::ExitCode;

use taskc_compiler::{FsLoader, check_path};

use crate::DiagnosticFormat;
use crate::output::{print_json, print_text, stdout};

pub fn run(files: &[PathBuf], format: DiagnosticFormat) -> Result<ExitCode, String> {
    let mut failed = false;
    for path in files {
        let compilation = match check_path(path, &FsLoader) {
            Ok(compilation) => compilation,
            Err(error) => {
                eprintln!("error: {error}");
                failed = true;
                continue;
            }
        };
        for item in &compilation.diagnostics {
            let file = compilation.file(item.file);
            match format {
                DiagnosticFormat::Text => print_text(&item.diagnostic, &file.path, &file.text),
                DiagnosticFormat::Json => print_json(&item.diagnostic, &file.path, &file.text),
            }
        }
        if compilation.has_errors() {
            failed = true;
        } else if format == DiagnosticFormat::Text {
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
