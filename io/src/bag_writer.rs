//! A rosbag2-compatible MCAP bag of any number of topics of any types: what `ros2 bag play`,
//! Foxglove, PlotJuggler and the Python `rosbags`/`mcap-ros2-support` readers accept.
//!
//! It follows what rosbag2 (Jazzy) and its `rosbag2_storage_mcap` plugin write: profile `ros2`;
//! one schema per message type, named `pkg/msg/Type`, holding rosbag2's complete `ros2msg`
//! definition, shared by every topic of that type; one channel per topic, encoding `cdr`, with
//! metadata `offered_qos_profiles` (rosbag2's YAML) and `topic_type_hash` (RIHS01). Chunks are
//! compressed (zstd unless asked otherwise) and carry CRCs. On request, a rosbag2
//! `metadata.yaml` (version 9) makes the MCAP's folder a bag directory.
//!
//! A bag may be split into several files by size or duration, like `ros2 bag record
//! --max-bag-size/--max-bag-duration`: `run.mcap` becomes `run_0.mcap`, `run_1.mcap`, ...,
//! each a complete MCAP with every topic, and `metadata.yaml` lists them in order.
//!
//! Each file is written as `<name>.partial` beside its path and renamed once complete, so a
//! bag's paths only ever hold complete MCAPs. When writing fails (a full disk, a file-size
//! limit), the file is cut back to its last complete record and closed where it stands, so
//! everything up to there stays readable.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use eots_msgs::{RosMessage, try_encode_cdr};
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};

use crate::WriteError;
use crate::bag_resume::Resumption;
use crate::csv_writer::partial_path;
use crate::qos::OfferedQos;
use crate::recover::{holds_a_chunk, seal_in_place};
use crate::rosbag2_metadata::{self, BagDescription, FileEntry, TopicEntry};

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

/// When a bag goes on in a new file, as `ros2 bag record --max-bag-size/--max-bag-duration`.
/// Neither set: one file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct SplitPolicy {
    /// A new file starts once the current one holds this many bytes. A file grows as its
    /// chunks are written, so it ends at most one compressed chunk past this.
    pub max_file_bytes: Option<u64>,
    /// A new file starts with the first message logged this long or longer after the current
    /// file's first message.
    pub max_file_duration_ns: Option<i64>,
}

impl SplitPolicy {
    /// Whether this policy splits at all (then files are numbered `_0`, `_1`, ...).
    pub fn splits(&self) -> bool {
        self.max_file_bytes.is_some() || self.max_file_duration_ns.is_some()
    }
}

/// How [`BagWriter::create`] lays out the bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagWriterOptions {
    pub compression: ChunkCompression,
    /// Target uncompressed chunk size, bytes: a chunk is closed once it holds more than this.
    /// Default 1 MiB, the `mcap` crate's (rosbag2's C++ writer uses 768 KiB).
    pub chunk_size: u64,
    /// Also write a rosbag2 `metadata.yaml` (version 9) into this directory, making it a bag
    /// that `ros2 bag play DIR` accepts. Normally the MCAP's own folder.
    pub rosbag2_metadata_dir: Option<PathBuf>,
    pub split: SplitPolicy,
    /// The bag's files an earlier writer left ([`crate::earlier_files`]): this writer's files
    /// are numbered after them (`stem_N.mcap`, whatever the split policy), so none is ever
    /// overwritten, and `metadata.yaml` lists them first and counts their messages.
    pub earlier: Resumption,
}

