//! Flight-log input and disturbance output for EOTS line-of-sight stabilization.
//!
//! Reading turns whatever the drone or the bench recorded into one [`RateSeries`] of body angular
//! rate: `sensor_msgs/msg/Imu` from an MCAP file, a rosbag2 bag directory (MCAP or sqlite3
//! storage, split bags included) or a rosbag2 `.db3` file; `sensor_combined` or
//! `vehicle_angular_velocity` from a PX4 ULog; or a EuRoC `imu0.csv`. Like rosbag2, storage
//! readers know files and a thin layer above them picks the topic and the time stamps.
//! Readers decode faithfully: validating the series (NaN, monotonic time) is `eots-core`'s job.
//!
//! Writing produces what ROS 2 tools expect: [`BagWriter`] writes a rosbag2-compatible MCAP of
//! any topics and types (with `metadata.yaml` on request), [`ImuMcapWriter`] the one-topic Imu
//! case on top of it, [`write_rate_csv`] the EuRoC-style CSV our readers read back.
//!
//! ```no_run
//! use std::path::Path;
//! use eots_io::{read_flight_log, bag_info, ImuMcapWriter, ReadOptions};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let info = bag_info(Path::new("flight_bag"))?;
//! for topic in &info.topics {
//!     println!("{} {} ({} messages)", topic.name, topic.type_name, topic.message_count);
//! }
//!
//! let log = read_flight_log(Path::new("flight_bag"), &ReadOptions::default(), &mut |_, _| {})?;
//! println!("{} samples of {} from {}", log.series.len(), log.source, log.format);
//!
//! let mut out = ImuMcapWriter::new(Path::new("disturbance.mcap"), "/imu", "base_link")?;
//! for (i, t_ns) in log.series.t_ns.iter().enumerate() {
//!     let xyz = [0, 1, 2].map(|axis| log.series.rate_rad_s[axis][i]);
//!     out.write(*t_ns, xyz)?;
//! }
//! let written = out.finish()?;
//! # let _ = written;
//! # Ok(())
//! # }
//! ```

mod bag_resume;
mod bag_writer;
mod csv_lines;
mod csv_writer;
mod detect;
mod error;
mod euroc_csv;
mod gimbal_config_file;
mod guard;
mod imu_topic;
mod mcap_file;
mod mcap_storage;
mod mcap_writer;
mod partial;
mod progress;
mod qos;
mod recover;
mod rosbag2_metadata;
mod sqlite_storage;
mod storage;
mod storage_open;
mod topic_messages;
mod ulog;

use std::fmt;
use std::path::{Path, PathBuf};

use eots_core::series::RateSeries;
use storage_open::{StorageBytes, open_storage};

pub use bag_resume::earlier_files;
pub use bag_writer::{
    BagSummary, BagWriter, BagWriterOptions, ChunkCompression, FileSummary, SplitPolicy, TopicId,
    TopicSummary,
};
pub use bag_writer::{EarlierFile, EarlierTopic, Resumption};
pub use csv_lines::{CsvLine, CsvLineError, CsvLines, NumberedLine};
pub use csv_writer::write_rate_csv;
pub use detect::detect_format;
pub use error::{ReadError, ReadErrorKind, WriteError};
pub use gimbal_config_file::{
    EMBEDDED_PAPER_PROFILE, LoadedConfig, PAPER_CONFIG, load_gimbal_config, load_profile,
};
pub use guard::silence_parser_panics;
pub use mcap_writer::ImuMcapWriter;
pub use partial::write_file_atomically;
pub use qos::{Durability, History, OFFERED_QOS_PROFILES, OfferedQos, Reliability};
pub use recover::{
    DropReason, Dropped, MAX_RECORD_BYTES, RecoverError, RecoverOptions, RecoveryReport,
    recover_mcap, recover_mcap_with,
};
pub use topic_messages::read_topic;

