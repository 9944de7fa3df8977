//! The crate's two error types. A [`ReadError`] prints as one line, `file: problem`, because the
//! CLI shows it as is and a flight log's user must see which file and what to do.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::InputFormat;

/// A flight log could not be read. `Display` is a single line naming the file and the problem.
#[derive(Debug)]
pub struct ReadError {
    path: PathBuf,
    kind: ReadErrorKind,
}

impl ReadError {
    pub(crate) fn new(path: &Path, kind: ReadErrorKind) -> Self {
        ReadError {
            path: path.to_path_buf(),
            kind,
        }
    }

    /// The file (or bag directory) the problem is in.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn kind(&self) -> &ReadErrorKind {
        &self.kind
    }
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let text = format!("{}: {}", self.path.display(), self.kind);
        f.write_str(&one_line(&text))
    }
}

impl std::error::Error for ReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            ReadErrorKind::Io(err) => Some(err),
            ReadErrorKind::Decode { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// Newlines from third-party messages would break the one-line promise.
fn one_line(text: &str) -> String {
    text.split(['\n', '\r'])
        .map(str::trim)
        .filter(|part| !part.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// `a, b, c`, or `(none)`.
fn list(items: &[String]) -> String {
    if items.is_empty() {
        "(none)".to_string()
    } else {
        items.join(", ")
    }
}

/// What went wrong; the file is in [`ReadError`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadErrorKind {
    #[error("no such file or directory")]
    NotFound,
    #[error("cannot read: {0}")]
    Io(#[source] std::io::Error),
    #[error("file is empty")]
    Empty,
    #[error(
        "not a flight log this tool reads (expected an MCAP or rosbag2 .db3 file, a rosbag2 bag \
         directory with metadata.yaml, a PX4 .ulg or a EuRoC .csv)"
    )]
    UnknownFormat,
    #[error("directory has no metadata.yaml, so it is not a rosbag2 bag{}", hint_files(.bag_files))]
    NotABagDirectory { bag_files: Vec<String> },
    #[error("truncated or corrupt MCAP ({0})")]
    Mcap(String),
    #[error("truncated or corrupt rosbag2 sqlite3 database ({0})")]
    Sqlite(String),
    #[error("truncated or corrupt ULog ({0})")]
    Ulog(String),
    #[error("bad rosbag2 metadata.yaml ({0})")]
    Metadata(String),
    #[error("metadata.yaml lists '{listed}', which is not in the bag directory")]
    MissingBagFile { listed: String },
    #[error("bag uses {what}, which is not supported; decompress it first (ros2 bag decompress)")]
    CompressedBag { what: String },
    #[error("a {format} has no topics to list")]
    NotABag { format: InputFormat },
    #[error(
        "topic '{topic}' has serialization format '{format}'; only 'cdr' (what ROS 2 RMWs write) \
         is supported"
    )]
    UnsupportedSerialization { topic: String, format: String },
    #[error("topic '{topic}' is {type_name}, not sensor_msgs/msg/Imu (nor eots_msgs/msg/ImuBatch)")]
    WrongType { topic: String, type_name: String },
    #[error("no sensor_msgs/msg/Imu topic named '{topic}'; Imu topics: {}", list(.imu_topics))]
    UnknownTopic {
        topic: String,
        imu_topics: Vec<String>,
    },
    #[error(
        "several sensor_msgs/msg/Imu topics ({}); choose one with --topic",
        list(.imu_topics)
    )]
    AmbiguousTopic { imu_topics: Vec<String> },
    #[error("no sensor_msgs/msg/Imu topic; topics: {}", list(.topics))]
    NoImuTopic {
        /// `name (type)` of every topic in the log.
        topics: Vec<String>,
    },
    #[error("{what} has no samples")]
    NoSamples { what: String },
    #[error("no {type_name} messages on '{topic}'; topics: {}", list(.topics))]
    TopicMissing {
        topic: String,
        type_name: String,
        /// `name (type)` of every topic in the bag.
        topics: Vec<String>,
    },
    #[error("topic '{topic}' is {found}, not {expected}")]
    TopicType {
        topic: String,
        found: String,
        expected: String,
    },
    #[error("message {index} on '{topic}' is not a valid {type_name} ({error})")]
    DecodeAs {
        topic: String,
        type_name: String,
        index: u64,
        #[source]
        error: eots_msgs::CdrError,
    },
    #[error(
        "sample {index} on '{topic}': an eots_msgs/msg/ImuBatch whose stamp, angular_velocity and orientation arrays differ in length"
    )]
    BadBatch { topic: String, index: u64 },
    #[error("message {index} on '{topic}' is not a valid sensor_msgs/msg/Imu ({error})")]
    Decode {
        topic: String,
        /// 0-based position among the topic's messages.
        index: u64,
        #[source]
        error: eots_msgs::CdrError,
    },
    #[error("message {index} on '{topic}' has log time {log_time_ns} ns, beyond i64")]
    LogTimeOutOfRange {
        topic: String,
        index: u64,
        log_time_ns: u64,
    },
    #[error("line {line}: {problem}")]
    Csv { line: u64, problem: String },
    #[error("ULog has no {wanted} messages; it logs: {}", list(.available))]
    UlogTopicMissing {
        wanted: String,
        available: Vec<String>,
    },
    #[error("{stream}: {problem}")]
    UlogField { stream: String, problem: String },
    /// A dependency panicked on this input; caught so the caller gets an error, not a crash.
    #[error("file is probably corrupt: the {parser} parser failed ({message})")]
    ParserPanicked {
        parser: &'static str,
        message: String,
    },
}