impl Default for BagWriterOptions {
    fn default() -> Self {
        BagWriterOptions {
            compression: ChunkCompression::Zstd,
            chunk_size: WriteOptions::DEFAULT_CHUNK_SIZE,
            rosbag2_metadata_dir: None,
            split: SplitPolicy::default(),
            earlier: Resumption::default(),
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

/// One storage file of a finished bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileSummary {
    pub path: PathBuf,
    pub message_count: u64,
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
    pub bytes: u64,
}

/// What [`BagWriter::finish`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagSummary {
    /// The MCAP file: the path asked for, or for a split bag its first file.
    pub path: PathBuf,
    /// Every storage file, in order (one unless split).
    pub files: Vec<FileSummary>,
    /// The `metadata.yaml` written, if one was asked for.
    pub metadata_path: Option<PathBuf>,
    /// In the order they were added.
    pub topics: Vec<TopicSummary>,
    pub message_count: u64,
    /// Earliest and latest log time of the bag, ns; `None` without messages.
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
    /// Size of all its files.
    pub bytes: u64,
}

/// Writes messages of many topics and types to a rosbag2-compatible MCAP bag.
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
/// Files are written as `<name>.partial` and renamed by [`finish`](Self::finish) (or when the
/// bag moves on to its next file), so a bag path only ever holds a complete MCAP. Dropping the
/// writer without `finish` (an error, a panic) deletes the partial file: nothing claims to be
/// a bag that is not. If the process is killed, the `.partial` file stays, named as what it is,
/// for `eots bag recover`.
///
/// Once a write fails for lack of space or a file-size limit, every later write fails too,
/// and `finish` closes the file at its last complete chunk and reports
/// [`WriteError::StoppedEarly`]: the bag holds everything before, readable. If no message had
/// reached the file, it is removed instead ([`WriteError::NothingWritten`]). Dropped without
/// `finish` after such a failure, the `.partial` file stays for `eots bag recover` only if it
/// holds a complete chunk.
///
/// Each topic's messages get sequence numbers 0, 1, 2... in the order written, across files.
/// Log times need not be ordered (the MCAP index and the summary's time bounds cope), but must
/// not be negative.
pub struct BagWriter {
    /// Tells this writer's [`TopicId`]s from any other's.
    id: u64,
    path: PathBuf,
    options: BagWriterOptions,
    /// The file being written; `None` once writing failed or [`finish`](Self::finish) ran.
    file: Option<OpenFile>,
    /// The file whose writing failed, for `finish` to salvage; later writes are refused.
    broken: Option<BrokenFile>,
    /// Files completed so far, in order.
    done: Vec<FileSummary>,
    topics: Vec<Topic>,
    /// Type name to the schema written for it.
    types: BTreeMap<String, TypeSchema>,
}

struct Topic {
    name: String,
    type_name: String,
    type_hash: String,
    qos: OfferedQos,
    sequence: u32,
    message_count: u64,
    start_ns: Option<i64>,
    end_ns: Option<i64>,
}

struct TypeSchema {
    schema: String,
    type_hash: String,
}

/// The storage file being written.
struct OpenFile {
    path: PathBuf,
    partial: PathBuf,
    writer: mcap::Writer<CountingFile>,
    /// Bytes handed to the file so far: what a size split is judged by.
    written: Arc<AtomicU64>,
    /// This file's schema id per type name, channel id per topic index.
    schema_ids: BTreeMap<String, u16>,
    channel_ids: Vec<u16>,
    /// Messages per topic index in this file.
    counts: Vec<u64>,
    start_ns: Option<i64>,
    end_ns: Option<i64>,
}

/// A storage file whose writing failed: what is needed to close it where it stands.
struct BrokenFile {
    path: PathBuf,
    partial: PathBuf,
    channel_ids: Vec<u16>,
    counts: Vec<u64>,
    cause: String,
}

/// The file under the MCAP writer, counting how far it reached.
struct CountingFile {
    inner: BufWriter<File>,
    position: u64,
    written: Arc<AtomicU64>,
}

impl Write for CountingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.position += n as u64;
        self.written.fetch_max(self.position, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for CountingFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.position = self.inner.seek(pos)?;
        Ok(self.position)
    }
}

static NEXT_WRITER_ID: AtomicU64 = AtomicU64::new(0);