/// The kinds of input [`read_flight_log`] understands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InputFormat {
    /// A single `.mcap` file (rosbag2's default storage since Iron).
    Mcap,
    /// A rosbag2 bag directory: `metadata.yaml` plus one or more `.mcap` or `.db3` files.
    Rosbag2Dir,
    /// A single rosbag2 sqlite3 `.db3` file.
    Sqlite3,
    /// EuRoC MAV `imu0.csv`: ns timestamp, gyro x/y/z rad/s, optional accelerometer.
    EurocCsv,
    /// PX4 ULog `.ulg`.
    Ulog,
}

impl fmt::Display for InputFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            InputFormat::Mcap => "MCAP",
            InputFormat::Rosbag2Dir => "rosbag2 directory",
            InputFormat::Sqlite3 => "rosbag2 sqlite3 file",
            InputFormat::EurocCsv => "EuRoC CSV",
            InputFormat::Ulog => "PX4 ULog",
        })
    }
}

/// Which PX4 uORB stream holds the angular rate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum UlogTopic {
    /// `sensor_combined.gyro_rad`: the raw (calibrated, not filtered) gyro, at the IMU rate.
    #[default]
    SensorCombined,
    /// `vehicle_angular_velocity.xyz`: what the rate controller uses, bias-corrected and
    /// filtered; stamped with `timestamp_sample` when the log has it.
    VehicleAngularVelocity,
}

impl UlogTopic {
    /// The uORB topic name.
    pub fn topic_name(self) -> &'static str {
        match self {
            UlogTopic::SensorCombined => "sensor_combined",
            UlogTopic::VehicleAngularVelocity => "vehicle_angular_velocity",
        }
    }
}

impl fmt::Display for UlogTopic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            UlogTopic::SensorCombined => "sensor_combined.gyro_rad",
            UlogTopic::VehicleAngularVelocity => "vehicle_angular_velocity.xyz",
        })
    }
}

/// Which clock stamps the samples of a bag.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum StampSource {
    /// `header.stamp` of each Imu message: when the IMU sampled. If every stamp is zero (a
    /// publisher that never set it), the log time is used instead and [`FlightLog::notes`] says so.
    #[default]
    Header,
    /// The bag's receive (log) time: when the recorder got the message.
    Log,
}

/// How to read a flight log. The default reads the only Imu topic by header stamp, or
/// `sensor_combined` from a ULog.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Imu topic to read from a bag; needed only when there are several.
    pub topic: Option<String>,
    pub ulog_topic: UlogTopic,
    pub stamp: StampSource,
    /// Also keep the CDR bytes of every Imu message read from a bag, in series order, for a
    /// player that republishes them as recorded ([`FlightLog::messages`]).
    pub keep_messages: bool,
}

/// The angular rate read from one flight log.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightLog {
    pub path: PathBuf,
    pub format: InputFormat,
    /// The topic or ULog field actually read, e.g. `/imu` or `sensor_combined.gyro_rad`.
    pub source: String,
    pub series: RateSeries,
    /// Things a user should know about how the series was obtained (e.g. a stamp fallback).
    pub notes: Vec<String>,
    /// With [`ReadOptions::keep_messages`] and a bag: each sample's message as recorded (CDR
    /// with its encapsulation header), `messages[i]` for sample `i`. Empty otherwise.
    pub messages: Vec<Vec<u8>>,
}

/// One topic of a bag, as `ros2 bag info` lists it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct TopicInfo {
    pub name: String,
    /// `pkg/msg/Type`; empty when an MCAP channel has no schema.
    pub type_name: String,
    pub serialization_format: String,
    pub message_count: u64,
}

