//! A rosbag2-compatible MCAP of `sensor_msgs/msg/Imu` carrying an angular rate: a
//! [`BagWriter`] with one Imu topic, offered with rclcpp's default QoS.

use std::path::Path;

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;

use crate::WriteError;
use crate::bag_writer::{BagWriter, BagWriterOptions, TopicId, check_topic_name};
use crate::qos::OfferedQos;

/// Writes Imu messages carrying an angular rate to an MCAP file.
///
/// The file is written as `<name>.partial` beside `path` and renamed to `path` by
/// [`finish`](Self::finish), so `path` only ever holds a complete MCAP. Dropping the writer
/// without `finish` (an error, a panic, a failed write) deletes the partial file: nothing
/// claims to be a bag that is not. If the process is killed, the `.partial` file stays, named
/// as what it is.
pub struct ImuMcapWriter {
    bag: BagWriter,
    topic: TopicId,
    frame_id: String,
}

impl ImuMcapWriter {
    /// Starts an MCAP at `path` with one channel, `topic` (e.g. `/imu`), whose messages carry
    /// `frame_id` in their header.
    pub fn new(path: &Path, topic: &str, frame_id: &str) -> Result<Self, WriteError> {
        check_topic_name(path, topic)?;
        if frame_id.contains('\0') {
            return Err(WriteError::InvalidFrameId {
                path: path.to_path_buf(),
            });
        }
        let mut bag = BagWriter::create(path, BagWriterOptions::default())?;
        let topic = bag.add_topic::<Imu>(topic, OfferedQos::default())?;
        Ok(ImuMcapWriter {
            bag,
            topic,
            frame_id: frame_id.to_string(),
        })
    }

    /// Asks [`finish`](Self::finish) to also write a rosbag2 `metadata.yaml` (version 9, as
    /// Jazzy writes it) into `dir`, making `dir` a bag that `ros2 bag play dir` accepts. `dir`
    /// is normally the folder of the MCAP file. The file is written only after the MCAP is
    /// complete and in place, so it never describes a file that is not there.
    pub fn write_rosbag2_metadata(&mut self, dir: &Path) {
        self.bag.write_rosbag2_metadata(dir);
    }

    /// Writes one Imu message stamped `t_ns` (header stamp, log time and publish time alike)
    /// with angular velocity `xyz_rad_s`; orientation and linear acceleration are marked
    /// unknown (`covariance[0] = -1`).
    pub fn write(&mut self, t_ns: i64, xyz_rad_s: [f64; 3]) -> Result<(), WriteError> {
        let path = || self.bag.path().to_path_buf();
        if t_ns < 0 {
            return Err(WriteError::NegativeTime { path: path(), t_ns });
        }
        let stamp = Time::from_nanos(t_ns).map_err(|source| WriteError::TimeOutOfRange {
            path: path(),
            source,
        })?;
        let header = Header {
            stamp,
            frame_id: self.frame_id.clone(),
        };
        let imu = Imu::angular_rate_only(header, xyz_rad_s);
        self.bag.write(self.topic, t_ns, t_ns, &imu)
    }

    /// Completes the file (summary, footer), moves it to its final name and returns the number
    /// of messages written. If writing failed, the file is closed at its last complete chunk
    /// ([`WriteError::StoppedEarly`]), or removed when it holds no message.
    pub fn finish(mut self) -> Result<u64, WriteError> {
        self.bag.finish().map(|summary| summary.message_count)
    }
}

impl Drop for ImuMcapWriter {
    /// Not finished (an error, a panic): nothing is left, not even after a failed write.
    fn drop(&mut self) {
        self.bag.discard();
    }
}
