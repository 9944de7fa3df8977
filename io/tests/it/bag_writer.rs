//! `BagWriter`: several topics of several types in one rosbag2-compatible MCAP, read back by
//! this crate, by the `mcap` crate and by the Python ROS tooling.

use crate::common;

use std::collections::BTreeMap;
use std::fs;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::process::Command;

use common::{info, python, read, read_default, scratch, with_topic};
use eots_io::{
    BagWriter, BagWriterOptions, ChunkCompression, Durability, History, ImuMcapWriter,
    OFFERED_QOS_PROFILES, OfferedQos, ReadErrorKind, Reliability, TopicId, WriteError,
};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;
use eots_msgs::{RosMessage, decode_cdr, encode_cdr};

const IMU_N: usize = 300;
const RAW_N: usize = 150;
const BEAT_N: usize = 30;

fn header(t_ns: i64, frame_id: &str) -> Header {
    Header {
        stamp: Time::from_nanos(t_ns).unwrap(),
        frame_id: frame_id.to_string(),
    }
}

fn imu(t_ns: i64, i: usize) -> Imu {
    let x = i as f64;
    Imu::angular_rate_only(
        header(t_ns, "imu_link"),
        [0.001 * x, -x / 7.0, 0.25 * (i % 13) as f64 - 1.5],
    )
}

/// Log times of message `i` of each topic: `/imu` at 200 Hz, `/imu_raw` at 100 Hz between
/// them, `/gimbal/heartbeat` at 10 Hz starting earliest and ending last.
fn imu_t(i: usize) -> i64 {
    1_000_000_000 + 5_000_000 * i as i64
}
fn raw_t(i: usize) -> i64 {
    1_002_500_000 + 10_000_000 * i as i64
}
fn beat_t(i: usize) -> i64 {
    900_000_000 + 100_000_000 * i as i64
}

/// Published 1 µs before it was received.
const LATENCY_NS: i64 = 1_000;

const SENSOR_QOS: OfferedQos = OfferedQos::SENSOR_DATA;
const LATCHED_QOS: OfferedQos = OfferedQos::reliable(1).transient_local();

/// The three-topic bag every test below reads: written in log-time order, as a recorder would.
fn write_three_topic_bag(path: &Path, options: BagWriterOptions) -> eots_io::BagSummary {
    let mut bag = BagWriter::create(path, options).expect("create");
    let imu_id = bag.add_topic::<Imu>("/imu", OfferedQos::default()).unwrap();
    let raw_id = bag.add_topic::<Imu>("/imu_raw", SENSOR_QOS).unwrap();
    let beat_id = bag
        .add_topic::<Header>("/gimbal/heartbeat", LATCHED_QOS)
        .unwrap();
    let mut events: Vec<(i64, u8, usize)> = Vec::new();
    events.extend((0..IMU_N).map(|i| (imu_t(i), 0, i)));
    events.extend((0..RAW_N).map(|i| (raw_t(i), 1, i)));
    events.extend((0..BEAT_N).map(|i| (beat_t(i), 2, i)));
    events.sort();
    for (t, which, i) in events {
        match which {
            0 => bag.write(imu_id, t, t - LATENCY_NS, &imu(t, i)),
            1 => bag.write(raw_id, t, t - LATENCY_NS, &imu(t, i)),
            _ => bag.write(beat_id, t, t - LATENCY_NS, &header(t, "base_link")),
        }
        .expect("write");
    }
    bag.finish().expect("finish")
}

fn with_metadata(dir: &Path) -> BagWriterOptions {
    BagWriterOptions {
        rosbag2_metadata_dir: Some(dir.to_path_buf()),
        ..BagWriterOptions::default()
    }
}

