//! rosbag2 sqlite3 storage (`.db3`): tables `topics(id, name, type, serialization_format, ...)`
//! and `messages(id, topic_id, timestamp, data)`, the same in every rosbag2 version.
//!
//! Databases are opened read-only and `immutable`, so reading never writes a journal or `-shm`
//! file beside the bag (bags often sit on read-only media) and never waits on a lock. Bytes in
//! memory are read through SQLite's own deserialization into an in-memory database.

use std::path::{Path, PathBuf};

use rusqlite::{Connection, MAIN_DB, OpenFlags, params};

use crate::guard::guarded;
use crate::progress::Progress;
use crate::storage::{OnMessage, StorageInfo, StorageReader, TopicDesc, check_format};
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

fn open_file(path: &Path) -> Result<Connection, ReadError> {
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

/// A rosbag2 sqlite3 database, from a file or from bytes.
pub(crate) struct SqliteStorage {
    name: PathBuf,
    conn: Connection,
    len: u64,
}

impl SqliteStorage {
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        Ok(SqliteStorage {
            name: path.to_path_buf(),
            conn: open_file(path)?,
            len: std::fs::metadata(path).map_or(0, |m| m.len()),
        })
    }

    /// A copy of `data` as a read-only in-memory database; `name` labels errors.
    pub fn from_bytes(name: &Path, data: &[u8]) -> Result<Self, ReadError> {
        let mut conn = run(name, Connection::open_in_memory)?;
        run(name, || {
            conn.deserialize_read_exact(MAIN_DB, data, data.len(), true)
        })?;
        Ok(SqliteStorage {
            name: name.to_path_buf(),
            conn,
            len: data.len() as u64,
        })
    }

    fn topics_with_ids(&self) -> Result<Vec<(i64, TopicDesc)>, ReadError> {
        topics_with_ids(&self.name, &self.conn)
    }

    /// Every message of the topic with database id `id`, by time.
    fn read_topic(
        &self,
        id: i64,
        desc: &TopicDesc,
        progress: &mut Progress,
        on_message: &mut OnMessage,
    ) -> Result<(), ReadError> {
        let (path, conn) = (self.name.as_path(), &self.conn);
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
            on_message(desc, timestamp, data).map_err(|kind| ReadError::new(path, kind))?;
            done += 1;
            if done.is_multiple_of(256) {
                progress.update(self.len.saturating_mul(done) / total);
            }
        }
        Ok(())
    }
}

impl StorageReader for SqliteStorage {
    fn name(&self) -> &Path {
        &self.name
    }

    fn len_bytes(&self) -> u64 {
        self.len
    }

    fn declared_topics(&mut self) -> Result<Option<Vec<TopicDesc>>, ReadError> {
        Ok(Some(
            self.topics_with_ids()?
                .into_iter()
                .map(|(_, desc)| desc)
                .collect(),
        ))
    }

    /// Topic by topic in the order of the `topics` table, each by time. A name listed twice is
    /// read once (its rows under every id of that name would otherwise come twice).
    fn read_messages(
        &mut self,
        wanted: &dyn Fn(&TopicDesc) -> bool,
        progress: &mut Progress,
        on_message: &mut OnMessage,
    ) -> Result<Vec<TopicDesc>, ReadError> {
        let listed = self.topics_with_ids()?;
        let mut done = std::collections::HashSet::new();
        for (_, desc) in &listed {
            if !wanted(desc) || !done.insert(desc.name.as_str()) {
                continue;
            }
            for (id, _) in listed.iter().filter(|(_, d)| d.name == desc.name) {
                self.read_topic(*id, desc, progress, on_message)?;
            }
        }
        Ok(listed.into_iter().map(|(_, desc)| desc).collect())
    }

    /// Counts every message per topic by reading each row, data included, so a damaged page
    /// anywhere in the table is found (an index-only `COUNT(*)` would not touch them).
    fn info(&mut self) -> Result<StorageInfo, ReadError> {
        let (path, conn) = (self.name.as_path(), &self.conn);
        let listed = topics_with_ids(path, conn)?;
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
            verified: true,
        })
    }
}
