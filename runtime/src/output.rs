//! Writing output files: the one way every writer of taskc puts bytes somewhere.
//!
//! What happens depends on what the destination is:
//! - a regular file, or a path that does not exist yet: the bytes go to a temporary file in
//!   the same folder, are flushed to disk, and the temporary file is renamed over the
//!   destination, so a reader never sees half a file and a failed or killed write leaves
//!   the old file;
//! - a symbolic link: its final target is written that way, and the link stays a link;
//! - a FIFO or a character device (`/dev/null`, a serial port): the bytes are written
//!   straight into it, since renaming over it would replace the device with a file; write
//!   errors such as "no space left on device" are reported;
//! - `-`: standard output;
//! - a directory, a block device or a socket: an error.
//!
//! Temporary files are named `.NAME.taskc-PID-XXXXXX.tmp`. They are removed on every error
//! path; one left behind by a process that was killed is removed by the next write to the
//! same destination, once its process no longer runs.
//!
//! A folder of outputs ([`write_folder`], for `taskc sim demos -o DIR`) is written whole to
//! a fresh sibling folder and swapped in at once, so a kill leaves the old set of files or
//! the new one, never a mix.

use std::fmt;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use crate::input::{irregular_kind, without_error_number};

/// Why an output could not be written, in words.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputError {
    pub path: PathBuf,
    pub reason: String,
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot write {}: {}", self.path.display(), self.reason)
    }
}

impl std::error::Error for OutputError {}

fn failed(path: &Path, reason: impl Into<String>) -> OutputError {
    OutputError {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

fn io_failed(path: &Path, error: &io::Error) -> OutputError {
    let reason = match error.kind() {
        io::ErrorKind::NotFound => "its folder does not exist".to_string(),
        io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        _ => without_error_number(error),
    };
    failed(path, reason)
}

/// Whether `path` means standard output.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Writes `bytes` to `path` as the module documentation says.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    if is_stdout(path) {
        return write_stdout(bytes)
            .map_err(|error| io_failed(Path::new("standard output"), &error));
    }
    let target = final_target(path)?;
    match std::fs::metadata(&target) {
        Err(error) if error.kind() == io::ErrorKind::NotFound => write_atomic(&target, bytes),
        Err(error) => Err(io_failed(path, &error)),
        Ok(metadata) => match irregular_kind(&metadata.file_type()) {
            None => write_atomic(&target, bytes),
            Some(kind) if writes_through(kind) => write_through(&target, bytes),
            Some(kind) => Err(failed(
                path,
                format!("it is {kind}; write to a file, a FIFO, a character device or `-`"),
            )),
        },
    }
}

fn writes_through(kind: &str) -> bool {
    matches!(kind, "a FIFO (named pipe)" | "a character device")
}

/// Standard output; a reader that went away (`taskc run -o - | head`) is not an error.
fn write_stdout(bytes: &[u8]) -> io::Result<()> {
    let mut handle = io::stdout().lock();
    match handle.write_all(bytes).and_then(|()| handle.flush()) {
        Err(error) if error.kind() == io::ErrorKind::BrokenPipe => Ok(()),
        other => other,
    }
}

/// The path a write to `path` lands on: `path` itself, or the end of its chain of links.
pub fn final_target(path: &Path) -> Result<PathBuf, OutputError> {
    // Links are followed by hand, not by `canonicalize`, because the last one may point to
    // a file that does not exist yet, which is then created.
    let mut current = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&current) {
            Ok(metadata) if metadata.file_type().is_symlink() => {
                let link = std::fs::read_link(&current).map_err(|e| io_failed(path, &e))?;
                current = match current.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            _ => return Ok(current),
        }
    }
    Err(failed(path, "it is a chain of more than 40 symbolic links"))
}

/// Straight into a FIFO or a device, without truncating or replacing it.
fn write_through(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|error| io_failed(path, &error))?;
    file.write_all(bytes)
        .and_then(|()| file.flush())
        .map_err(|error| io_failed(path, &error))
}

