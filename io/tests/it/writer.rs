//! What we write is what rosbag2 would write, reads back bit for bit, and decodes in the
//! Python ROS tooling (`mcap-ros2-support`, `rosbags`).

use crate::common;

use std::fs;
use std::path::Path;
use std::process::Command;

use common::{assert_bit_identical, info, python, read, read_default, scratch, test_series};
use eots_core::series::RateSeries;
use eots_io::{
    ImuMcapWriter, OFFERED_QOS_PROFILES, ReadOptions, StampSource, WriteError, write_rate_csv,
};
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::{decode_cdr, imu_ros2msg_schema};

fn write_series(path: &Path, series: &RateSeries) -> u64 {
    let mut writer = ImuMcapWriter::new(path, "/imu", "base_link").expect("new writer");
    for i in 0..series.len() {
        writer
            .write(series.t_ns[i], [0, 1, 2].map(|a| series.rate_rad_s[a][i]))
            .expect("write");
    }
    writer.finish().expect("finish")
}

#[test]
fn written_imu_reads_back_bit_identical() {
    let dir = scratch("writer-roundtrip");
    let path = dir.join("disturbance.mcap");
    let series = test_series(1000, 1_000_000_000);
    assert_eq!(write_series(&path, &series), 1000);
    assert!(!dir.join("disturbance.mcap.partial").exists());

    let log = read_default(&path).expect("read back");
    assert_eq!(log.source, "/imu");
    assert_bit_identical(&log.series, &series, "header stamps");
    let by_log = read(
        &path,
        &ReadOptions {
            stamp: StampSource::Log,
            ..ReadOptions::default()
        },
    )
    .expect("read back by log time");
    assert_bit_identical(&by_log.series, &series, "log times");

    let info = info(&path).expect("bag_info");
    assert_eq!(info.message_count, 1000);
    assert_eq!(info.topics.len(), 1);
    assert_eq!(info.topics[0].type_name, "sensor_msgs/msg/Imu");
    assert_eq!(info.start_ns, Some(1_000_000_000));
    assert_eq!(info.end_ns, Some(1_000_000_000 + 999 * 5_000_000));
}

#[test]
fn written_mcap_carries_rosbag2_schema_channel_and_messages() {
    let dir = scratch("writer-layout");
    let path = dir.join("layout.mcap");
    write_series(&path, &test_series(50, 2_000_000_000));
    let bytes = fs::read(&path).unwrap();

    let header = mcap::read::LinearReader::new(&bytes)
        .expect("mcap")
        .find_map(|record| match record.expect("record") {
            mcap::records::Record::Header(h) => Some(h),
            _ => None,
        })
        .expect("header record");
    assert_eq!(header.profile, "ros2");
    assert!(header.library.starts_with("eots-io/"), "{}", header.library);

    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has a summary");
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
    let channel = summary.channels.values().next().expect("a channel");
    assert_eq!(channel.topic, "/imu");
    assert_eq!(channel.message_encoding, "cdr");
    assert_eq!(
        channel.metadata["offered_qos_profiles"],
        OFFERED_QOS_PROFILES
    );
    assert_eq!(channel.metadata["topic_type_hash"], Imu::TYPE_HASH);
    let qos: serde_yaml_ng::Value = serde_yaml_ng::from_str(OFFERED_QOS_PROFILES).unwrap();
    assert_eq!(qos[0]["reliability"], "reliable");
    assert_eq!(qos[0]["durability"], "volatile");
    assert_eq!(qos[0]["history"], "keep_last");
    assert_eq!(qos[0]["depth"], 10);
    let schema = channel.schema.as_ref().expect("schema");
    assert_eq!(schema.name, "sensor_msgs/msg/Imu");
    assert_eq!(schema.encoding, "ros2msg");
    assert_eq!(&schema.data[..], imu_ros2msg_schema().as_bytes());

    let messages: Vec<_> = mcap::MessageStream::new(&bytes)
        .expect("stream")
        .map(|m| m.expect("message"))
        .collect();
    assert_eq!(messages.len(), 50);
    for (i, m) in messages.iter().enumerate() {
        let imu: Imu = decode_cdr(&m.data).expect("Imu CDR");
        let t = 2_000_000_000 + 5_000_000 * i as i64;
        assert_eq!(imu.header.stamp.to_nanos(), t);
        assert_eq!((m.log_time, m.publish_time), (t as u64, t as u64));
        assert_eq!(m.sequence, i as u32);
        assert_eq!(imu.header.frame_id, "base_link");
        assert_eq!(imu.orientation_covariance[0], -1.0);
        assert_eq!(imu.linear_acceleration_covariance[0], -1.0);
        assert_eq!(
            imu.angular_velocity.x.to_bits(),
            (0.001 * i as f64).to_bits()
        );
    }
}

