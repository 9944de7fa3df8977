//! rosbag2 sqlite3 storage (`.db3`): tables `topics(id, name, type, serialization_format, ...)`
//! and `messages(id, topic_id, timestamp, data)`, the same in every rosbag2 version.
//!
//! Databases are opened read-only and `immutable`, so reading never writes a journal or `-shm`
//! file beside the bag (bags often sit on read-only media) and never waits on a lock.

use std::path::Path;

use rusqlite::{Connection, OpenFlags, params};

use crate::guard::guarded;
use crate::progress::Progress;
use crate::storage::{StorageInfo, TopicDesc, check_format};
use crate::{ReadError, ReadErrorKind, TopicInfo};

fn sqlite_error(path: &Path, err: rusqlite::Error) -> ReadError {
    ReadError::new(path, ReadErrorKind::Sqlite(err.to_string()))
}

/// A `file:` URI for `path`, percent-encoded so that `?`, `#` and `%` in names are harmless.
fn immutable_uri(path: &Path) -> String {
    let mut uri = String::from("file:");
    for &byte in path.as_os_str().as_encoded_bytes() {
        if byte.is_ascii_alphanumeric() || b"-._~/".contains(&byte) {
            uri.push(char::from(byte));
        } else {
            uri.push_str(&format!("%{byte:02X}"));
        }
    }
    uri.push_str("?immutable=1");
    uri
}

fn open(path: &Path) -> Result<Connection, ReadError> {
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY
        | OpenFlags::SQLITE_OPEN_URI
        | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let conn = guarded("sqlite", || {
        Connection::open_with_flags(immutable_uri(path), flags)
    })
    .map_err(|kind| ReadError::new(path, kind))?
    .map_err(|err| sqlite_error(path, err))?;
    Ok(conn)
}

/// Runs a query step through the panic guard and maps its error to this file.
fn run<T>(path: &Path, f: impl FnOnce() -> rusqlite::Result<T>) -> Result<T, ReadError> {
    guarded("sqlite", f)
        .map_err(|kind| ReadError::new(path, kind))?
        .map_err(|err| sqlite_error(path, err))
}

/// Every topic in the `topics` table, with its database id.
fn topics_with_ids(path: &Path, conn: &Connection) -> Result<Vec<(i64, TopicDesc)>, ReadError> {
    run(path, || {
        let mut stmt =
            conn.prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")?;
        let rows = stmt.query_map([], |row| {
            Ok((
                row.get::<_, i64>(0)?,
                TopicDesc {
                    name: row.get(1)?,
                    type_name: row.get(2)?,
                    serialization_format: row.get(3)?,
                },
            ))
        })?;
        rows.collect()
    })
}

pub(crate) fn topics(path: &Path) -> Result<Vec<TopicDesc>, ReadError> {
    let conn = open(path)?;
    Ok(topics_with_ids(path, &conn)?
        .into_iter()
        .map(|(_, desc)| desc)
        .collect())
}

/// What [`stream`] calls per message: timestamp (ns) and CDR payload.
pub(crate) type OnRow<'a> = dyn FnMut(i64, &[u8]) -> Result<(), ReadErrorKind> + 'a;

/// Calls `on_message(timestamp_ns, data)` for every message of `topic`, by time. Progress is
/// in bytes of the file, pro rata of the topic's messages.
pub(crate) fn stream(
    path: &Path,
    topic: &str,
    progress: &mut Progress,
    on_message: &mut OnRow,
) -> Result<(), ReadError> {
    let conn = open(path)?;
    let ids: Vec<i64> = topics_with_ids(path, &conn)?
        .into_iter()
        .filter(|(_, desc)| desc.name == topic)
        .map(|(id, _)| id)
        .collect();
    let file_len = std::fs::metadata(path).map_or(0, |m| m.len());
    for id in ids {
        let total: i64 = run(path, || {
            conn.query_row(
                "SELECT COUNT(*) FROM messages WHERE topic_id = ?1",
                params![id],
                |row| row.get(0),
            )
        })?;
        let total = u64::try_from(total).unwrap_or(0).max(1);
        let mut stmt = run(path, || {
            conn.prepare(
                "SELECT timestamp, data FROM messages WHERE topic_id = ?1 ORDER BY timestamp, id",
            )
        })?;
        let mut rows = run(path, || stmt.query(params![id]))?;
        let mut done: u64 = 0;
        while let Some(row) = run(path, || rows.next())? {
            let (timestamp, data) = run(path, || {
                let timestamp: i64 = row.get(0)?;
                let data = row.get_ref(1)?.as_blob().map_err(|err| {
                    rusqlite::Error::FromSqlConversionFailure(
                        1,
                        rusqlite::types::Type::Blob,
                        Box::new(err),
                    )
                })?;
                Ok((timestamp, data))
            })?;
            on_message(timestamp, data).map_err(|kind| ReadError::new(path, kind))?;
            done += 1;
            if done.is_multiple_of(256) {
                progress.update(file_len.saturating_mul(done) / total);
            }
        }
    }
    Ok(())
}

/// Counts every message per topic by reading each row, data included, so a damaged page
/// anywhere in the table is found (an index-only `COUNT(*)` would not touch them).
pub(crate) fn info(path: &Path) -> Result<StorageInfo, ReadError> {
    let conn = open(path)?;
    let listed = topics_with_ids(path, &conn)?;
    for (_, desc) in &listed {
        check_format(desc).map_err(|kind| ReadError::new(path, kind))?;
    }
    let mut counts: Vec<u64> = vec![0; listed.len()];
    let mut message_count: u64 = 0;
    let mut start_ns: Option<i64> = None;
    let mut end_ns: Option<i64> = None;
    let mut stmt = run(path, || {
        conn.prepare("SELECT topic_id, timestamp, data FROM messages")
    })?;
    let mut rows = run(path, || stmt.query([]))?;
    while let Some(row) = run(path, || rows.next())? {
        let (topic_id, t) = run(path, || {
            let topic_id: i64 = row.get(0)?;
            let t: i64 = row.get(1)?;
            // Touch the data so its pages (and overflow pages) are read.
            let _len = row.get_ref(2)?.as_bytes_or_null()?.map_or(0, <[u8]>::len);
            Ok((topic_id, t))
        })?;
        if let Some(i) = listed.iter().position(|(id, _)| *id == topic_id) {
            counts[i] += 1;
        }
        message_count += 1;
        start_ns = Some(start_ns.map_or(t, |s| s.min(t)));
        end_ns = Some(end_ns.map_or(t, |e| e.max(t)));
    }
    let topics = listed
        .into_iter()
        .zip(counts)
        .map(|((_, desc), message_count)| TopicInfo {
            name: desc.name,
            type_name: desc.type_name,
            serialization_format: desc.serialization_format,
            message_count,
        })
        .collect();
    Ok(StorageInfo {
        topics,
        message_count,
        start_ns,
        end_ns,
    })
}