#[test]
fn three_topics_of_two_types_make_one_bag() {
    let dir = scratch("bag-three-topics");
    let path = dir.join("run_0.mcap");
    let summary = write_three_topic_bag(&path, with_metadata(&dir));

    // What finish reports.
    assert_eq!(summary.path, path);
    assert_eq!(summary.metadata_path, Some(dir.join("metadata.yaml")));
    assert_eq!(summary.message_count, (IMU_N + RAW_N + BEAT_N) as u64);
    assert_eq!(summary.start_ns, Some(beat_t(0)));
    assert_eq!(summary.end_ns, Some(beat_t(BEAT_N - 1)));
    assert_eq!(summary.bytes, fs::metadata(&path).unwrap().len());
    let listed: Vec<_> = summary
        .topics
        .iter()
        .map(|t| {
            (
                t.name.as_str(),
                t.type_name.as_str(),
                t.message_count,
                t.start_ns,
                t.end_ns,
            )
        })
        .collect();
    assert_eq!(
        listed,
        [
            (
                "/imu",
                "sensor_msgs/msg/Imu",
                IMU_N as u64,
                Some(imu_t(0)),
                Some(imu_t(IMU_N - 1))
            ),
            (
                "/imu_raw",
                "sensor_msgs/msg/Imu",
                RAW_N as u64,
                Some(raw_t(0)),
                Some(raw_t(RAW_N - 1))
            ),
            (
                "/gimbal/heartbeat",
                "std_msgs/msg/Header",
                BEAT_N as u64,
                Some(beat_t(0)),
                Some(beat_t(BEAT_N - 1))
            ),
        ]
    );
    let mut left: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["metadata.yaml", "run_0.mcap"], "no .partial left");

    // The MCAP summary: 3 channels, 2 schemas, rosbag2's channel metadata.
    let bytes = fs::read(&path).unwrap();
    let mcap_summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    assert_eq!(mcap_summary.channels.len(), 3);
    assert_eq!(mcap_summary.schemas.len(), 2);
    let stats = mcap_summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, summary.message_count);
    assert_eq!((stats.schema_count, stats.channel_count), (2, 3));
    assert_eq!(stats.message_start_time, beat_t(0) as u64);
    assert_eq!(stats.message_end_time, beat_t(BEAT_N - 1) as u64);
    assert!(
        mcap_summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
    let by_topic: BTreeMap<&str, _> = mcap_summary
        .channels
        .values()
        .map(|c| (c.topic.as_str(), c))
        .collect();
    for (topic, type_name, schema_text, hash, qos, count) in [
        (
            "/imu",
            Imu::TYPE_NAME,
            Imu::ros2msg_schema(),
            Imu::TYPE_HASH,
            OfferedQos::default(),
            IMU_N,
        ),
        (
            "/imu_raw",
            Imu::TYPE_NAME,
            Imu::ros2msg_schema(),
            Imu::TYPE_HASH,
            SENSOR_QOS,
            RAW_N,
        ),
        (
            "/gimbal/heartbeat",
            Header::TYPE_NAME,
            Header::ros2msg_schema(),
            Header::TYPE_HASH,
            LATCHED_QOS,
            BEAT_N,
        ),
    ] {
        let channel = by_topic[topic];
        assert_eq!(channel.message_encoding, "cdr");
        assert_eq!(
            channel.metadata.keys().collect::<Vec<_>>(),
            ["offered_qos_profiles", "topic_type_hash"]
        );
        assert_eq!(channel.metadata["offered_qos_profiles"], qos.to_yaml());
        assert_eq!(channel.metadata["topic_type_hash"], hash);
        let schema = channel.schema.as_ref().expect("schema");
        assert_eq!(schema.name, type_name);
        assert_eq!(schema.encoding, "ros2msg");
        assert_eq!(&schema.data[..], schema_text.as_bytes());
        assert_eq!(stats.channel_message_counts[&channel.id], count as u64);
    }
    assert_eq!(
        by_topic["/imu"].schema.as_ref().unwrap().id,
        by_topic["/imu_raw"].schema.as_ref().unwrap().id,
        "topics of one type share its schema"
    );
    assert_eq!(
        by_topic["/imu"].metadata["offered_qos_profiles"],
        OFFERED_QOS_PROFILES
    );
    let qos: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(&by_topic["/gimbal/heartbeat"].metadata["offered_qos_profiles"])
            .unwrap();
    assert_eq!(qos[0]["durability"], "transient_local");
    assert_eq!(qos[0]["depth"], 1);

    // The data section holds each schema once, not once per topic.
    let data_section_schemas = mcap::read::ChunkFlattener::new(&bytes)
        .unwrap()
        .map(|r| r.expect("record"))
        .take_while(|r| !matches!(r, mcap::records::Record::DataEnd(_)))
        .filter(|r| matches!(r, mcap::records::Record::Schema { .. }))
        .count();
    assert_eq!(data_section_schemas, 2);

    // Every message: per-channel sequence numbers, both times, the payload.
    let mut seen: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let m = message.expect("message");
        let topic = m.channel.topic.clone();
        let sequences = seen.entry(topic.clone()).or_default();
        let i = sequences.len();
        sequences.push(m.sequence);
        let t = match topic.as_str() {
            "/imu" => imu_t(i),
            "/imu_raw" => raw_t(i),
            _ => beat_t(i),
        };
        assert_eq!(m.log_time, t as u64, "{topic} #{i}");
        assert_eq!(m.publish_time, (t - LATENCY_NS) as u64, "{topic} #{i}");
        if topic == "/gimbal/heartbeat" {
            assert_eq!(
                decode_cdr::<Header>(&m.data).unwrap(),
                header(t, "base_link")
            );
        } else {
            assert_eq!(decode_cdr::<Imu>(&m.data).unwrap(), imu(t, i));
        }
    }
    for (topic, n) in [
        ("/imu", IMU_N),
        ("/imu_raw", RAW_N),
        ("/gimbal/heartbeat", BEAT_N),
    ] {
        assert_eq!(seen[topic], (0..n as u32).collect::<Vec<_>>(), "{topic}");
    }

    // This crate's readers: the file and the folder list the same three topics.
    for bag in [&path, &dir] {
        let listing = info(bag).expect("bag_info");
        let topics: Vec<_> = listing
            .topics
            .iter()
            .map(|t| (t.name.as_str(), t.type_name.as_str(), t.message_count))
            .collect();
        assert_eq!(
            topics,
            [
                ("/gimbal/heartbeat", "std_msgs/msg/Header", BEAT_N as u64),
                ("/imu", "sensor_msgs/msg/Imu", IMU_N as u64),
                ("/imu_raw", "sensor_msgs/msg/Imu", RAW_N as u64),
            ],
            "{}",
            bag.display()
        );
        assert_eq!(listing.message_count, summary.message_count);
        assert_eq!(
            (listing.start_ns, listing.end_ns),
            (summary.start_ns, summary.end_ns)
        );
    }
    let raw = read(&dir, &with_topic("/imu_raw")).expect("read /imu_raw");
    assert_eq!(raw.series.t_ns, (0..RAW_N).map(raw_t).collect::<Vec<_>>());
    for i in [0, 1, RAW_N - 1] {
        let expected = imu(raw_t(i), i).angular_velocity;
        let got = [0, 1, 2].map(|a| raw.series.rate_rad_s[a][i].to_bits());
        assert_eq!(
            got,
            [expected.x, expected.y, expected.z].map(f64::to_bits),
            "#{i}"
        );
    }
    let err = read_default(&dir).expect_err("two Imu topics");
    match err.kind() {
        ReadErrorKind::AmbiguousTopic { imu_topics } => {
            assert_eq!(imu_topics, &["/imu", "/imu_raw"])
        }
        other => panic!("{other}"),
    }
}