/// The temporary-file prefix of a destination: `.NAME.taskc-`.
fn temporary_prefix(name: &str) -> String {
    format!(".{name}.taskc-")
}

fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let dir = parent_of(path);
    let Some(name) = path
        .file_name()
        .map(|name| name.to_string_lossy().to_string())
    else {
        return Err(failed(path, "it names no file"));
    };
    remove_stale(dir, &temporary_prefix(&name));
    let io = |error: io::Error| io_failed(path, &error);
    // The temporary file deletes itself when dropped, which covers every error path below.
    let mut file = tempfile::Builder::new()
        .prefix(&format!(
            "{}{}-",
            temporary_prefix(&name),
            std::process::id()
        ))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(io)?;
    file.write_all(bytes).map_err(io)?;
    // A temporary file is private (0600); the result should have the permissions of the
    // file it replaces, or those of an ordinary new file.
    let permissions = match std::fs::metadata(path) {
        Ok(existing) => existing.permissions(),
        Err(_) => ordinary_permissions(file.as_file()).map_err(io)?,
    };
    file.as_file().set_permissions(permissions).map_err(io)?;
    file.as_file().sync_all().map_err(io)?;
    file.persist(path).map_err(|error| io(error.error))?;
    Ok(())
}

#[cfg(unix)]
fn ordinary_permissions(_: &std::fs::File) -> io::Result<std::fs::Permissions> {
    use std::os::unix::fs::PermissionsExt;
    Ok(std::fs::Permissions::from_mode(0o644))
}

#[cfg(not(unix))]
fn ordinary_permissions(file: &std::fs::File) -> io::Result<std::fs::Permissions> {
    Ok(file.metadata()?.permissions())
}

/// Removes temporaries `PREFIX<pid>-XXXXXX.tmp` (files) or `PREFIX<pid>-XXXXXX` (folders)
/// in `dir` whose process no longer runs: they were left by a write that was killed.
fn remove_stale(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.filter_map(Result::ok) {
        let name = entry.file_name().to_string_lossy().to_string();
        let Some(pid) = name
            .strip_prefix(prefix)
            .and_then(|rest| rest.split('-').next())
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        if process_runs(pid) {
            continue;
        }
        let path = entry.path();
        let _ = match entry.file_type() {
            Ok(kind) if kind.is_dir() => std::fs::remove_dir_all(&path),
            _ => std::fs::remove_file(&path),
        };
    }
}

#[cfg(unix)]
fn process_runs(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let Some(pid) = i32::try_from(pid)
        .ok()
        .and_then(rustix::process::Pid::from_raw)
    else {
        return false;
    };
    // Permission denied means the process exists but belongs to someone else.
    match rustix::process::test_kill_process(pid) {
        Ok(()) => true,
        Err(error) => error == rustix::io::Errno::PERM,
    }
}

#[cfg(not(unix))]
fn process_runs(_: u32) -> bool {
    // Without a way to ask, a temporary is assumed to belong to a running process.
    true
}

