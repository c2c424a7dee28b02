//! The files of one compilation: the task file and the files it uses, read through a
//! [`Loader`] so that tests can compile from memory.

use std::io;
use std::path::{Component, Path, PathBuf};

use taskc_lang::{Diagnostic, Parsed, Syntax};

/// Task files larger than this are refused before they are read: no hand-written task is
/// anywhere near it, and it keeps a wrong path (a log file, a dataset) from being loaded.
pub const MAX_TASK_FILE_BYTES: u64 = 1 << 20;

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
    fn read(&self, path: &Path) -> io::Result<String>;
}

/// Reads from the file system, refusing files over [`MAX_TASK_FILE_BYTES`].
pub struct FsLoader;

impl Loader for FsLoader {
    fn read(&self, path: &Path) -> io::Result<String> {
        let size = std::fs::metadata(path)?.len();
        if size > MAX_TASK_FILE_BYTES {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "it is {size} bytes, more than the {MAX_TASK_FILE_BYTES} a task file may have"
                ),
            ));
        }
        let bytes = std::fs::read(path)?;
        String::from_utf8(bytes)
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidData, "it is not UTF-8 text"))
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
    fn read(&self, path: &Path) -> io::Result<String> {
        let path = normalize_path(path);
        self.files
            .iter()
            .find(|(candidate, _)| *candidate == path)
            .map(|(_, text)| text.clone())
            .ok_or_else(|| io::Error::new(io::ErrorKind::NotFound, "no such file"))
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

/// An I/O error in words, without the operating system's error number.
pub fn describe_io_error(error: &io::Error) -> String {
    match error.kind() {
        io::ErrorKind::NotFound => "there is no such file".to_string(),
        io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        io::ErrorKind::IsADirectory => "it is a directory".to_string(),
        _ => {
            let text = error.to_string();
            match text.find(" (os error") {
                Some(cut) => text[..cut].to_string(),
                None => text,
            }
        }
    }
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