#[test]
fn metadata_yaml_lists_every_topic_in_rosbag2_order() {
    let dir = scratch("bag-metadata");
    let path = dir.join("run_0.mcap");
    write_three_topic_bag(&path, with_metadata(&dir));
    let text = fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    let yaml: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text).unwrap();
    let info = &yaml["rosbag2_bagfile_information"];
    let keys = |value: &serde_yaml_ng::Value| -> Vec<String> {
        value
            .as_mapping()
            .expect("a mapping")
            .keys()
            .map(|k| k.as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(
        keys(info),
        [
            "version",
            "storage_identifier",
            "duration",
            "starting_time",
            "message_count",
            "topics_with_message_count",
            "compression_format",
            "compression_mode",
            "relative_file_paths",
            "files",
            "custom_data",
            "ros_distro"
        ]
    );
    assert_eq!(info["version"], 9);
    assert_eq!(info["storage_identifier"], "mcap");
    assert_eq!(info["ros_distro"], "jazzy");
    assert_eq!(info["message_count"], (IMU_N + RAW_N + BEAT_N) as u64);
    assert_eq!(info["starting_time"]["nanoseconds_since_epoch"], beat_t(0));
    assert_eq!(
        info["duration"]["nanoseconds"],
        beat_t(BEAT_N - 1) - beat_t(0)
    );
    assert_eq!(info["relative_file_paths"][0], "run_0.mcap");
    assert_eq!(info["files"][0]["path"], "run_0.mcap");
    assert_eq!(
        info["files"][0]["message_count"],
        (IMU_N + RAW_N + BEAT_N) as u64
    );

    let topics = info["topics_with_message_count"].as_sequence().unwrap();
    assert_eq!(topics.len(), 3);
    for (entry, (name, type_name, hash, qos, count)) in topics.iter().zip([
        (
            "/imu",
            Imu::TYPE_NAME,
            Imu::TYPE_HASH,
            OfferedQos::default(),
            IMU_N,
        ),
        (
            "/imu_raw",
            Imu::TYPE_NAME,
            Imu::TYPE_HASH,
            SENSOR_QOS,
            RAW_N,
        ),
        (
            "/gimbal/heartbeat",
            Header::TYPE_NAME,
            Header::TYPE_HASH,
            LATCHED_QOS,
            BEAT_N,
        ),
    ]) {
        assert_eq!(keys(entry), ["topic_metadata", "message_count"]);
        let topic = &entry["topic_metadata"];
        assert_eq!(
            keys(topic),
            [
                "name",
                "type",
                "serialization_format",
                "offered_qos_profiles",
                "type_description_hash"
            ]
        );
        assert_eq!(topic["name"], name);
        assert_eq!(topic["type"], type_name);
        assert_eq!(topic["serialization_format"], "cdr");
        assert_eq!(topic["type_description_hash"], hash);
        assert_eq!(entry["message_count"], count as u64);
        // The same profile as the channel metadata, as a list rather than a string.
        let from_channel: serde_yaml_ng::Value = serde_yaml_ng::from_str(&qos.to_yaml()).unwrap();
        assert_eq!(topic["offered_qos_profiles"], from_channel, "{name}");
    }
    assert_eq!(
        topics[1]["topic_metadata"]["offered_qos_profiles"][0]["reliability"],
        "best_effort"
    );
}

#[test]
fn dropping_an_unfinished_bag_leaves_no_file() {
    let dir = scratch("bag-drop");
    let path = dir.join("unfinished.mcap");
    {
        let mut bag = BagWriter::create(&path, with_metadata(&dir)).unwrap();
        let topic = bag.add_topic::<Header>("/beat", LATCHED_QOS).unwrap();
        for i in 0..2000 {
            bag.write(topic, i * 1_000_000, i * 1_000_000, &header(i, "f"))
                .unwrap();
        }
        assert!(dir.join("unfinished.mcap.partial").exists());
        assert!(!path.exists());
    }
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 0, "nothing left");

    // Unwinding out of a recording cleans up the same way.
    let unwound = catch_unwind(AssertUnwindSafe(|| {
        let mut bag = BagWriter::create(&path, with_metadata(&dir)).unwrap();
        let topic = bag.add_topic::<Imu>("/imu", SENSOR_QOS).unwrap();
        bag.write(topic, 5, 5, &imu(5, 0)).unwrap();
        panic!("recorder crashed");
    }));
    assert!(unwound.is_err());
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 0, "nothing left");
}