/// Writes `files` (names and contents) as the folder `dir`, replacing the set of files a
/// previous run wrote there at once. `ours` says which names of the old folder belong to
/// the set being replaced (`demo_7.csv` for demonstrations); every other file of the old
/// folder (a README, a license) is carried over into the new one. A folder inside it is an
/// error, since it could not be carried over in one step.
pub fn write_folder(
    dir: &Path,
    files: &[(String, Vec<u8>)],
    ours: &dyn Fn(&str) -> bool,
) -> Result<(), OutputError> {
    let dir = final_target(dir)?;
    let existing = match std::fs::metadata(&dir) {
        Ok(metadata) if metadata.is_dir() => true,
        Ok(metadata) => {
            let kind = irregular_kind(&metadata.file_type()).unwrap_or("a file");
            return Err(failed(&dir, format!("it is {kind}, not a folder")));
        }
        Err(error) if error.kind() == io::ErrorKind::NotFound => false,
        Err(error) => return Err(io_failed(&dir, &error)),
    };
    let parent = parent_of(&dir);
    let Some(name) = dir
        .file_name()
        .map(|name| name.to_string_lossy().to_string())
    else {
        return Err(failed(&dir, "it names no folder"));
    };
    std::fs::create_dir_all(parent).map_err(|error| io_failed(&dir, &error))?;
    remove_stale(parent, &temporary_prefix(&name));
    let fresh = tempfile::Builder::new()
        .prefix(&format!(
            "{}{}-",
            temporary_prefix(&name),
            std::process::id()
        ))
        .tempdir_in(parent)
        .map_err(|error| io_failed(&dir, &error))?;
    if existing {
        carry_over(&dir, fresh.path(), ours)?;
    }
    for (file, bytes) in files {
        write_new(&fresh.path().join(file), bytes)
            .map_err(|error| io_failed(&dir.join(file), &error))?;
    }
    let fresh = fresh.keep();
    let swapped = if existing {
        swap(&fresh, &dir)
    } else {
        std::fs::rename(&fresh, &dir)
    };
    if let Err(error) = swapped {
        let _ = std::fs::remove_dir_all(&fresh);
        return Err(io_failed(&dir, &error));
    }
    // After the swap the old folder sits at the fresh folder's name.
    let _ = std::fs::remove_dir_all(&fresh);
    Ok(())
}

/// Every file of `old` that is not `ours`, into `new`: hard-linked where the file system
/// allows it, else copied.
fn carry_over(old: &Path, new: &Path, ours: &dyn Fn(&str) -> bool) -> Result<(), OutputError> {
    let entries = std::fs::read_dir(old).map_err(|error| io_failed(old, &error))?;
    for entry in entries {
        let entry = entry.map_err(|error| io_failed(old, &error))?;
        let name = entry.file_name().to_string_lossy().to_string();
        let path = entry.path();
        let kind = entry
            .file_type()
            .map_err(|error| io_failed(&path, &error))?;
        if kind.is_dir() {
            return Err(failed(
                old,
                format!(
                    "it holds the folder `{name}`, which taskc would have to move; write into a folder of its own"
                ),
            ));
        }
        if ours(&name) && kind.is_file() {
            continue;
        }
        let target = new.join(entry.file_name());
        if std::fs::hard_link(&path, &target).is_err() {
            std::fs::copy(&path, &target).map_err(|error| io_failed(&path, &error))?;
        }
    }
    Ok(())
}

/// A new file, flushed to disk.
fn write_new(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)?;
    file.write_all(bytes)?;
    file.sync_all()
}

