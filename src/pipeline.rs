//! What `compile`, `train`, `run` and `eval` share: compiling a task with its
//! demonstrations, printing its diagnostics, reading and writing model files.

use std::path::{Path, PathBuf};

use taskc_compiler::{Compilation, FsLoader, Lowered, compile_path};
use taskc_runtime::Coded;
use taskc_runtime::model_file::ModelFile;
use taskc_runtime::skill::Skill;

use crate::output::{Format, print_diagnostics, print_json, print_json_coded, print_text};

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

/// A compiled task and every file it was compiled from (task files and demonstrations),
/// which the command's outputs must not overwrite.
pub struct Compiled {
    pub lowered: Lowered,
    pub inputs: Vec<PathBuf>,
    /// The files compiled, so that a runtime error can be shown in the task file.
    pub compilation: Compilation,
}

impl Compiled {
    /// Prints a runtime error as a diagnostic located on the task-file key it is about
    /// (see `taskc_compiler::lift`), and says that it was reported.
    pub fn fail(&self, error: &dyn Coded, format: Format) -> Failure {
        let lifted = taskc_compiler::lift(error, &self.compilation);
        let file = self.compilation.file(lifted.file);
        match format {
            Format::Text => print_text(&lifted.diagnostic, &file.path, &file.text),
            Format::Json => print_json(&lifted.diagnostic, &file.path, &file.text),
        }
        Failure::Reported
    }

    /// A runtime error about a setting the command line gave (`--solver`, `--horizon`):
    /// printed with its code and the flag, since the task file is not where it was set.
    pub fn fail_flag(&self, error: &dyn Coded, flag: &str, format: Format) -> Failure {
        unlocated(error, &format!("{flag}: "), format)
    }
}

/// A runtime error with its code and no place in a file (the simulator's teacher, or a
/// setting from the command line), as text or as a JSON line.
pub fn unlocated(error: &dyn Coded, prefix: &str, format: Format) -> Failure {
    let message = format!("{prefix}{error}");
    match format {
        Format::Text => eprintln!("error[{}]: {message}", error.code()),
        Format::Json => print_json_coded(Some(error.code()), &message, None),
    }
    Failure::Reported
}

/// Compiles the task at `path` and reads its demonstrations, printing every diagnostic.
pub fn lower(path: &Path, format: Format) -> Result<Compiled, Failure> {
    let compiled =
        compile_path(path, &FsLoader).map_err(|error| Failure::Message(error.to_string()))?;
    let compilation = &compiled.compilation;
    print_diagnostics(compilation, format);
    match compiled.lowered {
        Some(lowered) => {
            let inputs = compilation
                .files
                .iter()
                .map(|file| file.path.clone())
                .chain(
                    lowered
                        .plan
                        .demonstrations
                        .iter()
                        .map(|demo| demo.path.clone()),
                )
                .collect();
            Ok(Compiled {
                lowered,
                inputs,
                compilation: compiled.compilation,
            })
        }
        None if compilation.task.is_none() && !compilation.has_errors() => Err(Failure::Message(
            format!("{} is a library of constants, not a task", path.display()),
        )),
        None => Err(Failure::Reported),
    }
}

/// An output must not be one of the command's inputs (a task file, a demonstration, the
/// model being read), nor another of its outputs: writing it would destroy what the
/// command reads, or one output would silently replace the other. A character device
/// (`/dev/null`) may take several outputs.
pub fn check_outputs(inputs: &[PathBuf], outputs: &[(&str, &Path)]) -> Result<(), Failure> {
    for (index, (flag, output)) in outputs.iter().enumerate() {
        let identity = FileIdentity::of(output);
        if identity == FileIdentity::Device {
            continue;
        }
        if let Some(input) = inputs
            .iter()
            .find(|input| FileIdentity::of(input) == identity)
        {
            return Err(format!(
                "{flag} {} would overwrite {}, which this command reads: choose another path",
                output.display(),
                input.display()
            )
            .into());
        }
        if let Some((other, _)) = outputs[..index]
            .iter()
            .find(|(_, earlier)| FileIdentity::of(earlier) == identity)
        {
            return Err(format!(
                "{other} and {flag} both name {}: give each output its own path",
                output.display()
            )
            .into());
        }
    }
    Ok(())
}

/// What makes two paths the same output.
#[derive(Debug, PartialEq, Eq)]
enum FileIdentity {
    StandardOutput,
    /// A character device, which any number of outputs may share.
    Device,
    /// An existing file (through its links), by device and inode.
    Existing(u64, u64),
    /// A file not yet written, by its absolute path.
    Planned(PathBuf),
}

impl FileIdentity {
    fn of(path: &Path) -> FileIdentity {
        if taskc_runtime::output::is_stdout(path) {
            return FileIdentity::StandardOutput;
        }
        match std::fs::metadata(path) {
            Ok(metadata) => Self::existing(&metadata),
            Err(_) => FileIdentity::Planned(planned_path(path)),
        }
    }

    #[cfg(unix)]
    fn existing(metadata: &std::fs::Metadata) -> FileIdentity {
        use std::os::unix::fs::{FileTypeExt, MetadataExt};
        if metadata.file_type().is_char_device() {
            FileIdentity::Device
        } else {
            FileIdentity::Existing(metadata.dev(), metadata.ino())
        }
    }

    #[cfg(not(unix))]
    fn existing(_: &std::fs::Metadata) -> FileIdentity {
        FileIdentity::Device
    }
}

/// The absolute path a missing file would have: its folder made canonical, then its name.
fn planned_path(path: &Path) -> PathBuf {
    let target = taskc_runtime::output::final_target(path).unwrap_or_else(|_| path.to_path_buf());
    let folder = match target.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let folder = std::fs::canonicalize(&folder).unwrap_or(folder);
    match target.file_name() {
        Some(name) => folder.join(name),
        None => folder,
    }
}

/// `valve.model.json` for `tasks/valve.task`: in the current folder.
pub fn default_model_path(task: &Path) -> PathBuf {
    let stem = task
        .file_stem()
        .map_or("task".into(), |stem| stem.to_string_lossy().to_string());
    PathBuf::from(format!("{stem}.model.json"))
}

/// Reads a model file and checks it against the task.
pub fn read_model(path: &Path, lowered: &Lowered) -> Result<Skill, Failure> {
    let text = taskc_runtime::input::read_text(path, taskc_runtime::caps::MAX_MODEL_FILE_BYTES)
        .map_err(|error| {
            format!(
                "cannot read the model {}: {error} (train one with `taskc train`)",
                path.display()
            )
        })?;
    check_model_text(&text, lowered)
        .map_err(|error| Failure::Message(format!("{}: {error}", path.display())))
}

/// The skill a model file's text describes, after every check of the file against the
/// task: the one check that `run` and `eval` apply to what they read and `train` to what it
/// writes.
pub fn check_model_text(
    text: &str,
    lowered: &Lowered,
) -> Result<Skill, taskc_runtime::model_file::ModelFileError> {
    ModelFile::read(
        text,
        &lowered.plan.spec.task,
        &lowered.program.spec.layout,
        &lowered.plan.spec.frame_names(),
    )
}
