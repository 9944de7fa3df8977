//! A rosbag2-compatible MCAP of any number of topics of any types: what `ros2 bag play`,
//! Foxglove, PlotJuggler and the Python `rosbags`/`mcap-ros2-support` readers accept.
//!
//! It follows what rosbag2 (Jazzy) and its `rosbag2_storage_mcap` plugin write: profile `ros2`;
//! one schema per message type, named `pkg/msg/Type`, holding rosbag2's complete `ros2msg`
//! definition, shared by every topic of that type; one channel per topic, encoding `cdr`, with
//! metadata `offered_qos_profiles` (rosbag2's YAML) and `topic_type_hash` (RIHS01). Chunks are
//! compressed (zstd unless asked otherwise) and carry CRCs. On request, a rosbag2
//! `metadata.yaml` (version 9) makes the MCAP's folder a bag directory.
//!
//! The file is written as `<name>.partial` beside its path and renamed by
//! [`BagWriter::finish`], so the path only ever holds a complete MCAP.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use eots_msgs::{RosMessage, try_encode_cdr};
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};

use crate::WriteError;
use crate::csv_writer::partial_path;
use crate::qos::OfferedQos;
use crate::rosbag2_metadata::{self, BagDescription, TopicEntry};

/// How chunks are compressed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum ChunkCompression {
    /// Uncompressed chunks: larger files, least CPU.
    None,
    /// zstd at its default level, what `ros2 bag record -s mcap` writes.
    #[default]
    Zstd,
    /// LZ4 frames, faster and larger than zstd.
    Lz4,
}

/// How [`BagWriter::create`] lays out the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagWriterOptions {
    pub compression: ChunkCompression,
    /// Target uncompressed chunk size, bytes: a chunk is closed once it holds more than this.
    /// Default 1 MiB, the `mcap` crate's (rosbag2's C++ writer uses 768 KiB).
    pub chunk_size: u64,
    /// Also write a rosbag2 `metadata.yaml` (version 9) into this directory when finishing,
    /// making it a bag that `ros2 bag play DIR` accepts. Normally the MCAP's own folder.
    pub rosbag2_metadata_dir: Option<PathBuf>,
}

impl Default for BagWriterOptions {
    fn default() -> Self {
        BagWriterOptions {
            compression: ChunkCompression::Zstd,
            chunk_size: WriteOptions::DEFAULT_CHUNK_SIZE,
            rosbag2_metadata_dir: None,
        }
    }
}

/// A topic added to one [`BagWriter`]; only that writer accepts it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId {
    writer: u64,
    index: usize,
}

/// One topic of a finished bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSummary {
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    pub message_count: u64,
    /// Earliest and latest log time on this topic, ns; `None` without messages.
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
}

/// What [`BagWriter::finish`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagSummary {
    /// The complete MCAP file.
    pub path: PathBuf,
    /// The `metadata.yaml` written beside it, if one was asked for.
    pub metadata_path: Option<PathBuf>,
    /// In the order they were added.
    pub topics: Vec<TopicSummary>,
    pub message_count: u64,
    /// Earliest and latest log time of the bag, ns; `None` without messages.
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
    /// Size of the MCAP file.
    pub bytes: u64,
}

