//! What every storage reader (MCAP, rosbag2 sqlite3) gives the layers above it, whatever the
//! storage: the topics a file declares, what it holds, and the checks they all make. As in
//! rosbag2, storage knows files and records; `imu_topic` above picks the topic and the stamps.

use eots_msgs::sensor_msgs::Imu;

use crate::{ReadErrorKind, TopicInfo};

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
    pub fn is_imu(&self) -> bool {
        self.type_name == Imu::TYPE_NAME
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
}