fn hint_files(files: &[String]) -> String {
    if files.is_empty() {
        String::new()
    } else {
        format!("; pass one of its files instead: {}", files.join(", "))
    }
}

/// Output could not be written. `Display` names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: MCAP writer failed: {message}", path.display())]
    Mcap { path: PathBuf, message: String },
    #[error(
        "{}: sample time {t_ns} ns is negative; MCAP log times are unsigned, shift the series to \
         start at or after 0",
        path.display()
    )]
    NegativeTime { path: PathBuf, t_ns: i64 },
    #[error("{}: {source}", path.display())]
    TimeOutOfRange {
        path: PathBuf,
        #[source]
        source: eots_msgs::builtin_interfaces::TimeRangeError,
    },
    /// The name breaks ROS 2's rules for a fully qualified topic name; `reason` says which.
    #[error(
        "{}: topic '{}' is not a valid ROS 2 topic name: {reason}",
        path.display(),
        topic.escape_debug()
    )]
    InvalidTopic {
        path: PathBuf,
        topic: String,
        reason: &'static str,
    },
    #[error("{}: topic '{topic}' was already added to this bag", path.display())]
    DuplicateTopic { path: PathBuf, topic: String },
    /// A message type name or type hash a bag cannot carry.
    #[error(
        "{}: topic '{topic}' has an invalid message type '{}': {reason}",
        path.display(),
        type_name.escape_debug()
    )]
    InvalidType {
        path: PathBuf,
        topic: String,
        type_name: String,
        reason: &'static str,
    },
    /// A second topic declares a type already in the bag with a different schema or hash.
    #[error(
        "{}: topic '{topic}' declares {type_name} with a different {what} than an earlier topic \
         of that type; one bag holds one definition per type",
        path.display()
    )]
    ConflictingType {
        path: PathBuf,
        topic: String,
        type_name: String,
        /// `schema` or `type hash`.
        what: &'static str,
    },
    #[error("{}: topic id does not belong to this writer", path.display())]
    UnknownTopicId { path: PathBuf },
    #[error("{}: message for topic '{topic}' cannot be CDR-encoded: {source}", path.display())]
    Encode {
        path: PathBuf,
        topic: String,
        #[source]
        source: eots_msgs::CdrError,
    },
    #[error("{}: writer already finished", path.display())]
    Finished { path: PathBuf },
    /// Writing the file failed (a full disk, a file-size limit); the bag takes no more.
    #[error("{}: writing failed: {cause}", path.display())]
    Failed { path: PathBuf, cause: String },
    /// After a failed write, the file was cut back to its last complete record and closed
    /// there: a valid MCAP holding `kept` messages.
    #[error(
        "{}: writing failed ({cause}); the file was closed at its last complete chunk and is \
         readable: {kept} messages kept, {lost} lost{}",
        path.display(),
        metadata_error.as_ref().map(|e| format!(" (metadata.yaml not updated: {e})")).unwrap_or_default()
    )]
    StoppedEarly {
        path: PathBuf,
        cause: String,
        kept: u64,
        lost: u64,
        metadata_error: Option<String>,
    },
    /// A write failed before any message reached the file, so it was removed: an empty bag is
    /// not left behind. Files of a split bag completed before it stay.
    #[error(
        "{}: writing failed ({cause}) before any message reached the file, so it was removed: \
         {lost} messages lost{}{}",
        path.display(),
        if *earlier_files > 0 { format!("; the bag's {earlier_files} earlier files are complete") } else { String::new() },
        metadata_error.as_ref().map(|e| format!(" (metadata.yaml not updated: {e})")).unwrap_or_default()
    )]
    NothingWritten {
        path: PathBuf,
        cause: String,
        lost: u64,
        earlier_files: usize,
        metadata_error: Option<String>,
    },
    /// After a failed write, the file could not even be closed where it stands.
    #[error(
        "{}: writing failed ({cause}) and the file could not be closed ({seal_error}); \
         `eots bag recover` restores its complete chunks",
        partial.display()
    )]
    Unsealed {
        partial: PathBuf,
        cause: String,
        seal_error: String,
    },
    #[error("{}: frame_id must not contain a NUL character", path.display())]
    InvalidFrameId { path: PathBuf },
    #[error("{}: {what}", path.display())]
    InvalidSeries { path: PathBuf, what: String },
}
