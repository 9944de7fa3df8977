//! Helpers shared by the integration tests: building small bags and checking errors.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use eots_core::series::RateSeries;
use eots_io::{BagInfo, FlightLog, ReadError, ReadOptions, bag_info, read_flight_log};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;
use eots_msgs::{RosMessage, encode_cdr};

/// Runs `f`, failing the test with `what` if it panics.
pub fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(value) => value,
        Err(_) => panic!("panicked (instead of returning an error) on {what}"),
    }
}

pub fn read(path: &Path, opts: &ReadOptions) -> Result<FlightLog, ReadError> {
    let what = path.display().to_string();
    no_panic(&what, || read_flight_log(path, opts, &mut |_, _| {}))
}

pub fn read_default(path: &Path) -> Result<FlightLog, ReadError> {
    read(path, &ReadOptions::default())
}

pub fn info(path: &Path) -> Result<BagInfo, ReadError> {
    let what = path.display().to_string();
    no_panic(&what, || bag_info(path))
}

pub fn with_topic(topic: &str) -> ReadOptions {
    ReadOptions {
        topic: Some(topic.to_string()),
        ..ReadOptions::default()
    }
}

/// Asserts the error prints as one line that names `file`, and returns that line.
pub fn assert_one_line_naming(err: &ReadError, file: &Path) -> String {
    let text = err.to_string();
    assert!(
        !text.contains('\n') && !text.contains('\r'),
        "not one line: {text:?}"
    );
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    assert!(text.contains(&name), "'{text}' does not name {name}");
    text
}

/// The error of a read that must fail, checked for the one-line, names-the-file promise.
pub fn read_error(path: &Path, opts: &ReadOptions) -> String {
    match read(path, opts) {
        Ok(log) => panic!(
            "{} read {} samples instead of failing",
            path.display(),
            log.series.len()
        ),
        Err(err) => assert_one_line_naming(&err, path),
    }
}

pub fn info_error(path: &Path) -> String {
    match info(path) {
        Ok(info) => panic!("bag_info accepted {}: {info:?}", path.display()),
        Err(err) => assert_one_line_naming(&err, path),
    }
}

/// Bit patterns, so NaN and -0.0 compare as they are.
pub fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

pub fn assert_bit_identical(a: &RateSeries, b: &RateSeries, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: sample counts differ");
    assert_eq!(a.t_ns, b.t_ns, "{what}: timestamps differ");
    for axis in 0..3 {
        assert_eq!(
            bits(&a.rate_rad_s[axis]),
            bits(&b.rate_rad_s[axis]),
            "{what}: axis {axis} differs"
        );
    }
}

/// A deterministic series: 200 Hz from `t0_ns`, rates from one IEEE operation each.
pub fn test_series(n: usize, t0_ns: i64) -> RateSeries {
    let mut series = RateSeries::with_capacity(n);
    for i in 0..n {
        let x = i as f64;
        series.push(
            t0_ns + 5_000_000 * i as i64,
            [0.001 * x, -x / 7.0, 0.25 * (i % 13) as f64 - 1.5],
        );
    }
    series
}

/// One channel of a hand-built MCAP.
#[derive(Clone, Copy)]
pub struct Channel<'a> {
    pub topic: &'a str,
    pub schema_name: &'a str,
    pub encoding: &'a str,
}

pub const IMU_CHANNEL: Channel<'static> = Channel {
    topic: "/imu",
    schema_name: "sensor_msgs/msg/Imu",
    encoding: "cdr",
};

/// How to lay out a hand-built MCAP.
#[derive(Clone, Copy)]
pub struct Layout {
    pub zstd: bool,
    /// Without a summary section, readers learn the channels only while streaming.
    pub summary: bool,
}

pub const UNCOMPRESSED: Layout = Layout {
    zstd: false,
    summary: true,
};

/// Writes an MCAP where message `i` goes to channel `i % channels.len()`, stamped `stamp(i)`
/// in its header and `log(i)` as log time.
pub fn write_mcap(
    path: &Path,
    channels: &[Channel],
    n: usize,
    layout: Layout,
    stamp: impl Fn(usize) -> i64,
    log: impl Fn(usize) -> u64,
) {
    let zstd = layout.zstd;
    let compression = if zstd {
        Some(mcap::Compression::Zstd)
    } else {
        None
    };
    let mut writer = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(compression)
        .chunk_size(Some(16 * 1024))
        .compression_threads(0)
        .emit_summary_records(layout.summary)
        .emit_summary_offsets(layout.summary)
        .repeat_channels(layout.summary)
        .repeat_schemas(layout.summary)
        .create(BufWriter::new(File::create(path).expect("create mcap")))
        .expect("mcap writer");
    let ids: Vec<u16> = channels
        .iter()
        .map(|c| {
            let schema = writer
                .add_schema(c.schema_name, "ros2msg", Imu::ros2msg_schema().as_bytes())
                .expect("schema");
            writer
                .add_channel(schema, c.topic, c.encoding, &BTreeMap::new())
                .expect("channel")
        })
        .collect();
    for i in 0..n {
        let x = i as f64;
        let imu = Imu::angular_rate_only(
            Header {
                stamp: Time::from_nanos(stamp(i)).expect("stamp in range"),
                frame_id: "imu".into(),
            },
            [0.001 * x, -x / 7.0, 0.25 * (i % 13) as f64 - 1.5],
        );
        writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ids[i % ids.len()],
                    sequence: i as u32,
                    log_time: log(i),
                    publish_time: log(i),
                },
                &encode_cdr(&imu),
            )
            .expect("write message");
    }
    writer.finish().expect("finish mcap");
}

