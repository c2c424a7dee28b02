//! The files of one compilation: the task file and the files it uses, read through a
//! [`Loader`] so that tests can compile from memory.

use std::path::{Component, Path, PathBuf};

use taskc_lang::{Diagnostic, Parsed, Syntax};
pub use taskc_runtime::input::InputError;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FileId(pub usize);

#[derive(Clone, Debug)]
pub struct SourceFile {
    pub path: PathBuf,
    pub text: String,
    /// `None` for a demonstration file, which is read only to show where its data is wrong.
    pub syntax: Option<Syntax>,
}

/// Reads task files.
pub trait Loader {
    fn read(&self, path: &Path) -> Result<String, InputError>;
}

/// Reads from the file system through the bounded reader, refusing files over
/// [`MAX_TASK_FILE_BYTES`] and anything that is not a regular file.
pub struct FsLoader;

impl Loader for FsLoader {
    fn read(&self, path: &Path) -> Result<String, InputError> {
        taskc_runtime::input::read_text(path, taskc_runtime::caps::MAX_TASK_FILE_BYTES)
    }
}

/// In-memory files, for tests and tools.
#[derive(Default)]
pub struct MemoryLoader {
    pub files: Vec<(PathBuf, String)>,
}

impl MemoryLoader {
    pub fn with(mut self, path: impl Into<PathBuf>, text: impl Into<String>) -> MemoryLoader {
        self.files.push((normalize_path(&path.into()), text.into()));
        self
    }
}

impl Loader for MemoryLoader {
    fn read(&self, path: &Path) -> Result<String, InputError> {
        let path = normalize_path(path);
        self.files
            .iter()
            .find(|(candidate, _)| *candidate == path)
            .map(|(_, text)| text.clone())
            .ok_or(InputError::NotFound)
    }
}

/// A diagnostic with the file it is about.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileDiagnostic {
    pub file: FileId,
    pub diagnostic: Diagnostic,
}

/// The file `relative` names, seen from the file at `base`.
pub fn resolve_relative(base: &Path, relative: &str) -> PathBuf {
    let dir = base.parent().unwrap_or(Path::new(""));
    normalize_path(&dir.join(relative))
}

/// Removes `.` and resolves `..` lexically, so one file has one name however it is reached.
pub fn normalize_path(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for component in path.components() {
        match component {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// The syntax of a path, defaulting to the DSL for unknown extensions.
pub fn syntax_of(path: &Path) -> Syntax {
    Syntax::from_path(path).unwrap_or(Syntax::Dsl)
}

/// Parses a loaded file.
pub fn parse_file(file: &SourceFile) -> Parsed {
    taskc_lang::parse(&file.text, file.syntax.unwrap_or(Syntax::Dsl))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_resolve_lexically() {
        assert_eq!(
            resolve_relative(
                Path::new("tasks/valve.task"),
                "robots/../robots/baxter.task"
            ),
            PathBuf::from("tasks/robots/baxter.task")
        );
        assert_eq!(
            resolve_relative(Path::new("tasks/valve.task"), "../data/x.csv"),
            PathBuf::from("data/x.csv")
        );
    }
}
