//! Reading input files through one bounded reader.
//!
//! Every file taskc reads (task files, demonstrations, model files, frames and start
//! files) comes through [`read_text`]. The size cap is enforced on the bytes actually read,
//! not on the length the file system reports, because a device such as `/dev/zero`
//! reports a length of 0 and never ends. Only regular files are read: a FIFO would block
//! until some other process writes to it, and a device is never a task's data, so both are
//! refused before they are opened for reading.

use std::fmt;
use std::io::{self, Read};
use std::path::Path;

/// Why an input file could not be read. The text says it in words, without the operating
/// system's error number; the caller adds which file it is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InputError {
    NotFound,
    PermissionDenied,
    IsDirectory,
    /// A FIFO, a device or a socket: `kind` names it.
    NotRegular {
        kind: &'static str,
    },
    /// More than `cap` bytes.
    TooLarge {
        cap: u64,
    },
    NotUtf8,
    Other(String),
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputError::NotFound => write!(f, "there is no such file"),
            InputError::PermissionDenied => write!(f, "permission denied"),
            InputError::IsDirectory => write!(f, "it is a directory"),
            InputError::NotRegular { kind } => {
                write!(f, "it is {kind}, not a regular file")
            }
            InputError::TooLarge { cap } => write!(f, "it holds more than {cap} bytes"),
            InputError::NotUtf8 => write!(f, "it is not UTF-8 text"),
            InputError::Other(reason) => write!(f, "{reason}"),
        }
    }
}

impl std::error::Error for InputError {}

impl From<io::Error> for InputError {
    fn from(error: io::Error) -> InputError {
        match error.kind() {
            io::ErrorKind::NotFound => InputError::NotFound,
            io::ErrorKind::PermissionDenied => InputError::PermissionDenied,
            io::ErrorKind::IsADirectory => InputError::IsDirectory,
            _ => InputError::Other(without_error_number(&error)),
        }
    }
}

/// An I/O error's text without the ` (os error N)` suffix.
pub fn without_error_number(error: &io::Error) -> String {
    let text = error.to_string();
    match text.find(" (os error") {
        Some(cut) => text[..cut].to_string(),
        None => text,
    }
}

/// The kind of a file that is not regular, in words; `None` for a regular file.
pub fn irregular_kind(file_type: &std::fs::FileType) -> Option<&'static str> {
    if file_type.is_file() {
        return None;
    }
    if file_type.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if file_type.is_char_device() {
            return Some("a character device");
        }
        if file_type.is_block_device() {
            return Some("a block device");
        }
        if file_type.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// The bytes of the regular file at `path`, at most `cap` of them.
pub fn read_bytes(path: &Path, cap: u64) -> Result<Vec<u8>, InputError> {
    // The path is looked at before it is opened, so that opening a FIFO (which would wait
    // for a writer) never happens; the opened file is looked at again in case the path
    // changed in between.
    check_regular(&std::fs::metadata(path)?)?;
    let file = open_without_blocking(path)?;
    check_regular(&file.metadata()?)?;
    let mut bytes = Vec::new();
    file.take(cap.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(InputError::TooLarge { cap });
    }
    Ok(bytes)
}

/// The text of the regular file at `path`, at most `cap` bytes of UTF-8.
pub fn read_text(path: &Path, cap: u64) -> Result<String, InputError> {
    String::from_utf8(read_bytes(path, cap)?).map_err(|_| InputError::NotUtf8)
}

fn check_regular(metadata: &std::fs::Metadata) -> Result<(), InputError> {
    match irregular_kind(&metadata.file_type()) {
        None => Ok(()),
        Some("a directory") => Err(InputError::IsDirectory),
        Some(kind) => Err(InputError::NotRegular { kind }),
    }
}

#[cfg(unix)]
fn open_without_blocking(path: &Path) -> io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    // O_NONBLOCK makes opening a FIFO return at once; on a regular file it changes nothing.
    std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(rustix::fs::OFlags::NONBLOCK.bits() as i32)
        .open(path)
}

#[cfg(not(unix))]
fn open_without_blocking(path: &Path) -> io::Result<std::fs::File> {
    std::fs::File::open(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_file_up_to_the_cap_and_refuses_one_byte_more() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        std::fs::write(&path, "12345").unwrap();
        assert_eq!(read_text(&path, 5).unwrap(), "12345");
        assert_eq!(read_text(&path, 4), Err(InputError::TooLarge { cap: 4 }));
        assert_eq!(
            read_text(&dir.path().join("none"), 9),
            Err(InputError::NotFound)
        );
        assert_eq!(read_text(dir.path(), 9), Err(InputError::IsDirectory));
        std::fs::write(&path, [0xff, 0xfe]).unwrap();
        assert_eq!(read_text(&path, 9), Err(InputError::NotUtf8));
    }

    #[cfg(unix)]
    #[test]
    fn devices_and_fifos_are_refused_without_blocking() {
        let error = read_text(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert_eq!(
            error,
            InputError::NotRegular {
                kind: "a character device"
            }
        );
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        rustix::fs::mkfifoat(
            rustix::fs::CWD,
            &fifo,
            rustix::fs::Mode::from_raw_mode(0o600),
        )
        .unwrap();
        // Nobody writes to the FIFO: a reader that opened it would wait forever.
        let error = read_text(&fifo, 1 << 20).unwrap_err();
        assert_eq!(
            error.to_string(),
            "it is a FIFO (named pipe), not a regular file"
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_to_a_file_is_read_and_a_dangling_one_is_not_found() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("target.txt");
        std::fs::write(&target, "x").unwrap();
        let link = dir.path().join("link.txt");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        assert_eq!(read_text(&link, 9).unwrap(), "x");
        let dangling = dir.path().join("dangling.txt");
        std::os::unix::fs::symlink(dir.path().join("gone"), &dangling).unwrap();
        assert_eq!(read_text(&dangling, 9), Err(InputError::NotFound));
    }
}