/// A plain 200 Hz Imu MCAP of `n` messages, header stamp = log time.
pub fn write_simple_mcap(path: &Path, n: usize, zstd: bool) {
    let t = |i: usize| 1_000_000_000 + 5_000_000 * i as i64;
    let layout = Layout {
        zstd,
        summary: true,
    };
    write_mcap(path, &[IMU_CHANNEL], n, layout, t, |i| t(i) as u64);
}

/// A rosbag2 sqlite3 file of the two tables readers need (`topics`, `messages`), with one topic
/// `/imu` of type `sensor_msgs/msg/Imu` serialized as `format`; the caller adds its messages.
pub fn imu_db3(path: &Path, format: &str) -> rusqlite::Connection {
    let conn = rusqlite::Connection::open(path).expect("create db3");
    conn.execute_batch(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                             serialization_format TEXT NOT NULL);
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                               timestamp INTEGER NOT NULL, data BLOB NOT NULL);",
    )
    .expect("db3 tables");
    conn.execute(
        "INSERT INTO topics VALUES (1, '/imu', 'sensor_msgs/msg/Imu', ?1)",
        [format],
    )
    .expect("db3 topic");
    conn
}

/// A rosbag2 metadata.yaml of the given version listing `files`; `qos_as_list` chooses the
/// version-9 shape of `offered_qos_profiles` (a YAML list) over the older string.
pub fn metadata_yaml(version: u32, storage: &str, files: &[&str], qos_as_list: bool) -> String {
    let qos = if qos_as_list {
        "\n          - history: keep_last\n            depth: 10\n            reliability: reliable\n            durability: volatile\n            deadline:\n              sec: 9223372036\n              nsec: 854775807\n            lifespan:\n              sec: 9223372036\n              nsec: 854775807\n            liveliness: automatic\n            liveliness_lease_duration:\n              sec: 9223372036\n              nsec: 854775807\n            avoid_ros_namespace_conventions: false".to_string()
    } else {
        " \"- history: 3\\n  depth: 0\\n  reliability: 1\\n  durability: 2\\n  deadline:\\n    sec: 0\\n    nsec: 0\\n  lifespan:\\n    sec: 0\\n    nsec: 0\\n  liveliness: 1\\n  liveliness_lease_duration:\\n    sec: 0\\n    nsec: 0\\n  avoid_ros_namespace_conventions: false\"".to_string()
    };
    let listed: String = files.iter().map(|f| format!("\n    - {f}")).collect();
    let file_entries: String = files
        .iter()
        .map(|f| {
            format!(
                "\n    - path: {f}\n      starting_time:\n        nanoseconds_since_epoch: 0\n      duration:\n        nanoseconds: 0\n      message_count: 0"
            )
        })
        .collect();
    format!(
        "rosbag2_bagfile_information:
  version: {version}
  storage_identifier: {storage}
  duration:
    nanoseconds: 0
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 0
  topics_with_message_count:
    - topic_metadata:
        name: /imu
        type: sensor_msgs/msg/Imu
        serialization_format: cdr
        offered_qos_profiles:{qos}
        type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
      message_count: 0
  compression_format: \"\"
  compression_mode: \"\"
  relative_file_paths:{listed}
  files:{file_entries}
  custom_data: ~
  ros_distro: jazzy
"
    )
}

pub fn scratch(name: &str) -> PathBuf {
    eots_testkit::scratch_dir(&format!("eots-io/{name}"))
}

/// An interpreter with `mcap`, `mcap-ros2-support` and `rosbags`: `EOTS_PYTHON`, else the
/// venv `tests/run` builds under `target/`, else the one development machines keep in /tmp.
pub fn python() -> Option<PathBuf> {
    if let Some(explicit) = std::env::var_os("EOTS_PYTHON") {
        return Some(PathBuf::from(explicit));
    }
    [
        eots_testkit::workspace_root().join("target/test-venv/bin/python"),
        PathBuf::from("/tmp/venv/bin/python"),
    ]
    .into_iter()
    .find(|p| p.is_file())
}