#[test]
fn invalid_topic_names_are_refused() {
    let dir = scratch("bag-topic-names");
    let path = dir.join("names.mcap");
    let mut bag = BagWriter::create(&path, BagWriterOptions::default()).unwrap();
    for bad in [
        "",
        "imu",
        "/",
        "/imu/",
        "//imu",
        "/gimbal//los",
        "/imu-raw",
        "/imu raw",
        "/~/imu",
        "/ns/{node}",
        "/0imu",
        "/gimbal/2nd",
        "/imu\nINFO fake log line",
    ] {
        let err = bag
            .add_topic::<Imu>(bad, OfferedQos::default())
            .expect_err(bad);
        assert!(
            matches!(&err, WriteError::InvalidTopic { topic, .. } if topic == bad),
            "{bad:?}: {err}"
        );
        let text = err.to_string();
        assert!(!text.contains('\n'), "one line: {text:?}");
        assert!(text.contains("names.mcap"), "{text}");
        assert!(text.contains("not a valid ROS 2 topic name"), "{text}");
    }
    let long = format!("/{}", "a".repeat(247));
    assert!(matches!(
        bag.add_topic::<Imu>(&long, OfferedQos::default()),
        Err(WriteError::InvalidTopic { .. })
    ));
    // Refusals leave the writer usable and the bag without those topics.
    let ok = bag
        .add_topic::<Imu>("/ns/_imu0", OfferedQos::default())
        .unwrap();
    bag.write(ok, 1, 1, &imu(1, 0)).unwrap();
    let summary = bag.finish().unwrap();
    assert_eq!(summary.topics.len(), 1);
    assert_eq!(summary.topics[0].name, "/ns/_imu0");
    let listing = info(&path).unwrap();
    assert_eq!(listing.topics.len(), 1);

    // The Imu writer applies the same rules, before creating any file.
    let err = ImuMcapWriter::new(&dir.join("imu.mcap"), "/imu//x", "f")
        .err()
        .expect("refused");
    assert!(matches!(err, WriteError::InvalidTopic { .. }), "{err}");
    assert!(!dir.join("imu.mcap.partial").exists());
}

