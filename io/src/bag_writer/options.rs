//! What a [`BagWriter`](super::BagWriter) is asked to write, and what it reports it wrote.

use std::path::PathBuf;

use mcap::WriteOptions;

use crate::qos::OfferedQos;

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
    pub(super) writer: u64,
    pub(super) index: usize,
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

/// A complete file of the bag written before this writer, as its summary section describes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EarlierFile {
    pub file: FileSummary,
    /// Its topics, with their messages in this file.
    pub topics: Vec<EarlierTopic>,
}

/// One topic of an [`EarlierFile`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EarlierTopic {
    pub name: String,
    pub type_name: String,
    pub type_hash: String,
    pub qos: OfferedQos,
    pub message_count: u64,
}

/// What [`earlier_files`] found of the bag at a path, and did to it.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Resumption {
    /// Complete files, in the bag's order (unsplit name first, then `_0`, `_1`, ...).
    pub files: Vec<EarlierFile>,
    /// Index of the first file the new writer writes (`stem_<index>.mcap`).
    pub next_index: usize,
    /// Unfinished files saved by recovery: (the `.partial`, messages kept, messages lost).
    pub recovered: Vec<(PathBuf, u64, u64)>,
}