impl BagWriter {
    /// Starts a bag at `path` (written as `path.partial` until [`finish`](Self::finish); with a
    /// split policy, as `stem_0.mcap`, `stem_1.mcap`, ... beside it), with no topics yet.
    pub fn create(path: &Path, options: BagWriterOptions) -> Result<Self, WriteError> {
        let mut bag = BagWriter {
            id: NEXT_WRITER_ID.fetch_add(1, Ordering::Relaxed),
            path: path.to_path_buf(),
            options,
            file: None,
            broken: None,
            done: Vec::new(),
            topics: Vec::new(),
            types: BTreeMap::new(),
        };
        bag.file = Some(bag.open_file(bag.file_path(0))?);
        // A bag going on after earlier files is described at once: if this writer keeps
        // nothing (a disk already full), metadata.yaml still lists what the bag has.
        if !bag.options.earlier.files.is_empty() {
            bag.write_metadata()?;
        }
        Ok(bag)
    }

    /// The path of the bag's first MCAP file.
    pub fn path(&self) -> &Path {
        self.done
            .first()
            .map(|f| f.path.as_path())
            .or(self.file.as_ref().map(|f| f.path.as_path()))
            .unwrap_or(&self.path)
    }

    /// Asks for a rosbag2 `metadata.yaml` in `dir`, as [`BagWriterOptions::rosbag2_metadata_dir`]
    /// does. It is written only once a file is complete and in place, so it never describes a
    /// file that is not there.
    pub fn write_rosbag2_metadata(&mut self, dir: &Path) {
        self.options.rosbag2_metadata_dir = Some(dir.to_path_buf());
    }

    /// Path of storage file `index`: the bag's path, or `stem_index.ext` beside it when split.
    fn file_path(&self, index: usize) -> PathBuf {
        let earlier = &self.options.earlier;
        let resuming = !earlier.files.is_empty() || earlier.next_index > 0;
        if !self.options.split.splits() && !resuming {
            return self.path.clone();
        }
        let index = index + earlier.next_index;
        let stem = self.path.file_stem().unwrap_or_default().to_string_lossy();
        let name = match self.path.extension() {
            Some(ext) => format!("{stem}_{index}.{}", ext.to_string_lossy()),
            None => format!("{stem}_{index}"),
        };
        self.path.with_file_name(name)
    }

    /// Opens storage file `path` and declares every topic known so far in it.
    fn open_file(&self, path: PathBuf) -> Result<OpenFile, WriteError> {
        let partial = partial_path(&path);
        let file = File::create(&partial).map_err(|source| WriteError::Io {
            path: path.clone(),
            source,
        })?;
        let compression = match self.options.compression {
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
            .chunk_size(Some(self.options.chunk_size))
            .compression_threads(0)
            .calculate_chunk_crcs(true);
        let written = Arc::new(AtomicU64::new(0));
        let counting = CountingFile {
            inner: BufWriter::new(file),
            position: 0,
            written: written.clone(),
        };
        let writer = match mcap_options.create(counting) {
            Ok(writer) => writer,
            Err(err) => {
                let _ = std::fs::remove_file(&partial);
                return Err(WriteError::Mcap {
                    path,
                    message: with_causes(&err),
                });
            }
        };
        let mut file = OpenFile {
            path,
            partial,
            writer,
            written,
            schema_ids: BTreeMap::new(),
            channel_ids: Vec::new(),
            counts: Vec::new(),
            start_ns: None,
            end_ns: None,
        };
        for index in 0..self.topics.len() {
            if let Err(err) = file.declare(&self.topics[index], &self.types) {
                drop(file); // removes the partial file
                return Err(err);
            }
        }
        Ok(file)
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
        self.check_writable()?;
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
        let new_type = match self.types.get(type_name) {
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
                false
            }
            None => {
                self.types.insert(
                    type_name.to_string(),
                    TypeSchema {
                        schema: ros2msg_schema.to_string(),
                        type_hash: type_hash.to_string(),
                    },
                );
                true
            }
        };
        let entry = Topic {
            name: topic.to_string(),
            type_name: type_name.to_string(),
            type_hash: type_hash.to_string(),
            qos,
            sequence: 0,
            message_count: 0,
            start_ns: None,
            end_ns: None,
        };
        let Some(file) = self.file.as_mut() else {
            return Err(WriteError::Finished { path });
        };
        if let Err(err) = file.declare(&entry, &self.types) {
            if new_type {
                self.types.remove(type_name);
            }
            if let WriteError::Failed { cause, .. } = &err {
                // The file takes no more; `finish` closes it where it stands.
                let cause = cause.clone();
                if let Some(file) = self.file.take() {
                    self.broken = Some(file.abandon(cause));
                }
            }
            return Err(err);
        }
        self.topics.push(entry);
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
        self.write_checked(index, log_time_ns, publish_time_ns, &data, None)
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
        self.write_checked(index, log_time_ns, publish_time_ns, cdr, None)
    }