/// Exchanges two folders in one step where the system can (Linux), else in two renames.
fn swap(fresh: &Path, dir: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        match renameat_with(CWD, fresh, CWD, dir, RenameFlags::EXCHANGE) {
            Ok(()) => return Ok(()),
            // Some file systems do not support the exchange: fall back to two renames.
            Err(error)
                if error == rustix::io::Errno::INVAL || error == rustix::io::Errno::NOSYS => {}
            Err(error) => return Err(error.into()),
        }
    }
    // Without an exchange, the old folder moves aside first; a kill between the two renames
    // leaves it beside the destination under the temporary name.
    let aside = fresh.with_extension("old");
    std::fs::rename(dir, &aside)?;
    if let Err(error) = std::fs::rename(fresh, dir) {
        let _ = std::fs::rename(&aside, dir);
        return Err(error);
    }
    std::fs::rename(&aside, fresh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn replaces_the_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.json");
        write(&path, b"first").unwrap();
        write(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert_eq!(names(dir.path()), ["model.json"]);
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.json");
        write(&path, b"good").unwrap();
        let blocked = dir.path().join("blocked");
        std::fs::create_dir(&blocked).unwrap();
        let error = write(&blocked, b"new").unwrap_err();
        assert!(error.reason.contains("directory"), "{error}");
        assert_eq!(std::fs::read(&path).unwrap(), b"good");
        assert_eq!(names(dir.path()), ["blocked", "model.json"]);
        let missing = write(&dir.path().join("no/such/folder.json"), b"x").unwrap_err();
        assert_eq!(missing.reason, "its folder does not exist");
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        // No process has this number (Linux caps them far below), so its file is stale.
        let stale = dir.path().join(".m.json.taskc-2000000000-abc.tmp");
        std::fs::write(&stale, b"half").unwrap();
        let live = dir
            .path()
            .join(format!(".m.json.taskc-{}-abc.tmp", std::process::id()));
        std::fs::write(&live, b"mine").unwrap();
        write(&dir.path().join("m.json"), b"whole").unwrap();
        assert!(!stale.exists());
        assert!(live.exists(), "a running process's temporary is left alone");
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_stays_and_its_target_gets_the_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("real.json");
        std::fs::write(&target, b"old").unwrap();
        let link = dir.path().join("link.json");
        std::os::unix::fs::symlink("real.json", &link).unwrap();
        write(&link, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        // A link to a file not yet written creates the file.
        let dangling = dir.path().join("later.json");
        std::os::unix::fs::symlink("created.json", &dangling).unwrap();
        write(&dangling, b"made").unwrap();
        assert_eq!(
            std::fs::read(dir.path().join("created.json")).unwrap(),
            b"made"
        );
    }

    #[cfg(unix)]
    #[test]
    fn devices_are_written_through_and_their_errors_reported() {
        use std::os::unix::fs::FileTypeExt;
        write(Path::new("/dev/null"), b"gone").unwrap();
        let kind = std::fs::symlink_metadata("/dev/null").unwrap().file_type();
        assert!(kind.is_char_device(), "/dev/null is still a device");
        if Path::new("/dev/full").exists() {
            let error = write(Path::new("/dev/full"), b"full").unwrap_err();
            assert!(error.reason.contains("No space left"), "{error}");
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_with_a_reader_receives_the_bytes_and_stays_a_fifo() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        rustix::fs::mkfifoat(
            rustix::fs::CWD,
            &fifo,
            rustix::fs::Mode::from_raw_mode(0o600),
        )
        .unwrap();
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(fifo).unwrap())
        };
        write(&fifo, b"through the pipe").unwrap();
        assert_eq!(reader.join().unwrap(), b"through the pipe");
        assert!(
            std::fs::symlink_metadata(&fifo)
                .unwrap()
                .file_type()
                .is_fifo()
        );
    }

    #[test]
    fn a_folder_is_swapped_whole_and_keeps_other_files() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("demos");
        let ours = |name: &str| name.starts_with("demo_");
        let set = |count: usize, text: &str| -> Vec<(String, Vec<u8>)> {
            (1..=count)
                .map(|i| (format!("demo_{i}.csv"), text.as_bytes().to_vec()))
                .collect()
        };
        write_folder(&dir, &set(3, "old"), &ours).unwrap();
        std::fs::write(dir.join("README.md"), "notes").unwrap();
        write_folder(&dir, &set(2, "new"), &ours).unwrap();
        assert_eq!(names(&dir), ["README.md", "demo_1.csv", "demo_2.csv"]);
        assert_eq!(
            std::fs::read_to_string(dir.join("demo_2.csv")).unwrap(),
            "new"
        );
        assert_eq!(
            std::fs::read_to_string(dir.join("README.md")).unwrap(),
            "notes"
        );
        assert_eq!(names(root.path()), ["demos"], "no temporary folder is left");
        std::fs::create_dir(dir.join("nested")).unwrap();
        let error = write_folder(&dir, &set(1, "x"), &ours).unwrap_err();
        assert!(error.reason.contains("nested"), "{error}");
        assert_eq!(
            std::fs::read_to_string(dir.join("demo_2.csv")).unwrap(),
            "new"
        );
        assert_eq!(names(root.path()), ["demos"]);
    }
}
