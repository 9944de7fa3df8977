//! What every storage reader (MCAP, rosbag2 sqlite3) gives the layers above it, whatever the
//! storage: the topics a file declares, what it holds, and the checks they all make. As in
//! rosbag2, storage knows files and records; `imu_topic` above picks the topic and the stamps.

use std::path::Path;

use eots_msgs::eots_msgs::ImuBatch;
use eots_msgs::sensor_msgs::Imu;

use crate::progress::Progress;
use crate::{ReadError, ReadErrorKind, TopicInfo};

/// The serialization format ROS 2 RMWs write; the only one we decode.
pub(crate) const CDR: &str = "cdr";

/// A topic as a storage file declares it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct TopicDesc {
    pub name: String,
    pub type_name: String,
    pub serialization_format: String,
}

impl TopicDesc {
    /// An IMU stream: `sensor_msgs/msg/Imu`, or its samples a batch per message
    /// (`eots_msgs/msg/ImuBatch`, the suite's lockstep disturbance).
    pub fn is_imu(&self) -> bool {
        self.type_name == Imu::TYPE_NAME || self.is_imu_batch()
    }

    pub fn is_imu_batch(&self) -> bool {
        self.type_name == ImuBatch::TYPE_NAME
    }
}

pub(crate) fn check_format(topic: &TopicDesc) -> Result<(), ReadErrorKind> {
    if topic.serialization_format == CDR {
        Ok(())
    } else {
        Err(ReadErrorKind::UnsupportedSerialization {
            topic: topic.name.clone(),
            format: topic.serialization_format.clone(),
        })
    }
}

/// Converts an MCAP log time, which is unsigned, to our signed nanoseconds.
pub(crate) fn log_time_ns(topic: &str, index: usize, log_time: u64) -> Result<i64, ReadErrorKind> {
    i64::try_from(log_time).map_err(|_| ReadErrorKind::LogTimeOutOfRange {
        topic: topic.to_string(),
        index: index as u64,
        log_time_ns: log_time,
    })
}

/// What one storage file holds, for [`crate::bag_info`].
pub(crate) struct StorageInfo {
    pub topics: Vec<TopicInfo>,
    pub message_count: u64,
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
    /// Whether every message was read (and so checked); else the counts are the file's own
    /// index (MCAP's summary statistics).
    pub verified: bool,
}

/// What [`StorageReader::read_messages`] hands on per message: its topic, log (receive) time
/// in ns, CDR payload.
pub(crate) type OnMessage<'a> = dyn FnMut(&TopicDesc, i64, &[u8]) -> Result<(), ReadErrorKind> + 'a;

/// A storage file opened for reading, on disk or in memory: what each storage plugin (MCAP,
/// rosbag2 sqlite3) gives the message layer above it, as rosbag2's storage interface does. The
/// plugin knows records and files; which topic to read and which stamps to use is decided above.
pub(crate) trait StorageReader {
    /// The file's name, for errors.
    fn name(&self) -> &Path;

    /// Its length in bytes, for progress.
    fn len_bytes(&self) -> u64;

    /// The topics the file declares before any message is read (sqlite3: its `topics` table;
    /// MCAP: the summary section), `None` when only reading every message tells (an MCAP file
    /// without a usable summary).
    fn declared_topics(&mut self) -> Result<Option<Vec<TopicDesc>>, ReadError>;

    /// Calls `on_message` for every message of a topic `wanted` accepts, in storage order
    /// (MCAP: file order; sqlite3: topic by topic, each by time), checking what the storage
    /// checks (MCAP: every CRC to the end magic). A storage that cannot select reads everything
    /// and skips the rest. Progress is in bytes of this file. Returns every topic the file
    /// holds, read or not, in order of first appearance.
    fn read_messages(
        &mut self,
        wanted: &dyn Fn(&TopicDesc) -> bool,
        progress: &mut Progress,
        on_message: &mut OnMessage,
    ) -> Result<Vec<TopicDesc>, ReadError>;

    /// Counts every message per topic, reading each one (so damage anywhere is found), like
    /// `ros2 bag info`. Refuses a topic that is not CDR.
    fn info(&mut self) -> Result<StorageInfo, ReadError>;

    /// The same from the file's own index where it has one (MCAP: the summary's statistics,
    /// milliseconds on any bag, as rosbag2's and rosbags' readers do), else [`info`](Self::info).
    fn indexed_info(&mut self) -> Result<StorageInfo, ReadError> {
        self.info()
    }
}
