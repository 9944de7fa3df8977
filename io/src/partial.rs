//! Files that appear whole or not at all. A bag's storage files and CSVs are written as
//! `NAME.partial` beside their path and renamed when complete (rosbag2 and `eots bag recover`
//! know the name: a killed recorder's file says what it is); small files (reports, configs,
//! metadata) go through a temporary file of `tempfile` in the same folder.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::WriteError;

/// `dir/name.partial` beside `path`: same file system, so the final rename is atomic.
pub(crate) fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes `bytes` to `path`: into a temporary file beside it first, synced, then renamed over
/// it, so `path` never holds a part of them; on error nothing is left (the error keeps the OS
/// reason, e.g. "No space left on device").
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let io = |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    // Dropped on any error before `persist`: the temporary file is removed with it.
    let mut file = tempfile::Builder::new()
        .prefix(".")
        .suffix(".partial")
        .tempfile_in(dir)
        .map_err(io)?;
    file.write_all(bytes).map_err(io)?;
    file.as_file().sync_all().map_err(io)?;
    file.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}