#[test]
fn writer_refuses_what_a_bag_cannot_hold() {
    let dir = scratch("bag-refuses");
    let path = dir.join("refuse.mcap");
    let mut bag = BagWriter::create(&path, BagWriterOptions::default()).unwrap();
    let imu_id = bag.add_topic::<Imu>("/imu", OfferedQos::default()).unwrap();
    let named = |err: &WriteError| {
        let text = err.to_string();
        assert!(
            text.contains("refuse.mcap") && !text.contains('\n'),
            "{text}"
        );
    };

    let err = bag.add_topic::<Header>("/imu", LATCHED_QOS).unwrap_err();
    assert!(matches!(err, WriteError::DuplicateTopic { .. }), "{err}");
    named(&err);

    let schema = Imu::ros2msg_schema();
    for bad_type in ["Imu", "sensor_msgs/Imu", "sensor_msgs/msg/", "a b/msg/C"] {
        let err = bag
            .add_topic_raw("/t", bad_type, &schema, Imu::TYPE_HASH, SENSOR_QOS)
            .unwrap_err();
        assert!(matches!(err, WriteError::InvalidType { .. }), "{err}");
        named(&err);
    }
    let err = bag
        .add_topic_raw("/t", Imu::TYPE_NAME, &schema, "RIHS01 x", SENSOR_QOS)
        .unwrap_err();
    assert!(matches!(err, WriteError::InvalidType { .. }), "{err}");
    let err = bag
        .add_topic_raw(
            "/t",
            Imu::TYPE_NAME,
            "float64 x\n",
            Imu::TYPE_HASH,
            SENSOR_QOS,
        )
        .unwrap_err();
    assert!(
        matches!(err, WriteError::ConflictingType { what: "schema", .. }),
        "{err}"
    );
    named(&err);
    let err = bag
        .add_topic_raw("/t", Imu::TYPE_NAME, &schema, "", SENSOR_QOS)
        .unwrap_err();
    assert!(
        matches!(
            err,
            WriteError::ConflictingType {
                what: "type hash",
                ..
            }
        ),
        "{err}"
    );

    // A topic id of another writer, even one with the same index, is not ours.
    let other_dir = scratch("bag-refuses-other");
    let mut other =
        BagWriter::create(&other_dir.join("o.mcap"), BagWriterOptions::default()).unwrap();
    let foreign: TopicId = other
        .add_topic::<Imu>("/imu", OfferedQos::default())
        .unwrap();
    let err = bag.write(foreign, 1, 1, &imu(1, 0)).unwrap_err();
    assert!(matches!(err, WriteError::UnknownTopicId { .. }), "{err}");
    named(&err);
    assert!(matches!(
        bag.write_raw(foreign, 1, 1, &encode_cdr(&imu(1, 0))),
        Err(WriteError::UnknownTopicId { .. })
    ));
    drop(other);

    for (log, publish) in [(-1, 0), (0, -1), (i64::MIN, i64::MIN)] {
        let err = bag.write(imu_id, log, publish, &imu(0, 0)).unwrap_err();
        assert!(matches!(err, WriteError::NegativeTime { .. }), "{err}");
        named(&err);
        assert!(matches!(
            bag.write_raw(imu_id, log, publish, &encode_cdr(&imu(0, 0))),
            Err(WriteError::NegativeTime { .. })
        ));
    }
    bag.write(imu_id, 0, 0, &imu(0, 0)).expect("t = 0 is fine");
    bag.write(imu_id, i64::MAX, i64::MAX, &imu(0, 1))
        .expect("so is the largest time");

    let summary = bag.finish().unwrap();
    assert_eq!(summary.message_count, 2, "refused messages are not counted");
    assert_eq!(summary.topics.len(), 1, "refused topics are not added");
    assert_eq!(
        (summary.start_ns, summary.end_ns),
        (Some(0), Some(i64::MAX))
    );

    // After finish, everything is refused and the finished file stays.
    let err = bag.write(imu_id, 1, 1, &imu(1, 0)).unwrap_err();
    assert!(matches!(err, WriteError::Finished { .. }), "{err}");
    named(&err);
    assert!(matches!(
        bag.write_raw(imu_id, 1, 1, &[0, 1, 0, 0]),
        Err(WriteError::Finished { .. })
    ));
    assert!(matches!(
        bag.add_topic::<Header>("/late", LATCHED_QOS),
        Err(WriteError::Finished { .. })
    ));
    assert!(matches!(bag.finish(), Err(WriteError::Finished { .. })));
    drop(bag);
    assert!(path.is_file(), "a finished bag survives its writer");
    assert_eq!(info(&path).unwrap().message_count, 2);

    let err = BagWriter::create(&dir.join("no_such_dir/x.mcap"), BagWriterOptions::default())
        .err()
        .expect("no directory");
    assert!(matches!(err, WriteError::Io { .. }), "{err}");
    assert!(err.to_string().contains("x.mcap"), "{err}");
}

