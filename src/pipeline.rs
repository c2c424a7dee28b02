//! What `compile`, `train`, `run` and `eval` share: compiling a task with its
//! demonstrations, printing its diagnostics, reading and writing model files.

use std::path::{Path, PathBuf};

use taskc_compiler::{FsLoader, Lowered, compile_path};
use taskc_runtime::model_file::ModelFile;
use taskc_runtime::skill::Skill;

use crate::output::print_text;

/// Why a command stops: diagnostics already printed, or a message still to print.
pub enum Failure {
    Reported,
    Message(String),
}

impl From<String> for Failure {
    fn from(message: String) -> Failure {
        Failure::Message(message)
    }
}

/// Compiles the task at `path` and reads its demonstrations, printing every diagnostic.
pub fn lower(path: &Path) -> Result<Lowered, Failure> {
    let compiled =
        compile_path(path, &FsLoader).map_err(|error| Failure::Message(error.to_string()))?;
    let compilation = &compiled.compilation;
    for item in &compilation.diagnostics {
        let file = compilation.file(item.file);
        print_text(&item.diagnostic, &file.path, &file.text);
    }
    match compiled.lowered {
        Some(lowered) => Ok(lowered),
        None if compilation.task.is_none() && !compilation.has_errors() => Err(Failure::Message(
            format!("{} is a library of constants, not a task", path.display()),
        )),
        None => Err(Failure::Reported),
    }
}

/// `valve.model.json` for `tasks/valve.task`: in the current folder.
pub fn default_model_path(task: &Path) -> PathBuf {
    let stem = task
        .file_stem()
        .map_or("task".into(), |stem| stem.to_string_lossy().to_string());
    PathBuf::from(format!("{stem}.model.json"))
}

pub fn frame_names(lowered: &Lowered) -> Vec<String> {
    lowered
        .plan
        .frames
        .iter()
        .map(|frame| frame.name.clone())
        .collect()
}

/// Reads a model file and checks it against the task.
pub fn read_model(path: &Path, lowered: &Lowered) -> Result<Skill, Failure> {
    let text = std::fs::read_to_string(path).map_err(|error| {
        let reason = taskc_compiler::source::describe_io_error(&error);
        format!(
            "cannot read the model {}: {reason} (train one with `taskc train`)",
            path.display()
        )
    })?;
    let describe =
        |error: taskc_runtime::model_file::ModelFileError| format!("{}: {error}", path.display());
    let file = ModelFile::from_json(&text).map_err(describe)?;
    file.check_against(&lowered.program.layout, &frame_names(lowered))
        .map_err(describe)?;
    Ok(file.to_skill().map_err(describe)?)
}
