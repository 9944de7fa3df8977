//! A rosbag2-compatible MCAP of `sensor_msgs/msg/Imu`: what `ros2 bag play`, Foxglove,
//! PlotJuggler and the Python `rosbags`/`mcap-ros2-support` readers accept.
//!
//! It follows what rosbag2 (Jazzy) itself writes: profile `ros2`, the schema as rosbag2's
//! complete `ros2msg` definition, channel encoding `cdr`, channel metadata
//! `offered_qos_profiles` in rosbag2's own YAML and `topic_type_hash` (the RIHS01 hash of
//! `sensor_msgs/msg/Imu`). Chunks are zstd-compressed with CRCs.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;
use eots_msgs::{RosMessage, try_encode_cdr};
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};
use serde::Serialize;

use crate::WriteError;
use crate::csv_writer::partial_path;

/// The QoS rosbag2 Jazzy records for a default publisher (reliable, volatile, keep last 10,
/// infinite deadline/lifespan/lease), serialized as it does it: yaml-cpp's `Dump` of a list,
/// string enums (metadata version 9), no trailing newline.
pub const OFFERED_QOS_PROFILES: &str = "- history: keep_last
  depth: 10
  reliability: reliable
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false";

/// Writes Imu messages carrying an angular rate to an MCAP file.
///
/// The file is written as `<name>.partial` beside `path` and renamed to `path` by
/// [`finish`](Self::finish), so `path` only ever holds a complete MCAP. Dropping the writer
/// without `finish` (an error, a panic) deletes the partial file: nothing claims to be a bag
/// that is not. If the process is killed, the `.partial` file stays, named as what it is.
pub struct ImuMcapWriter {
    path: PathBuf,
    partial: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channel_id: u16,
    topic: String,
    frame_id: String,
    sequence: u32,
    message_count: u64,
    start_ns: Option<i64>,
    end_ns: Option<i64>,
    metadata_dir: Option<PathBuf>,
}