#[test]
fn raw_writes_equal_typed_writes_byte_for_byte() {
    let dir = scratch("bag-raw");
    let typed = dir.join("typed.mcap");
    let raw = dir.join("raw.mcap");
    let imu_writer = dir.join("imu_writer.mcap");
    let n = 2_000;

    let mut bag = BagWriter::create(&typed, BagWriterOptions::default()).unwrap();
    let topic = bag.add_topic::<Imu>("/imu", OfferedQos::default()).unwrap();
    for i in 0..n {
        bag.write(topic, imu_t(i), imu_t(i), &imu(imu_t(i), i))
            .unwrap();
    }
    bag.finish().unwrap();

    // A recorder's view: type name, schema text and hash as strings, CDR as bytes.
    let mut bag = BagWriter::create(&raw, BagWriterOptions::default()).unwrap();
    let topic = bag
        .add_topic_raw(
            "/imu",
            "sensor_msgs/msg/Imu",
            &Imu::ros2msg_schema(),
            Imu::TYPE_HASH,
            OfferedQos {
                reliability: Reliability::Reliable,
                durability: Durability::Volatile,
                history: History::KeepLast { depth: 10 },
            },
        )
        .unwrap();
    let mut payloads = Vec::new();
    for i in 0..n {
        let cdr = encode_cdr(&imu(imu_t(i), i));
        bag.write_raw(topic, imu_t(i), imu_t(i), &cdr).unwrap();
        payloads.push(cdr);
    }
    bag.finish().unwrap();

    // ImuMcapWriter is the same writer underneath (its frame id is the one `imu` uses).
    let mut writer = ImuMcapWriter::new(&imu_writer, "/imu", "imu_link").unwrap();
    for i in 0..n {
        let v = imu(0, i).angular_velocity;
        writer.write(imu_t(i), [v.x, v.y, v.z]).unwrap();
    }
    assert_eq!(writer.finish().unwrap(), n as u64);

    let typed_bytes = fs::read(&typed).unwrap();
    assert!(
        typed_bytes == fs::read(&raw).unwrap(),
        "raw and typed files differ"
    );
    assert!(
        typed_bytes == fs::read(&imu_writer).unwrap(),
        "ImuMcapWriter and BagWriter files differ"
    );
    let stored: Vec<Vec<u8>> = mcap::MessageStream::new(&typed_bytes)
        .unwrap()
        .map(|m| m.unwrap().data.into_owned())
        .collect();
    assert!(stored == payloads, "payloads are stored as given");
}

