//! Choosing the reader: a directory with `metadata.yaml` is a rosbag2 bag; a file is known by
//! its magic bytes (names lie, magic does not), and only a text file needs its `.csv` extension.

use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::{InputFormat, ReadError, ReadErrorKind};

pub(crate) const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
pub(crate) const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";
pub(crate) const ULOG_MAGIC: &[u8] = b"ULog\x01\x12\x35";

/// The format of the log at `path`, or why it cannot be read.
pub fn detect_format(path: &Path) -> Result<InputFormat, ReadError> {
    let meta = fs::metadata(path).map_err(|err| io_error(path, err))?;
    if meta.is_dir() {
        if path.join("metadata.yaml").is_file() {
            return Ok(InputFormat::Rosbag2Dir);
        }
        return Err(ReadError::new(
            path,
            ReadErrorKind::NotABagDirectory {
                bag_files: storage_like_files(path),
            },
        ));
    }
    if path.file_name().is_some_and(|name| name == "metadata.yaml") {
        return Ok(InputFormat::Rosbag2Dir);
    }
    if meta.len() == 0 {
        return Err(ReadError::new(path, ReadErrorKind::Empty));
    }
    let mut head = Vec::with_capacity(16);
    fs::File::open(path)
        .and_then(|file| file.take(16).read_to_end(&mut head))
        .map_err(|err| io_error(path, err))?;
    by_magic(path, &head)
}

/// The format of one file's bytes in memory, `name` standing for its path.
pub(crate) fn detect_bytes(name: &Path, bytes: &[u8]) -> Result<InputFormat, ReadError> {
    if bytes.is_empty() {
        return Err(ReadError::new(name, ReadErrorKind::Empty));
    }
    by_magic(name, bytes)
}

/// Known by the magic at the start of `head`; a text file by its `.csv` extension.
fn by_magic(path: &Path, head: &[u8]) -> Result<InputFormat, ReadError> {
    if head.starts_with(MCAP_MAGIC) {
        Ok(InputFormat::Mcap)
    } else if head.starts_with(SQLITE_MAGIC) {
        Ok(InputFormat::Sqlite3)
    } else if head.starts_with(ULOG_MAGIC) {
        Ok(InputFormat::Ulog)
    } else if path
        .extension()
        .is_some_and(|ext| ext.eq_ignore_ascii_case("csv"))
    {
        Ok(InputFormat::EurocCsv)
    } else {
        Err(ReadError::new(path, ReadErrorKind::UnknownFormat))
    }
}

/// The bag directory of a [`InputFormat::Rosbag2Dir`] path (the path itself, or the folder of a
/// `metadata.yaml` given directly).
pub(crate) fn bag_dir(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.to_path_buf()
    } else {
        match path.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }
}

pub(crate) fn io_error(path: &Path, err: std::io::Error) -> ReadError {
    let kind = if err.kind() == std::io::ErrorKind::NotFound {
        ReadErrorKind::NotFound
    } else {
        ReadErrorKind::Io(err)
    };
    ReadError::new(path, kind)
}

/// `.mcap`/`.db3` files in a directory without metadata.yaml, to suggest reading one directly.
fn storage_like_files(dir: &Path) -> Vec<String> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|p| {
            p.extension()
                .is_some_and(|ext| ext == "mcap" || ext == "db3")
        })
        .map(|p| p.display().to_string())
        .collect();
    names.sort();
    names.truncate(5);
    names
}