#[test]
fn writer_refuses_what_a_bag_cannot_hold() {
    let dir = scratch("writer-refuses");
    let path = dir.join("refuse.mcap");
    let mut writer = ImuMcapWriter::new(&path, "/imu", "f").unwrap();
    let err = writer.write(-1, [0.0; 3]).unwrap_err();
    assert!(
        matches!(err, WriteError::NegativeTime { t_ns: -1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("refuse.mcap"), "{err}");
    let after_2038 = (i64::from(i32::MAX) + 1) * 1_000_000_000;
    assert!(matches!(
        writer.write(after_2038, [0.0; 3]),
        Err(WriteError::TimeOutOfRange { .. })
    ));
    writer
        .write(0, [f64::NAN, f64::INFINITY, -0.0])
        .expect("t = 0 and odd values are fine");
    assert_eq!(writer.finish().unwrap(), 1);
    let back = read_default(&path).unwrap().series;
    assert!(back.rate_rad_s[0][0].is_nan() && back.rate_rad_s[1][0] == f64::INFINITY);
    assert_eq!(back.rate_rad_s[2][0].to_bits(), (-0.0_f64).to_bits());

    assert!(matches!(
        ImuMcapWriter::new(&dir.join("t.mcap"), "imu", "f"),
        Err(WriteError::InvalidTopic { .. })
    ));
    assert!(matches!(
        ImuMcapWriter::new(&dir.join("t.mcap"), "/imu", "a\0b"),
        Err(WriteError::InvalidFrameId { .. })
    ));
    assert!(matches!(
        ImuMcapWriter::new(&dir.join("no_such_dir/t.mcap"), "/imu", "f"),
        Err(WriteError::Io { .. })
    ));
}

#[test]
fn dropping_an_unfinished_writer_leaves_no_file() {
    let dir = scratch("writer-drop");
    let path = dir.join("unfinished.mcap");
    {
        let mut writer = ImuMcapWriter::new(&path, "/imu", "f").unwrap();
        for i in 0..100 {
            writer.write(i * 1_000_000, [0.1, 0.2, 0.3]).unwrap();
        }
        assert!(
            dir.join("unfinished.mcap.partial").exists(),
            "written beside the target"
        );
        assert!(!path.exists());
    }
    assert!(!path.exists(), "no half file claims to be the output");
    assert!(!dir.join("unfinished.mcap.partial").exists());
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 0);
}

#[test]
fn rosbag2_metadata_makes_the_folder_a_bag() {
    let dir = scratch("writer-bag");
    let path = dir.join("bag_0.mcap");
    let series = test_series(200, 5_000_000_000);
    let mut writer = ImuMcapWriter::new(&path, "/imu", "base_link").unwrap();
    writer.write_rosbag2_metadata(&dir);
    for i in 0..series.len() {
        writer
            .write(series.t_ns[i], [0, 1, 2].map(|a| series.rate_rad_s[a][i]))
            .unwrap();
    }
    writer.finish().unwrap();
    let text = fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    let yaml: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text).unwrap();
    let info = &yaml["rosbag2_bagfile_information"];
    assert_eq!(info["version"], 9);
    assert_eq!(info["storage_identifier"], "mcap");
    assert_eq!(info["message_count"], 200);
    assert_eq!(info["relative_file_paths"][0], "bag_0.mcap");
    assert_eq!(
        info["starting_time"]["nanoseconds_since_epoch"],
        5_000_000_000_i64
    );
    assert_eq!(info["duration"]["nanoseconds"], 199 * 5_000_000_i64);
    let topic = &info["topics_with_message_count"][0]["topic_metadata"];
    assert_eq!(topic["type"], "sensor_msgs/msg/Imu");
    assert_eq!(topic["type_description_hash"], Imu::TYPE_HASH);
    assert_eq!(topic["offered_qos_profiles"][0]["reliability"], "reliable");
    let log = read_default(&dir).expect("the folder reads as a rosbag2 bag");
    assert_bit_identical(&log.series, &series, "bag folder");
}