    /// Writes a message as another bag recorded it, with its own sequence number, so that the
    /// copy is the message unchanged (`eots bag recover`). The topic's own numbering goes on.
    pub(crate) fn write_recorded(
        &mut self,
        topic: TopicId,
        log_time_ns: i64,
        publish_time_ns: i64,
        sequence: u32,
        cdr: &[u8],
    ) -> Result<(), WriteError> {
        let index = self.check(topic, log_time_ns, publish_time_ns)?;
        self.write_checked(index, log_time_ns, publish_time_ns, cdr, Some(sequence))
    }

    /// The index of `topic` once the writer is open, the topic ours and the times valid.
    fn check(
        &self,
        topic: TopicId,
        log_time_ns: i64,
        publish_time_ns: i64,
    ) -> Result<usize, WriteError> {
        let path = || self.path.clone();
        self.check_writable()?;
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

    /// Refuses to go on once writing failed or finished.
    fn check_writable(&self) -> Result<(), WriteError> {
        match (&self.file, &self.broken) {
            (Some(_), _) => Ok(()),
            (None, Some(broken)) => Err(WriteError::Failed {
                path: broken.path.clone(),
                cause: broken.cause.clone(),
            }),
            (None, None) => Err(WriteError::Finished {
                path: self.path.clone(),
            }),
        }
    }

    fn write_checked(
        &mut self,
        index: usize,
        log_time_ns: i64,
        publish_time_ns: i64,
        data: &[u8],
        recorded_sequence: Option<u32>,
    ) -> Result<(), WriteError> {
        if self.split_due(log_time_ns) {
            self.next_file()?;
        }
        let Some(file) = self.file.as_mut() else {
            return Err(WriteError::Finished {
                path: self.path.clone(),
            });
        };
        let topic = &mut self.topics[index];
        // `check` refused negative times, so these conversions are exact.
        let written = file.writer.write_to_known_channel(
            &MessageHeader {
                channel_id: file.channel_ids[index],
                sequence: recorded_sequence.unwrap_or(topic.sequence),
                log_time: log_time_ns.unsigned_abs(),
                publish_time: publish_time_ns.unsigned_abs(),
            },
            data,
        );
        if let Err(err) = written {
            let cause = with_causes(&err);
            let path = file.path.clone();
            if let Some(file) = self.file.take() {
                self.broken = Some(file.abandon(cause.clone()));
            }
            return Err(WriteError::Failed { path, cause });
        }
        if recorded_sequence.is_none() {
            topic.sequence = topic.sequence.wrapping_add(1);
        }
        topic.message_count += 1;
        topic.start_ns = Some(topic.start_ns.map_or(log_time_ns, |s| s.min(log_time_ns)));
        topic.end_ns = Some(topic.end_ns.map_or(log_time_ns, |e| e.max(log_time_ns)));
        file.counts[index] += 1;
        file.start_ns = Some(file.start_ns.map_or(log_time_ns, |s| s.min(log_time_ns)));
        file.end_ns = Some(file.end_ns.map_or(log_time_ns, |e| e.max(log_time_ns)));
        Ok(())
    }

    /// Whether a message logged at `log_time_ns` belongs in a new file.
    fn split_due(&self, log_time_ns: i64) -> bool {
        let Some(file) = &self.file else { return false };
        let Some(start_ns) = file.start_ns else {
            return false; // every file holds at least one message
        };
        let split = self.options.split;
        split
            .max_file_bytes
            .is_some_and(|max| file.written.load(Ordering::Relaxed) >= max)
            || split
                .max_file_duration_ns
                .is_some_and(|max| log_time_ns.saturating_sub(start_ns) >= max)
    }

    /// Completes the current file, describes the bag so far in `metadata.yaml`, and opens
    /// the next file.
    fn next_file(&mut self) -> Result<(), WriteError> {
        let Some(file) = self.file.take() else {
            return Err(WriteError::Finished {
                path: self.path.clone(),
            });
        };
        let (path, partial) = (file.path.clone(), file.partial.clone());
        let (channel_ids, counts) = (file.channel_ids.clone(), file.counts.clone());
        match file.complete() {
            Ok(summary) => self.done.push(summary),
            Err(cause) => {
                // What the file holds is saved by `finish`, as after a failed write.
                self.broken = Some(BrokenFile {
                    path: path.clone(),
                    partial,
                    channel_ids,
                    counts,
                    cause: cause.clone(),
                });
                return Err(WriteError::Failed { path, cause });
            }
        }
        self.write_metadata()?;
        let next = self.file_path(self.done.len());
        self.file = Some(self.open_file(next)?);
        Ok(())
    }

    /// `metadata.yaml` describing the completed files, if one was asked for.
    fn write_metadata(&self) -> Result<Option<PathBuf>, WriteError> {
        let Some(dir) = &self.options.rosbag2_metadata_dir else {
            return Ok(None);
        };
        let earlier = &self.options.earlier.files;
        let files: Vec<FileSummary> = earlier
            .iter()
            .map(|e| e.file.clone())
            .chain(self.done.iter().cloned())
            .collect();
        let (start_ns, end_ns) = time_bounds(&files);
        // Each topic once: this writer's, with what earlier files hold of it, then topics only
        // the earlier files have.
        let earlier_count = |name: &str| -> u64 {
            earlier
                .iter()
                .flat_map(|e| &e.topics)
                .filter(|t| t.name == name)
                .map(|t| t.message_count)
                .sum()
        };
        let mut topics: Vec<TopicEntry<'_>> = self
            .topics
            .iter()
            .map(|t| TopicEntry {
                name: &t.name,
                type_name: &t.type_name,
                type_hash: &t.type_hash,
                qos: t.qos,
                message_count: t.message_count + earlier_count(&t.name),
            })
            .collect();
        for t in earlier.iter().flat_map(|e| &e.topics) {
            if !topics.iter().any(|have| have.name == t.name) {
                topics.push(TopicEntry {
                    name: &t.name,
                    type_name: &t.type_name,
                    type_hash: &t.type_hash,
                    qos: t.qos,
                    message_count: earlier_count(&t.name),
                });
            }
        }
        let written = rosbag2_metadata::write(
            dir,
            &BagDescription {
                files: files
                    .iter()
                    .map(|f| FileEntry {
                        path: &f.path,
                        message_count: f.message_count,
                        start_ns: f.start_ns,
                        end_ns: f.end_ns,
                    })
                    .collect(),
                topics,
                start_ns,
                end_ns,
            },
        )?;
        Ok(Some(written))
    }

    /// Completes the bag (summary and footer of its file, synced to disk, moved to its final
    /// name), writes `metadata.yaml` if asked, and says what was written. Any later call on
    /// this writer fails with [`WriteError::Finished`].
    ///
    /// If writing failed, or completing the file does, the file is cut back to its last
    /// complete chunk and closed there instead: [`WriteError::StoppedEarly`] says how many
    /// messages it kept, [`WriteError::NothingWritten`] that it kept none and was removed.
    /// Only when even that fails is the `.partial` file left, for
    /// `eots bag recover`.
    pub fn finish(&mut self) -> Result<BagSummary, WriteError> {
        if let Some(file) = self.file.take() {
            let (path, partial) = (file.path.clone(), file.partial.clone());
            let (channel_ids, counts) = (file.channel_ids.clone(), file.counts.clone());
            match file.complete() {
                Ok(summary) => {
                    self.done.push(summary);
                    let metadata_path = self.write_metadata()?;
                    return Ok(self.summary(metadata_path));
                }
                Err(cause) => {
                    self.broken = Some(BrokenFile {
                        path,
                        partial,
                        channel_ids,
                        counts,
                        cause,
                    })
                }
            }
        }
        match self.broken.take() {
            Some(broken) => self.salvage(broken),
            None => Err(WriteError::Finished {
                path: self.path.clone(),
            }),
        }
    }

    /// Closes a file whose writing failed at its last complete record, corrects the counts to
    /// what it kept, and describes the bag as it now is.
    fn salvage(&mut self, broken: BrokenFile) -> Result<BagSummary, WriteError> {
        let BrokenFile {
            path,
            partial,
            channel_ids,
            counts,
            cause,
        } = broken;
        let (path, partial) = (path.as_path(), partial.as_path());
        let written: u64 = counts.iter().sum();
        let sealed = seal_in_place(partial).and_then(|sealed| {
            std::fs::rename(partial, path)?;
            sync_parent_dir(path);
            Ok(sealed)
        });
        let sealed = match sealed {
            Ok(sealed) => sealed,
            Err(seal_error) => {
                return Err(WriteError::Unsealed {
                    partial: partial.to_path_buf(),
                    cause,
                    seal_error: seal_error.to_string(),
                });
            }
        };
        let kept_in_file: u64 = sealed.messages.values().sum();
        if kept_in_file == 0 {
            // Nothing usable reached the file: leave no empty bag behind.
            let _ = std::fs::remove_file(path);
            sync_parent_dir(path);
            for (index, topic) in self.topics.iter_mut().enumerate() {
                let lost = counts.get(index).copied().unwrap_or(0);
                topic.message_count = topic.message_count.saturating_sub(lost);
            }
            let metadata = if self.done.is_empty() {
                None
            } else {
                self.write_metadata().err().map(|e| e.to_string())
            };
            return Err(WriteError::NothingWritten {
                path: path.to_path_buf(),
                cause,
                lost: written,
                earlier_files: self.done.len(),
                metadata_error: metadata,
            });
        }
        let mut kept = 0;
        for (index, topic) in self.topics.iter_mut().enumerate() {
            let Some(&channel_id) = channel_ids.get(index) else {
                continue;
            };
            let in_file = sealed.messages.get(&channel_id).copied().unwrap_or(0);
            let lost = counts
                .get(index)
                .copied()
                .unwrap_or(0)
                .saturating_sub(in_file);
            topic.message_count = topic.message_count.saturating_sub(lost);
            kept += in_file;
        }
        self.done.push(FileSummary {
            path: path.to_path_buf(),
            message_count: kept,
            start_ns: sealed.start_ns,
            end_ns: sealed.end_ns,
            bytes: sealed.bytes,
        });
        // Best effort: on a full disk even this small file may not fit.
        let metadata = self.write_metadata().err().map(|e| e.to_string());
        Err(WriteError::StoppedEarly {
            path: path.to_path_buf(),
            cause,
            kept,
            lost: written.saturating_sub(kept),
            metadata_error: metadata,
        })
    }

    fn summary(&self, metadata_path: Option<PathBuf>) -> BagSummary {
        let (start_ns, end_ns) = time_bounds(&self.done);
        BagSummary {
            path: self.path().to_path_buf(),
            files: self.done.clone(),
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
            bytes: self.done.iter().map(|f| f.bytes).sum(),
        }
    }
}

/// An error and its sources on one line: the mcap crate's I/O error hides which one it was
/// (a full disk, a file-size limit) in its source.
fn with_causes(err: &dyn std::error::Error) -> String {
    let mut text = err.to_string();
    let mut source = err.source();
    while let Some(cause) = source {
        let more = cause.to_string();
        if !text.contains(&more) {
            text = format!("{text}: {more}");
        }
        source = cause.source();
    }
    text
}

fn time_bounds(files: &[FileSummary]) -> (Option<i64>, Option<i64>) {
    (
        files.iter().filter_map(|f| f.start_ns).min(),
        files.iter().filter_map(|f| f.end_ns).max(),
    )
}

impl OpenFile {
    /// Gives up on this file after a failed write. The MCAP writer is dropped (it cannot
    /// complete the file); what reached the disk is sealed later by `finish`.
    fn abandon(self, cause: String) -> BrokenFile {
        let OpenFile {
            path,
            partial,
            writer,
            channel_ids,
            counts,
            ..
        } = self;
        drop(writer);
        BrokenFile {
            path,
            partial,
            channel_ids,
            counts,
            cause,
        }
    }

