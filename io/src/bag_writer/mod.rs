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

mod file;
mod names;
mod options;
mod salvage;
mod split;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use eots_msgs::{RosMessage, try_encode_cdr};
use mcap::records::MessageHeader;

use crate::WriteError;
use crate::mcap_file::holds_a_chunk;
use crate::qos::OfferedQos;
use crate::rosbag2_metadata::{self, BagDescription, FileEntry, TopicEntry};

use file::{BrokenFile, OpenFile, sync_parent_dir, with_causes};
pub(crate) use names::check_topic_name;
use names::type_name_problem;
pub use options::*;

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

fn time_bounds(files: &[FileSummary]) -> (Option<i64>, Option<i64>) {
    (
        files.iter().filter_map(|f| f.start_ns).min(),
        files.iter().filter_map(|f| f.end_ns).max(),
    )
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writer_can_move_to_a_recorder_thread() {
        fn is_send<T: Send>() {}
        is_send::<BagWriter>();
    }
}