/// Writes messages of many topics and types to one rosbag2-compatible MCAP file.
///
/// ```no_run
/// use std::path::Path;
/// use eots_io::{BagWriter, BagWriterOptions, OfferedQos};
/// use eots_msgs::builtin_interfaces::Time;
/// use eots_msgs::std_msgs::Header;
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let options = BagWriterOptions {
///     rosbag2_metadata_dir: Some("run".into()),
///     ..BagWriterOptions::default()
/// };
/// let mut bag = BagWriter::create(Path::new("run/run_0.mcap"), options)?;
/// let heartbeat = bag.add_topic::<Header>("/heartbeat", OfferedQos::default())?;
/// for i in 0..10_i64 {
///     let t_ns = 1_000_000_000 * i;
///     let header = Header { stamp: Time::from_nanos(t_ns)?, frame_id: "base_link".into() };
///     bag.write(heartbeat, t_ns, t_ns, &header)?;
/// }
/// let summary = bag.finish()?;
/// println!("{} messages, {} bytes", summary.message_count, summary.bytes);
/// # Ok(())
/// # }
/// ```
///
/// The file is written as `<name>.partial` beside `path` and renamed to `path` by
/// [`finish`](Self::finish), so `path` only ever holds a complete MCAP. Dropping the writer
/// without `finish` (an error, a panic) deletes the partial file: nothing claims to be a bag
/// that is not. If the process is killed, the `.partial` file stays, named as what it is.
///
/// Each topic's messages get sequence numbers 0, 1, 2... in the order written. Log times need
/// not be ordered (the MCAP index and the summary's time bounds cope), but must not be negative.
pub struct BagWriter {
    /// Tells this writer's [`TopicId`]s from any other's.
    id: u64,
    path: PathBuf,
    partial: PathBuf,
    /// `None` once [`finish`](Self::finish) ran, whatever its outcome.
    writer: Option<mcap::Writer<BufWriter<File>>>,
    topics: Vec<Topic>,
    /// Type name to the schema written for it.
    types: BTreeMap<String, TypeSchema>,
    metadata_dir: Option<PathBuf>,
}

struct Topic {
    name: String,
    type_name: String,
    type_hash: String,
    qos: OfferedQos,
    channel_id: u16,
    sequence: u32,
    message_count: u64,
    start_ns: Option<i64>,
    end_ns: Option<i64>,
}

struct TypeSchema {
    schema_id: u16,
    schema: String,
    type_hash: String,
}

static NEXT_WRITER_ID: AtomicU64 = AtomicU64::new(0);

impl BagWriter {
    /// Starts an MCAP at `path` (written as `path.partial` until [`finish`](Self::finish)),
    /// with no topics yet.
    pub fn create(path: &Path, options: BagWriterOptions) -> Result<Self, WriteError> {
        let partial = partial_path(path);
        let file = File::create(&partial).map_err(|source| WriteError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let compression = match options.compression {
            ChunkCompression::None => None,
            ChunkCompression::Zstd => Some(Compression::Zstd),
            ChunkCompression::Lz4 => Some(Compression::Lz4),
        };
        let mcap_options = WriteOptions::new()
            .profile("ros2")
            .library(format!(
                "eots-io/{} ({})",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ))
            .compression(compression)
            .chunk_size(Some(options.chunk_size))
            .compression_threads(0)
            .calculate_chunk_crcs(true);
        let writer = match mcap_options.create(BufWriter::new(file)) {
            Ok(writer) => writer,
            Err(err) => {
                let _ = std::fs::remove_file(&partial);
                return Err(WriteError::Mcap {
                    path: path.to_path_buf(),
                    message: err.to_string(),
                });
            }
        };
        Ok(BagWriter {
            id: NEXT_WRITER_ID.fetch_add(1, Ordering::Relaxed),
            path: path.to_path_buf(),
            partial,
            writer: Some(writer),
            topics: Vec::new(),
            types: BTreeMap::new(),
            metadata_dir: options.rosbag2_metadata_dir,
        })
    }

    /// The final path of the MCAP file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Asks [`finish`](Self::finish) to also write a rosbag2 `metadata.yaml` into `dir`, as
    /// [`BagWriterOptions::rosbag2_metadata_dir`] does. It is written only after the MCAP is
    /// complete and in place, so it never describes a file that is not there.
    pub fn write_rosbag2_metadata(&mut self, dir: &Path) {
        self.metadata_dir = Some(dir.to_path_buf());
    }

    /// Adds topic `topic` (a fully qualified ROS 2 name such as `/imu`) of message type `T`,
    /// recorded as offered with `qos`.
    pub fn add_topic<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: OfferedQos,
    ) -> Result<TopicId, WriteError> {
        self.add_topic_raw(topic, T::TYPE_NAME, &T::ros2msg_schema(), T::TYPE_HASH, qos)
    }

    /// Adds a topic described only by its type name (`pkg/msg/Type`), its complete `ros2msg`
    /// schema text (the type's `.msg` and every type it uses, as rosbag2 stores it) and its
    /// RIHS01 type hash (may be empty when unknown), as a recorder that discovers topics gets
    /// them. The schema is written once per type: a later topic of the same type must give the
    /// same schema and hash.
    pub fn add_topic_raw(
        &mut self,
        topic: &str,
        type_name: &str,
        ros2msg_schema: &str,
        type_hash: &str,
        qos: OfferedQos,
    ) -> Result<TopicId, WriteError> {
        let path = self.path.clone();
        let Some(writer) = self.writer.as_mut() else {
            return Err(WriteError::Finished { path });
        };
        check_topic_name(&path, topic)?;
        if self.topics.iter().any(|t| t.name == topic) {
            return Err(WriteError::DuplicateTopic {
                path,
                topic: topic.to_string(),
            });
        }
        let invalid_type = |reason| WriteError::InvalidType {
            path: path.clone(),
            topic: topic.to_string(),
            type_name: type_name.to_string(),
            reason,
        };
        if let Some(reason) = type_name_problem(type_name) {
            return Err(invalid_type(reason));
        }
        if type_hash
            .chars()
            .any(|c| c.is_whitespace() || c.is_control())
        {
            return Err(invalid_type(
                "its type hash must not contain whitespace or control characters",
            ));
        }
        let mcap_err = |err: mcap::McapError| WriteError::Mcap {
            path: path.clone(),
            message: err.to_string(),
        };
        let schema_id = match self.types.get(type_name) {
            Some(known) => {
                let what = if known.schema != ros2msg_schema {
                    Some("schema")
                } else if known.type_hash != type_hash {
                    Some("type hash")
                } else {
                    None
                };
                if let Some(what) = what {
                    return Err(WriteError::ConflictingType {
                        path,
                        topic: topic.to_string(),
                        type_name: type_name.to_string(),
                        what,
                    });
                }
                known.schema_id
            }
            None => {
                let schema_id = writer
                    .add_schema(type_name, "ros2msg", ros2msg_schema.as_bytes())
                    .map_err(mcap_err)?;
                self.types.insert(
                    type_name.to_string(),
                    TypeSchema {
                        schema_id,
                        schema: ros2msg_schema.to_string(),
                        type_hash: type_hash.to_string(),
                    },
                );
                schema_id
            }
        };
        let metadata = BTreeMap::from([
            ("offered_qos_profiles".to_string(), qos.to_yaml()),
            ("topic_type_hash".to_string(), type_hash.to_string()),
        ]);
        let channel_id = writer
            .add_channel(schema_id, topic, "cdr", &metadata)
            .map_err(mcap_err)?;
        self.topics.push(Topic {
            name: topic.to_string(),
            type_name: type_name.to_string(),
            type_hash: type_hash.to_string(),
            qos,
            channel_id,
            sequence: 0,
            message_count: 0,
            start_ns: None,
            end_ns: None,
        });
        Ok(TopicId {
            writer: self.id,
            index: self.topics.len() - 1,
        })
    }

    /// Writes `message` on `topic`, CDR-encoded, received at `log_time_ns` and published at
    /// `publish_time_ns` (both ns since the epoch, or since the simulation started). The
    /// caller ensures `T` is the topic's type; rosbag2 does not check it either.
    pub fn write<T: RosMessage>(
        &mut self,
        topic: TopicId,
        log_time_ns: i64,
        publish_time_ns: i64,
        message: &T,
    ) -> Result<(), WriteError> {
        let index = self.check(topic, log_time_ns, publish_time_ns)?;
        let data = try_encode_cdr(message).map_err(|source| WriteError::Encode {
            path: self.path.clone(),
            topic: self.topics[index].name.clone(),
            source,
        })?;
        self.write_checked(index, log_time_ns, publish_time_ns, &data)
    }

    /// Writes an already serialized message: `cdr` must be the whole CDR buffer including the
    /// 4-byte encapsulation header, as an RMW hands it to rosbag2. It is stored as is.
    pub fn write_raw(
        &mut self,
        topic: TopicId,
        log_time_ns: i64,
        publish_time_ns: i64,
        cdr: &[u8],
    ) -> Result<(), WriteError> {
        let index = self.check(topic, log_time_ns, publish_time_ns)?;
        self.write_checked(index, log_time_ns, publish_time_ns, cdr)
    }

    /// The index of `topic` once the writer is open, the topic ours and the times valid.
    fn check(
        &self,
        topic: TopicId,
        log_time_ns: i64,
        publish_time_ns: i64,
    ) -> Result<usize, WriteError> {
        let path = || self.path.clone();
        if self.writer.is_none() {
            return Err(WriteError::Finished { path: path() });
        }
        if topic.writer != self.id || topic.index >= self.topics.len() {
            return Err(WriteError::UnknownTopicId { path: path() });
        }
        for t_ns in [log_time_ns, publish_time_ns] {
            if t_ns < 0 {
                return Err(WriteError::NegativeTime { path: path(), t_ns });
            }
        }
        Ok(topic.index)
    }

    fn write_checked(
        &mut self,
        index: usize,
        log_time_ns: i64,
        publish_time_ns: i64,
        data: &[u8],
    ) -> Result<(), WriteError> {
        let Some(writer) = self.writer.as_mut() else {
            return Err(WriteError::Finished {
                path: self.path.clone(),
            });
        };
        let topic = &mut self.topics[index];
        // `check` refused negative times, so these conversions are exact.
        writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: topic.channel_id,
                    sequence: topic.sequence,
                    log_time: log_time_ns.unsigned_abs(),
                    publish_time: publish_time_ns.unsigned_abs(),
                },
                data,
            )
            .map_err(|err| WriteError::Mcap {
                path: self.path.clone(),
                message: err.to_string(),
            })?;
        topic.sequence = topic.sequence.wrapping_add(1);
        topic.message_count += 1;
        topic.start_ns = Some(topic.start_ns.map_or(log_time_ns, |s| s.min(log_time_ns)));
        topic.end_ns = Some(topic.end_ns.map_or(log_time_ns, |e| e.max(log_time_ns)));
        Ok(())
    }

    /// Completes the file (summary, footer), syncs it to disk, moves it to its final name,
    /// writes `metadata.yaml` if asked, and says what was written. On error nothing is left
    /// beside `path` (a `metadata.yaml` failure leaves the complete MCAP in place). Any later
    /// call on this writer fails with [`WriteError::Finished`].
    pub fn finish(&mut self) -> Result<BagSummary, WriteError> {
        let result = self.finish_inner();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.partial);
        }
        result
    }

    fn finish_inner(&mut self) -> Result<BagSummary, WriteError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| WriteError::Io { path, source }
        };
        let Some(mut writer) = self.writer.take() else {
            return Err(WriteError::Finished {
                path: self.path.clone(),
            });
        };
        writer.finish().map_err(|err| WriteError::Mcap {
            path: self.path.clone(),
            message: err.to_string(),
        })?;
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|err| io(&self.path)(err.into_error()))?;
        file.sync_all().map_err(io(&self.path))?;
        let bytes = file.metadata().map_err(io(&self.path))?.len();
        drop(file);
        std::fs::rename(&self.partial, &self.path).map_err(io(&self.path))?;
        sync_parent_dir(&self.path);

        let start_ns = self.topics.iter().filter_map(|t| t.start_ns).min();
        let end_ns = self.topics.iter().filter_map(|t| t.end_ns).max();
        let metadata_path = match self.metadata_dir.clone() {
            Some(dir) => Some(rosbag2_metadata::write(
                &dir,
                &BagDescription {
                    mcap_path: &self.path,
                    topics: self
                        .topics
                        .iter()
                        .map(|t| TopicEntry {
                            name: &t.name,
                            type_name: &t.type_name,
                            type_hash: &t.type_hash,
                            qos: t.qos,
                            message_count: t.message_count,
                        })
                        .collect(),
                    start_ns,
                    end_ns,
                },
            )?),
            None => None,
        };
        Ok(BagSummary {
            path: self.path.clone(),
            metadata_path,
            topics: self
                .topics
                .iter()
                .map(|t| TopicSummary {
                    name: t.name.clone(),
                    type_name: t.type_name.clone(),
                    message_count: t.message_count,
                    start_ns: t.start_ns,
                    end_ns: t.end_ns,
                })
                .collect(),
            message_count: self.topics.iter().map(|t| t.message_count).sum(),
            start_ns,
            end_ns,
            bytes,
        })
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if let Some(writer) = self.writer.take() {
            // Not finished: the mcap writer completes the partial file on drop, which we then
            // remove rather than leave something that looks like a whole recording.
            drop(writer);
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// Makes the rename that published `path` durable. Best effort: the file itself is already
/// synced, and not every platform can open a directory to sync it.
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    {
        let parent = match path.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent,
            _ => Path::new("."),
        };
        if let Ok(dir) = File::open(parent) {
            let _ = dir.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

/// Longest topic name ROS 2 accepts (`RMW_TOPIC_MAX_NAME_LENGTH`: 255 less 8 for prefixes).
const MAX_TOPIC_LEN: usize = 247;

/// Refuses what `rmw_validate_full_topic_name` refuses: a fully qualified name is `/`-led,
/// made of tokens of ASCII letters, digits and `_` that do not start with a digit, separated by
/// single `/`, not ending in `/`, at most 247 bytes.
pub(crate) fn check_topic_name(path: &Path, topic: &str) -> Result<(), WriteError> {
    let reason = if topic.is_empty() {
        Some("it is empty")
    } else if !topic.starts_with('/') {
        Some("it must be absolute (start with '/')")
    } else if topic.ends_with('/') {
        Some("it must not end with '/'")
    } else if !topic
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'/')
    {
        Some("only ASCII letters, digits, '_' and '/' are allowed")
    } else if topic.contains("//") {
        Some("it must not contain '//'")
    } else if topic
        .split('/')
        .any(|token| token.starts_with(|c: char| c.is_ascii_digit()))
    {
        Some("no part of it may start with a digit")
    } else if topic.len() > MAX_TOPIC_LEN {
        Some("it is longer than 247 characters")
    } else {
        None
    };
    match reason {
        Some(reason) => Err(WriteError::InvalidTopic {
            path: path.to_path_buf(),
            topic: topic.to_string(),
            reason,
        }),
        None => Ok(()),
    }
}

/// What is wrong with a message type name for a schema record, if anything. rosbag2 also
/// records service event and action types, so the middle part is not checked.
fn type_name_problem(type_name: &str) -> Option<&'static str> {
    let parts: Vec<&str> = type_name.split('/').collect();
    if parts.len() != 3 || parts.iter().any(|p| p.is_empty()) {
        Some("it must look like pkg/msg/Type")
    } else if !type_name
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'/')
    {
        Some("only ASCII letters, digits, '_' and '/' are allowed")
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reason(topic: &str) -> Option<&'static str> {
        match check_topic_name(Path::new("x.mcap"), topic) {
            Ok(()) => None,
            Err(WriteError::InvalidTopic { reason, .. }) => Some(reason),
            Err(other) => panic!("{other}"),
        }
    }

    #[test]
    fn topic_names_follow_rmw_rules() {
        for ok in [
            "/imu",
            "/a",
            "/_hidden",
            "/ns/imu0",
            "/gimbal/los_error",
            "/A_b/C9",
            &format!("/{}", "a".repeat(246)),
        ] {
            assert_eq!(reason(ok), None, "{ok}");
        }
        for (bad, why) in [
            ("", "empty"),
            ("imu", "absolute"),
            ("~/imu", "absolute"),
            ("/", "end with"),
            ("/imu/", "end with"),
            ("//imu", "'//'"),
            ("/ns//imu", "'//'"),
            ("/imu-raw", "letters"),
            ("/imu raw", "letters"),
            ("/imu\n", "letters"),
            ("/ns/{node}", "letters"),
            ("/gyrö", "letters"),
            ("/0imu", "digit"),
            ("/ns/9", "digit"),
        ] {
            let reason = reason(bad).unwrap_or_else(|| panic!("{bad:?} accepted"));
            assert!(reason.contains(why), "{bad:?}: {reason}");
        }
        assert!(
            reason(&format!("/{}", "a".repeat(247)))
                .unwrap()
                .contains("247")
        );
    }

    #[test]
    fn type_names_need_three_parts() {
        assert_eq!(type_name_problem("sensor_msgs/msg/Imu"), None);
        assert_eq!(
            type_name_problem("example_interfaces/srv/AddTwoInts_Event"),
            None
        );
        for bad in [
            "",
            "Imu",
            "sensor_msgs/Imu",
            "a/msg/",
            "/msg/Imu",
            "a/b/c/d",
            "a/msg/B C",
        ] {
            assert!(type_name_problem(bad).is_some(), "{bad:?}");
        }
    }

    #[test]
    fn writer_can_move_to_a_recorder_thread() {
        fn is_send<T: Send>() {}
        is_send::<BagWriter>();
    }

    #[test]
    fn invalid_topic_error_is_one_line() {
        let err = check_topic_name(Path::new("dir/out.mcap"), "/a\nb").unwrap_err();
        let text = err.to_string();
        assert!(!text.contains('\n'), "{text}");
        assert!(text.starts_with("dir/out.mcap: "), "{text}");
    }
}