    /// Declares `topic` (the next topic index) in this file: its type's schema once, then its
    /// channel.
    fn declare(
        &mut self,
        topic: &Topic,
        types: &BTreeMap<String, TypeSchema>,
    ) -> Result<(), WriteError> {
        // The I/O error inside (a full disk, a file-size limit) is only in its source.
        let mcap_err = |err: mcap::McapError| match err {
            mcap::McapError::Io(_) => WriteError::Failed {
                path: self.path.clone(),
                cause: with_causes(&err),
            },
            _ => WriteError::Mcap {
                path: self.path.clone(),
                message: with_causes(&err),
            },
        };
        let schema_id = match self.schema_ids.get(&topic.type_name) {
            Some(&id) => id,
            None => {
                let schema = &types[&topic.type_name].schema;
                let id = self
                    .writer
                    .add_schema(&topic.type_name, "ros2msg", schema.as_bytes())
                    .map_err(mcap_err)?;
                self.schema_ids.insert(topic.type_name.clone(), id);
                id
            }
        };
        let metadata = BTreeMap::from([
            ("offered_qos_profiles".to_string(), topic.qos.to_yaml()),
            ("topic_type_hash".to_string(), topic.type_hash.clone()),
        ]);
        let channel_id = self
            .writer
            .add_channel(schema_id, &topic.name, "cdr", &metadata)
            .map_err(mcap_err)?;
        self.channel_ids.push(channel_id);
        self.counts.push(0);
        Ok(())
    }

