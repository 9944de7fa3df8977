//! Opens a storage file by its kind: the one place that knows every [`StorageReader`]
//! implementation (kept out of `storage`, which the implementations themselves import).

use std::path::Path;

use crate::mcap_storage::McapStorage;
use crate::sqlite_storage::SqliteStorage;
use crate::storage::StorageReader;
use crate::{ReadError, StorageKind};

/// Where a storage file's bytes are.
#[derive(Debug, Clone, Copy)]
pub(crate) enum StorageBytes<'a> {
    File(&'a Path),
    /// Bytes in memory, named for errors.
    Memory {
        name: &'a Path,
        data: &'a [u8],
    },
}

/// Opens a storage file of `kind`.
pub(crate) fn open_storage<'a>(
    kind: StorageKind,
    bytes: StorageBytes<'a>,
) -> Result<Box<dyn StorageReader + 'a>, ReadError> {
    Ok(match (kind, bytes) {
        (StorageKind::Mcap, StorageBytes::File(path)) => Box::new(McapStorage::open(path)?),
        (StorageKind::Mcap, StorageBytes::Memory { name, data }) => Box::new(McapStorage::new(
            name,
            std::io::Cursor::new(data),
            data.len() as u64,
        )),
        (StorageKind::Sqlite3, StorageBytes::File(path)) => Box::new(SqliteStorage::open(path)?),
        (StorageKind::Sqlite3, StorageBytes::Memory { name, data }) => {
            Box::new(SqliteStorage::from_bytes(name, data)?)
        }
    })
}