impl ImuMcapWriter {
    /// Starts an MCAP at `path` with one channel, `topic` (e.g. `/imu`), whose messages carry
    /// `frame_id` in their header.
    pub fn new(path: &Path, topic: &str, frame_id: &str) -> Result<Self, WriteError> {
        if !topic.starts_with('/') || topic.len() < 2 {
            return Err(WriteError::InvalidTopic {
                path: path.to_path_buf(),
                topic: topic.to_string(),
            });
        }
        if frame_id.contains('\0') {
            return Err(WriteError::InvalidFrameId {
                path: path.to_path_buf(),
            });
        }
        let partial = partial_path(path);
        let mcap_err = |err: mcap::McapError| WriteError::Mcap {
            path: path.to_path_buf(),
            message: err.to_string(),
        };
        let file = File::create(&partial).map_err(|source| WriteError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let options = WriteOptions::new()
            .profile("ros2")
            .library(format!(
                "eots-io/{} ({})",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ))
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .calculate_chunk_crcs(true);
        let setup = (|| {
            let mut writer = options.create(BufWriter::new(file))?;
            let schema = Imu::ros2msg_schema();
            let schema_id = writer.add_schema(Imu::TYPE_NAME, "ros2msg", schema.as_bytes())?;
            let metadata = BTreeMap::from([
                (
                    "offered_qos_profiles".to_string(),
                    OFFERED_QOS_PROFILES.to_string(),
                ),
                ("topic_type_hash".to_string(), Imu::TYPE_HASH.to_string()),
            ]);
            let channel_id = writer.add_channel(schema_id, topic, "cdr", &metadata)?;
            Ok((writer, channel_id))
        })();
        let (writer, channel_id) = match setup {
            Ok(ok) => ok,
            Err(err) => {
                let _ = std::fs::remove_file(&partial);
                return Err(mcap_err(err));
            }
        };
        Ok(ImuMcapWriter {
            path: path.to_path_buf(),
            partial,
            writer: Some(writer),
            channel_id,
            topic: topic.to_string(),
            frame_id: frame_id.to_string(),
            sequence: 0,
            message_count: 0,
            start_ns: None,
            end_ns: None,
            metadata_dir: None,
        })
    }

    /// Asks [`finish`](Self::finish) to also write a rosbag2 `metadata.yaml` (version 9, as
    /// Jazzy writes it) into `dir`, making `dir` a bag that `ros2 bag play dir` accepts. `dir`
    /// is normally the folder of the MCAP file. The file is written only after the MCAP is
    /// complete and in place, so it never describes a file that is not there.
    pub fn write_rosbag2_metadata(&mut self, dir: &Path) {
        self.metadata_dir = Some(dir.to_path_buf());
    }

    /// Writes one Imu message stamped `t_ns` (header stamp, log time and publish time alike)
    /// with angular velocity `xyz_rad_s`; orientation and linear acceleration are marked
    /// unknown (`covariance[0] = -1`).
    pub fn write(&mut self, t_ns: i64, xyz_rad_s: [f64; 3]) -> Result<(), WriteError> {
        let path = || self.path.clone();
        let log_time =
            u64::try_from(t_ns).map_err(|_| WriteError::NegativeTime { path: path(), t_ns })?;
        let stamp = Time::from_nanos(t_ns).map_err(|source| WriteError::TimeOutOfRange {
            path: path(),
            source,
        })?;
        let header = Header {
            stamp,
            frame_id: self.frame_id.clone(),
        };
        let imu = Imu::angular_rate_only(header, xyz_rad_s);
        let data = try_encode_cdr(&imu).map_err(|err| WriteError::Mcap {
            path: path(),
            message: err.to_string(),
        })?;
        let Some(writer) = self.writer.as_mut() else {
            return Err(WriteError::Mcap {
                path: path(),
                message: "writer already finished".to_string(),
            });
        };
        writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: self.channel_id,
                    sequence: self.sequence,
                    log_time,
                    publish_time: log_time,
                },
                &data,
            )
            .map_err(|err| WriteError::Mcap {
                path: self.path.clone(),
                message: err.to_string(),
            })?;
        self.sequence = self.sequence.wrapping_add(1);
        self.message_count += 1;
        self.start_ns = Some(self.start_ns.map_or(t_ns, |s| s.min(t_ns)));
        self.end_ns = Some(self.end_ns.map_or(t_ns, |e| e.max(t_ns)));
        Ok(())
    }

    /// Completes the file (summary, footer), moves it to its final name and returns the number
    /// of messages written. On error nothing is left at `path` or beside it.
    pub fn finish(mut self) -> Result<u64, WriteError> {
        let result = self.finish_inner();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.partial);
        }
        result
    }

    fn finish_inner(&mut self) -> Result<u64, WriteError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| WriteError::Io { path, source }
        };
        let Some(mut writer) = self.writer.take() else {
            return Err(WriteError::Mcap {
                path: self.path.clone(),
                message: "writer already finished".to_string(),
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
        drop(file);
        std::fs::rename(&self.partial, &self.path).map_err(io(&self.path))?;
        if let Some(dir) = self.metadata_dir.clone() {
            self.write_metadata(&dir)?;
        }
        Ok(self.message_count)
    }

    fn write_metadata(&self, dir: &Path) -> Result<(), WriteError> {
        let meta_path = dir.join("metadata.yaml");
        let io = |source| WriteError::Io {
            path: meta_path.clone(),
            source,
        };
        let file_ref = relative_to(&self.path, dir).map_err(io)?;
        let start = self.start_ns.unwrap_or(0);
        let duration = self.end_ns.unwrap_or(start) - start;
        let info = rosbag2_yaml::bag(&self.topic, &file_ref, self.message_count, start, duration);
        let text = serde_yaml_ng::to_string(&info).map_err(|err| WriteError::Mcap {
            path: meta_path.clone(),
            message: err.to_string(),
        })?;
        let partial = partial_path(&meta_path);
        let result =
            std::fs::write(&partial, text).and_then(|()| std::fs::rename(&partial, &meta_path));
        if result.is_err() {
            let _ = std::fs::remove_file(&partial);
        }
        result.map_err(io)
    }
}

impl Drop for ImuMcapWriter {
    fn drop(&mut self) {
        if let Some(writer) = self.writer.take() {
            // Not finished: the mcap writer completes the partial file on drop, which we then
            // remove rather than leave something that looks like a whole recording.
            drop(writer);
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// `file`'s path as metadata.yaml should list it: relative to the bag directory when inside it.
fn relative_to(file: &Path, dir: &Path) -> std::io::Result<String> {
    let file = file.canonicalize()?;
    let dir = dir.canonicalize()?;
    Ok(match file.strip_prefix(&dir) {
        Ok(relative) => relative.to_string_lossy().into_owned(),
        Err(_) => file.to_string_lossy().into_owned(),
    })
}

/// The parts of rosbag2's metadata.yaml (version 9) for a one-topic MCAP bag.
mod rosbag2_yaml {
    use super::*;

    #[derive(Serialize)]
    pub struct Metadata {
        rosbag2_bagfile_information: Information,
    }

    #[derive(Serialize)]
    struct Information {
        version: u32,
        storage_identifier: &'static str,
        duration: Duration,
        starting_time: StartingTime,
        message_count: u64,
        topics_with_message_count: Vec<TopicWithCount>,
        compression_format: &'static str,
        compression_mode: &'static str,
        relative_file_paths: Vec<String>,
        files: Vec<FileInformation>,
        custom_data: Option<BTreeMap<String, String>>,
        ros_distro: &'static str,
    }

    #[derive(Serialize)]
    struct Duration {
        nanoseconds: i64,
    }

    #[derive(Serialize)]
    struct StartingTime {
        nanoseconds_since_epoch: i64,
    }

    #[derive(Serialize)]
    struct TopicWithCount {
        topic_metadata: TopicMetadata,
        message_count: u64,
    }

    #[derive(Serialize)]
    struct TopicMetadata {
        name: String,
        #[serde(rename = "type")]
        type_name: &'static str,
        serialization_format: &'static str,
        offered_qos_profiles: Vec<Qos>,
        type_description_hash: &'static str,
    }

    /// One entry of [`OFFERED_QOS_PROFILES`], as a YAML list item (version 9 lists it).
    #[derive(Serialize)]
    struct Qos {
        history: &'static str,
        depth: u32,
        reliability: &'static str,
        durability: &'static str,
        deadline: RmwTime,
        lifespan: RmwTime,
        liveliness: &'static str,
        liveliness_lease_duration: RmwTime,
        avoid_ros_namespace_conventions: bool,
    }

    #[derive(Serialize)]
    struct RmwTime {
        sec: u64,
        nsec: u64,
    }

    /// `RMW_DURATION_INFINITE`.
    const INFINITE: RmwTime = RmwTime {
        sec: 9_223_372_036,
        nsec: 854_775_807,
    };

    #[derive(Serialize)]
    struct FileInformation {
        path: String,
        starting_time: StartingTime,
        duration: Duration,
        message_count: u64,
    }

    pub fn bag(topic: &str, file: &str, count: u64, start_ns: i64, duration_ns: i64) -> Metadata {
        Metadata {
            rosbag2_bagfile_information: Information {
                version: 9,
                storage_identifier: "mcap",
                duration: Duration {
                    nanoseconds: duration_ns,
                },
                starting_time: StartingTime {
                    nanoseconds_since_epoch: start_ns,
                },
                message_count: count,
                topics_with_message_count: vec![TopicWithCount {
                    topic_metadata: TopicMetadata {
                        name: topic.to_string(),
                        type_name: Imu::TYPE_NAME,
                        serialization_format: "cdr",
                        offered_qos_profiles: vec![Qos {
                            history: "keep_last",
                            depth: 10,
                            reliability: "reliable",
                            durability: "volatile",
                            deadline: INFINITE,
                            lifespan: INFINITE,
                            liveliness: "automatic",
                            liveliness_lease_duration: INFINITE,
                            avoid_ros_namespace_conventions: false,
                        }],
                        type_description_hash: Imu::TYPE_HASH,
                    },
                    message_count: count,
                }],
                compression_format: "",
                compression_mode: "",
                relative_file_paths: vec![file.to_string()],
                files: vec![FileInformation {
                    path: file.to_string(),
                    starting_time: StartingTime {
                        nanoseconds_since_epoch: start_ns,
                    },
                    duration: Duration {
                        nanoseconds: duration_ns,
                    },
                    message_count: count,
                }],
                custom_data: None,
                ros_distro: "",
            },
        }
    }
}