    /// Summary and footer, synced, renamed to the final path. On error the file is left as
    /// `.partial` (the error says why), for the caller to salvage.
    fn complete(self) -> Result<FileSummary, String> {
        let OpenFile {
            path,
            partial,
            mut writer,
            start_ns,
            end_ns,
            counts,
            ..
        } = self;
        writer.finish().map_err(|err| with_causes(&err))?;
        let file = writer
            .into_inner()
            .inner
            .into_inner()
            .map_err(|err| err.into_error().to_string())?;
        file.sync_all().map_err(|err| err.to_string())?;
        let bytes = file.metadata().map_err(|err| err.to_string())?.len();
        drop(file);
        std::fs::rename(&partial, &path).map_err(|err| err.to_string())?;
        sync_parent_dir(&path);
        Ok(FileSummary {
            path,
            message_count: counts.iter().sum(),
            start_ns,
            end_ns,
            bytes,
        })
    }
}

impl BagWriter {
    /// Gives up on the bag: removes the file being written (or whose writing failed), so
    /// nothing half-written is left. Files already completed stay, as metadata.yaml lists them.
    /// Later calls fail with [`WriteError::Finished`].
    pub fn discard(&mut self) {
        if let Some(file) = self.file.take() {
            let partial = file.partial.clone();
            drop(file);
            let _ = std::fs::remove_file(&partial);
        }
        if let Some(broken) = self.broken.take() {
            let _ = std::fs::remove_file(&broken.partial);
        }
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if let Some(file) = self.file.take() {
            // Not finished: the mcap writer completes the partial file on drop, which we then
            // remove rather than leave something that looks like a whole recording. Files
            // already completed stay: they are whole, and metadata.yaml lists them.
            let partial = file.partial.clone();
            drop(file);
            let _ = std::fs::remove_file(&partial);
        }
        // A broken file's `.partial` stays for `eots bag recover` if it holds a complete
        // chunk; without one it holds nothing recoverable, only bytes that look like a bag.
        if let Some(broken) = self.broken.take()
            && !holds_a_chunk(&broken.partial)
        {
            let _ = std::fs::remove_file(&broken.partial);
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