/// What a bag holds, as `ros2 bag info` shows it. Counts come from reading every message.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct BagInfo {
    pub path: PathBuf,
    pub format: InputFormat,
    /// The storage files read, in order.
    pub files: Vec<PathBuf>,
    /// Sorted by name.
    pub topics: Vec<TopicInfo>,
    pub message_count: u64,
    /// Earliest and latest log (receive) time, ns; `None` without messages.
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
    /// Whether every message of every file was read (and so checked, chunk CRCs included);
    /// else some counts are the files' own index ([`bag_info_indexed`]).
    pub verified: bool,
}

/// Reads the body angular rate from a flight log of any supported format.
///
/// `progress(done, total)` is called now and then with bytes (or messages) done and the total,
/// 0 when unknown, and once at the end.
pub fn read_flight_log(
    path: &Path,
    opts: &ReadOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<FlightLog, ReadError> {
    let format = detect_format(path)?;
    let mut progress = progress::Progress::new(progress);
    let read = match format {
        InputFormat::Mcap | InputFormat::Sqlite3 | InputFormat::Rosbag2Dir => {
            let files = storage_files(path, format)?;
            let mut opened = files
                .iter()
                .map(|f| open_storage(f.kind, StorageBytes::File(&f.path)))
                .collect::<Result<Vec<_>, _>>()?;
            imu_topic::read_bag(path, &mut opened, opts, &mut progress)?
        }
        InputFormat::EurocCsv => euroc_csv::read(path, &mut progress)?,
        InputFormat::Ulog => ulog::read(path, opts.ulog_topic, &mut progress)?,
    };
    progress.finish();
    Ok(FlightLog::new(path, format, read))
}

/// [`read_flight_log`] of one file's bytes in memory (an MCAP or rosbag2 sqlite3 file, a PX4
/// ULog, or, for a `name` ending in `.csv`, EuRoC CSV): the same readers, no file system.
/// `name` is what errors and the result call the input.
pub fn read_flight_log_bytes(
    name: &Path,
    bytes: &[u8],
    opts: &ReadOptions,
) -> Result<FlightLog, ReadError> {
    let format = detect::detect_bytes(name, bytes)?;
    let mut quiet = |_: u64, _: u64| {};
    let mut progress = progress::Progress::new(&mut quiet);
    let read = match format {
        InputFormat::Mcap | InputFormat::Sqlite3 => {
            let mut opened = vec![open_storage(
                storage_kind(format),
                StorageBytes::Memory { name, data: bytes },
            )?];
            imu_topic::read_bag(name, &mut opened, opts, &mut progress)?
        }
        InputFormat::EurocCsv => {
            euroc_csv::read_from(name, bytes, bytes.len() as u64, &mut progress)?
        }
        InputFormat::Ulog => {
            // The ULog parser's stream owns its source: a copy of the bytes.
            let source = std::io::Cursor::new(bytes.to_vec());
            ulog::read_from(
                name,
                source,
                bytes.len() as u64,
                opts.ulog_topic,
                &mut progress,
            )?
        }
        InputFormat::Rosbag2Dir => unreachable!("bytes are one file"),
    };
    Ok(FlightLog::new(name, format, read))
}

/// Lists the topics of an MCAP file, a rosbag2 `.db3` file or a rosbag2 bag directory, reading
/// every message (and so checking every chunk CRC) to count them.
pub fn bag_info(path: &Path) -> Result<BagInfo, ReadError> {
    bag_listing(path, true)
}

/// [`bag_info`] from each file's own index where it has one (an MCAP file's summary
/// statistics: milliseconds on any bag, as `ros2 bag info` and rosbags read it), reading every
/// message only of a file without one. Damage inside a chunk goes unseen: [`bag_info`] finds it.
pub fn bag_info_indexed(path: &Path) -> Result<BagInfo, ReadError> {
    bag_listing(path, false)
}

fn bag_listing(path: &Path, verify: bool) -> Result<BagInfo, ReadError> {
    let format = detect_format(path)?;
    if matches!(format, InputFormat::EurocCsv | InputFormat::Ulog) {
        return Err(ReadError::new(path, ReadErrorKind::NotABag { format }));
    }
    let files = storage_files(path, format)?;
    let mut parts = Vec::with_capacity(files.len());
    for f in &files {
        let mut storage = open_storage(f.kind, StorageBytes::File(&f.path))?;
        parts.push(if verify {
            storage.info()?
        } else {
            storage.indexed_info()?
        });
    }
    Ok(BagInfo::of_parts(
        path,
        format,
        files.iter().map(|f| f.path.clone()).collect(),
        parts,
    ))
}

/// [`bag_info`] of one MCAP or rosbag2 sqlite3 file's bytes in memory.
pub fn bag_info_bytes(name: &Path, bytes: &[u8]) -> Result<BagInfo, ReadError> {
    let format = detect::detect_bytes(name, bytes)?;
    if matches!(format, InputFormat::EurocCsv | InputFormat::Ulog) {
        return Err(ReadError::new(name, ReadErrorKind::NotABag { format }));
    }
    let part = open_storage(
        storage_kind(format),
        StorageBytes::Memory { name, data: bytes },
    )?
    .info()?;
    Ok(BagInfo::of_parts(
        name,
        format,
        vec![name.to_path_buf()],
        vec![part],
    ))
}

impl FlightLog {
    fn new(path: &Path, format: InputFormat, read: ReadSeries) -> Self {
        FlightLog {
            path: path.to_path_buf(),
            format,
            source: read.source,
            series: read.series,
            notes: read.notes,
            messages: read.messages,
        }
    }
}

impl BagInfo {
    /// The bag's listing from what each of its storage files holds.
    fn of_parts(
        path: &Path,
        format: InputFormat,
        files: Vec<PathBuf>,
        parts: Vec<storage::StorageInfo>,
    ) -> Self {
        let mut info = BagInfo {
            path: path.to_path_buf(),
            format,
            files,
            topics: Vec::new(),
            message_count: 0,
            start_ns: None,
            end_ns: None,
            verified: true,
        };
        for part in parts {
            info.verified &= part.verified;
            info.message_count += part.message_count;
            info.start_ns = min_opt(info.start_ns, part.start_ns);
            info.end_ns = max_opt(info.end_ns, part.end_ns);
            for topic in part.topics {
                match info.topics.iter_mut().find(|t| t.name == topic.name) {
                    Some(known) => known.message_count += topic.message_count,
                    None => info.topics.push(topic),
                }
            }
        }
        info.topics.sort_by(|a, b| a.name.cmp(&b.name));
        info
    }
}

/// The storage plugin of a single-file format.
fn storage_kind(format: InputFormat) -> StorageKind {
    match format {
        InputFormat::Sqlite3 => StorageKind::Sqlite3,
        _ => StorageKind::Mcap,
    }
}

fn min_opt(a: Option<i64>, b: Option<i64>) -> Option<i64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

fn max_opt(a: Option<i64>, b: Option<i64>) -> Option<i64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    }
}

/// A storage file of a bag and the plugin that reads it.
#[derive(Debug, Clone)]
pub(crate) struct StorageFile {
    pub path: PathBuf,
    pub kind: StorageKind,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum StorageKind {
    Mcap,
    Sqlite3,
}

/// The storage files behind a bag path: the file itself, or the files metadata.yaml lists.
fn storage_files(path: &Path, format: InputFormat) -> Result<Vec<StorageFile>, ReadError> {
    match format {
        InputFormat::Mcap | InputFormat::Sqlite3 => Ok(vec![StorageFile {
            path: path.to_path_buf(),
            kind: storage_kind(format),
        }]),
        _ => rosbag2_metadata::storage_files(&detect::bag_dir(path)),
    }
}

/// What a reader hands back before it becomes a [`FlightLog`].
pub(crate) struct ReadSeries {
    pub source: String,
    pub series: RateSeries,
    pub notes: Vec<String>,
    /// Raw messages, when kept (bags only).
    pub messages: Vec<Vec<u8>>,
}