#[test]
fn rate_csv_round_trips_bit_for_bit() {
    let dir = scratch("csv-roundtrip");
    let path = dir.join("rates.csv");
    let mut series = test_series(500, -3);
    series.push(10_000_000_000, [1e-300, -2.5e300, f64::MIN_POSITIVE]);
    series.push(10_000_000_001, [f64::NAN, f64::NEG_INFINITY, -0.0]);
    write_rate_csv(&path, &series).expect("write csv");
    assert!(
        fs::read_to_string(&path)
            .unwrap()
            .starts_with("#timestamp [ns],")
    );
    let back = read_default(&path).expect("read csv").series;
    assert_bit_identical(&back, &series, "csv");

    let mut ragged = series.clone();
    ragged.rate_rad_s[1].pop();
    let err = write_rate_csv(&dir.join("ragged.csv"), &ragged).unwrap_err();
    assert!(err.to_string().contains("ragged.csv"), "{err}");
    assert!(!dir.join("ragged.csv").exists());
}

const PYTHON_CHECK: &str = r#"
import sys
from pathlib import Path
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

bag = Path(sys.argv[1])
n = int(sys.argv[2])

def expected(i):
    x = float(i)
    return (1_000_000_000 + 5_000_000 * i, 0.001 * x, -x / 7.0, 0.25 * (i % 13) - 1.5)

with open(bag / "imu.mcap", "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    assert reader.get_header().profile == "ros2"
    count = 0
    for i, (schema, channel, message, imu) in enumerate(reader.iter_decoded_messages()):
        t, x, y, z = expected(i)
        assert schema.name == "sensor_msgs/msg/Imu" and channel.message_encoding == "cdr"
        assert message.log_time == t and message.publish_time == t
        assert imu.header.stamp.sec * 1_000_000_000 + imu.header.stamp.nanosec == t
        assert imu.header.frame_id == "base_link"
        assert (imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z) == (x, y, z), i
        assert imu.orientation_covariance[0] == -1.0 and imu.linear_acceleration_covariance[0] == -1.0
        count += 1
    assert count == n, count
    hash_written = channel.metadata["topic_type_hash"]

store = get_typestore(Stores.ROS2_JAZZY)
assert hash_written == store.hash_rihs01("sensor_msgs/msg/Imu"), hash_written

with AnyReader([bag], default_typestore=store) as reader:
    assert [c.topic for c in reader.connections] == ["/imu"]
    assert reader.message_count == n
    for i, (conn, t, raw) in enumerate(reader.messages()):
        imu = reader.deserialize(raw, conn.msgtype)
        te, x, y, z = expected(i)
        assert t == te
        assert (imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z) == (x, y, z), i
print("python readers agree on", n, "messages")
"#;

#[test]
fn python_ros_readers_decode_our_mcap() {
    let Some(python) = python() else {
        eots_testkit::skipped(
            "python_ros_readers_decode_our_mcap",
            "no Python with mcap-ros2-support and rosbags (set EOTS_PYTHON)",
        );
        return;
    };
    let dir = scratch("python-interop");
    let n = 1000;
    let mut writer = ImuMcapWriter::new(&dir.join("imu.mcap"), "/imu", "base_link").unwrap();
    writer.write_rosbag2_metadata(&dir);
    let series = test_series(n, 1_000_000_000);
    for i in 0..n {
        writer
            .write(series.t_ns[i], [0, 1, 2].map(|a| series.rate_rad_s[a][i]))
            .unwrap();
    }
    writer.finish().unwrap();
    let out = Command::new(&python)
        .arg("-c")
        .arg(PYTHON_CHECK)
        .arg(&dir)
        .arg(n.to_string())
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "python check failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("agree on 1000 messages"));
}