#[test]
fn each_compression_reads_back() {
    let dir = scratch("bag-compression");
    for (compression, name) in [
        (ChunkCompression::None, ""),
        (ChunkCompression::Zstd, "zstd"),
        (ChunkCompression::Lz4, "lz4"),
    ] {
        let path = dir.join(format!("c_{name}.mcap"));
        let summary = write_three_topic_bag(
            &path,
            BagWriterOptions {
                compression,
                chunk_size: 16 * 1024,
                rosbag2_metadata_dir: None,
                ..Default::default()
            },
        );
        assert_eq!(summary.metadata_path, None);
        let bytes = fs::read(&path).unwrap();
        let mcap_summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert!(
            mcap_summary.chunk_indexes.len() > 3,
            "{name}: small chunks: {}",
            mcap_summary.chunk_indexes.len()
        );
        assert!(
            mcap_summary
                .chunk_indexes
                .iter()
                .all(|c| c.compression == name),
            "{name}"
        );
        let listing = info(&path).expect("bag_info");
        assert_eq!(listing.message_count, (IMU_N + RAW_N + BEAT_N) as u64);
        let imu_series = read(&path, &with_topic("/imu")).unwrap().series;
        assert_eq!(imu_series.t_ns, (0..IMU_N).map(imu_t).collect::<Vec<_>>());
    }
    let sizes: Vec<u64> = ["", "zstd"]
        .iter()
        .map(|n| fs::metadata(dir.join(format!("c_{n}.mcap"))).unwrap().len())
        .collect();
    assert!(sizes[1] < sizes[0], "zstd is smaller: {sizes:?}");
}

const PYTHON_CHECK: &str = r#"
import sys
from pathlib import Path
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

bag = Path(sys.argv[1])
expected = {"/imu": (300, "sensor_msgs/msg/Imu"), "/imu_raw": (150, "sensor_msgs/msg/Imu"),
            "/gimbal/heartbeat": (30, "std_msgs/msg/Header")}
store = get_typestore(Stores.ROS2_JAZZY)

with open(bag / "run_0.mcap", "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    assert reader.get_header().profile == "ros2"
    summary = reader.get_summary()
    assert len(summary.schemas) == 2 and len(summary.channels) == 3
    counts, sequences = {}, {}
    for schema, channel, message, decoded in reader.iter_decoded_messages():
        assert channel.message_encoding == "cdr"
        assert schema.name == expected[channel.topic][1]
        assert channel.metadata["topic_type_hash"] == store.hash_rihs01(schema.name)
        header = decoded if schema.name == "std_msgs/msg/Header" else decoded.header
        assert header.stamp.sec * 1_000_000_000 + header.stamp.nanosec == message.log_time
        assert message.publish_time == message.log_time - 1000
        sequences.setdefault(channel.topic, []).append(message.sequence)
    for topic, (n, _) in expected.items():
        assert sequences[topic] == list(range(n)), topic

with AnyReader([bag], default_typestore=store) as reader:
    got = {c.topic: (c.msgcount, c.msgtype) for c in reader.connections}
    assert got == expected, got
    qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert len(qos["/imu_raw"]) == 1, qos
    n = 0
    for conn, t, raw in reader.messages():
        msg = reader.deserialize(raw, conn.msgtype)
        n += 1
    assert n == 480, n
print("python readers agree on", n, "messages of 3 topics")
"#;

#[test]
fn python_ros_readers_decode_a_multi_topic_bag() {
    let Some(python) = python() else {
        eots_testkit::skipped(
            "python_ros_readers_decode_a_multi_topic_bag",
            "no Python with mcap-ros2-support and rosbags (set EOTS_PYTHON)",
        );
        return;
    };
    let dir = scratch("bag-python");
    write_three_topic_bag(&dir.join("run_0.mcap"), with_metadata(&dir));
    let out = Command::new(&python)
        .arg("-c")
        .arg(PYTHON_CHECK)
        .arg(&dir)
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "python check failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("agree on 480 messages of 3 topics"));
}
