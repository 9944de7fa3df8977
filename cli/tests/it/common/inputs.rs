//! Small valid inputs of every kind `eots` reads, built by the test itself (no third-party
//! files): Imu bags as MCAP, rosbag2 sqlite3 and split bag directories, EuRoC CSV, PX4 ULog.
//! The bad-input tests break them one fault at a time; the fuzzer mutates them.

use std::path::Path;

use eots_io::{BagWriter, BagWriterOptions, ChunkCompression};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::encode_cdr;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::{Float64MultiArray, Header};

/// First stamp of every generated log, ns (1 s after the epoch: a valid ROS time).
pub const T0_NS: i64 = 1_000_000_000;

/// A broadband-ish body rate at sample `i` of a `rate_hz` log, rad/s (the CSV helper's signal).
pub fn gyro(i: usize, rate_hz: f64) -> [f64; 3] {
    let t = i as f64 / rate_hz;
    [
        0.1 * (t * 0.7).sin() + 0.02 * (t * 71.0).sin(),
        0.05 * (t * 1.3).cos() + 0.01 * (t * 230.0).sin(),
        0.03 + 0.04 * (t * 0.31).sin(),
    ]
}

/// Stamp of sample `i` at `rate_hz`, ns.
pub fn stamp_ns(i: usize, rate_hz: f64) -> i64 {
    T0_NS + (i as f64 * 1e9 / rate_hz).round() as i64
}

pub fn imu(t_ns: i64, xyz: [f64; 3]) -> Imu {
    Imu::angular_rate_only(
        Header {
            stamp: Time::from_nanos(t_ns).expect("stamp in ROS time range"),
            frame_id: "imu".into(),
        },
        xyz,
    )
}

/// An MCAP of `n` `sensor_msgs/msg/Imu` on `/imu` at `rate_hz` (chunk CRCs on, as our writer
/// always writes them), rates from `rate(i)`.
pub fn write_imu_mcap(
    path: &Path,
    rate_hz: f64,
    n: usize,
    compression: ChunkCompression,
    rate: impl Fn(usize) -> [f64; 3],
) {
    let mut bag = BagWriter::create(
        path,
        BagWriterOptions {
            compression,
            chunk_size: 16 * 1024,
            ..BagWriterOptions::default()
        },
    )
    .expect("create bag");
    let topic = bag
        .add_topic::<Imu>("/imu", Default::default())
        .expect("add /imu");
    for i in 0..n {
        let t = stamp_ns(i, rate_hz);
        bag.write(topic, t, t, &imu(t, rate(i))).expect("write imu");
    }
    bag.finish().expect("finish bag");
}

/// An MCAP whose only topic, `/imu`, is `std_msgs/msg/Float64MultiArray` of `len` values.
pub fn write_wrong_type_mcap(path: &Path, n: usize, len: usize) {
    write_array_mcap(path, 0..n, 200.0, |_| vec![0.1; len]);
}

/// An MCAP whose `/imu` is `std_msgs/msg/Float64MultiArray`: message `i` of `indices` logged
/// at sample `i`'s time at `rate_hz`, holding `data(i)`.
pub fn write_array_mcap(
    path: &Path,
    indices: std::ops::Range<usize>,
    rate_hz: f64,
    data: impl Fn(usize) -> Vec<f64>,
) {
    let mut bag = BagWriter::create(path, BagWriterOptions::default()).expect("create bag");
    let topic = bag
        .add_topic::<Float64MultiArray>("/imu", Default::default())
        .expect("add topic");
    for i in indices {
        let t = stamp_ns(i, rate_hz);
        let msg = Float64MultiArray::from_data(data(i));
        bag.write(topic, t, t, &msg).expect("write");
    }
    bag.finish().expect("finish bag");
}

/// An Imu MCAP whose messages are `payload(i)` as stored bytes (e.g. cut short).
pub fn write_raw_imu_mcap(path: &Path, n: usize, payload: impl Fn(usize) -> Vec<u8>) {
    let mut bag = BagWriter::create(path, BagWriterOptions::default()).expect("create bag");
    let topic = bag
        .add_topic::<Imu>("/imu", Default::default())
        .expect("add /imu");
    for i in 0..n {
        let t = stamp_ns(i, 200.0);
        bag.write_raw(topic, t, t, &payload(i)).expect("write raw");
    }
    bag.finish().expect("finish bag");
}

/// The CDR bytes of Imu sample `i` at `rate_hz`.
pub fn imu_cdr(i: usize, rate_hz: f64, xyz: [f64; 3]) -> Vec<u8> {
    encode_cdr(&imu(stamp_ns(i, rate_hz), xyz))
}

/// A rosbag2 sqlite3 file (the schema rosbag2 writes: `topics`, `messages`) with `n` messages
/// of type `type_name` on `/imu` at `rate_hz`, stored bytes `payload(i)`.
pub fn write_db3(
    path: &Path,
    type_name: &str,
    rate_hz: f64,
    n: usize,
    payload: impl Fn(usize) -> Vec<u8>,
) {
    let _ = std::fs::remove_file(path);
    let mut conn = rusqlite::Connection::open(path).expect("create db3");
    conn.execute_batch(
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
         INSERT INTO schema VALUES (4, 'jazzy');
         CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL,
                               metadata TEXT NOT NULL);
         CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                             serialization_format TEXT NOT NULL,
                             offered_qos_profiles TEXT NOT NULL, type_description_hash TEXT NOT NULL);
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                               timestamp INTEGER NOT NULL, data BLOB NOT NULL);
         CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
    )
    .expect("schema");
    conn.execute(
        "INSERT INTO topics VALUES (1, '/imu', ?1, 'cdr', '', '')",
        [type_name],
    )
    .expect("topic");
    let tx = conn.transaction().expect("transaction");
    {
        let mut insert = tx
            .prepare("INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?1, ?2)")
            .expect("prepare");
        for i in 0..n {
            insert
                .execute(rusqlite::params![stamp_ns(i, rate_hz), payload(i)])
                .expect("insert");
        }
    }
    tx.commit().expect("commit");
}

/// A db3 of `n` good Imu messages at `rate_hz`.
pub fn write_imu_db3(path: &Path, rate_hz: f64, n: usize, rate: impl Fn(usize) -> [f64; 3]) {
    write_db3(path, Imu::TYPE_NAME, rate_hz, n, |i| {
        imu_cdr(i, rate_hz, rate(i))
    });
}

/// A rosbag2 `metadata.yaml` (the fields a reader needs; rosbag2's own have more) listing
/// `files` in order.
pub fn metadata_yaml(storage: &str, files: &[&str]) -> String {
    let listed: String = files.iter().map(|f| format!("\n    - {f}")).collect();
    format!(
        "rosbag2_bagfile_information:
  version: 9
  storage_identifier: {storage}
  duration:
    nanoseconds: 0
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 0
  topics_with_message_count: []
  compression_format: \"\"
  compression_mode: \"\"
  relative_file_paths:{listed}
  custom_data: ~
  ros_distro: jazzy
"
    )
}

/// A split bag in `dir`: `parts` MCAP files of `per_part` Imu messages each at `rate_hz`,
/// continuous in time, and the metadata.yaml listing them. Returns the file names.
pub fn write_split_bag(dir: &Path, parts: usize, per_part: usize, rate_hz: f64) -> Vec<String> {
    std::fs::create_dir_all(dir).expect("bag dir");
    let mut names = Vec::new();
    for part in 0..parts {
        let name = format!("split_{part}.mcap");
        let path = dir.join(&name);
        let mut bag = BagWriter::create(&path, BagWriterOptions::default()).expect("create");
        let topic = bag
            .add_topic::<Imu>("/imu", Default::default())
            .expect("add /imu");
        for k in 0..per_part {
            let i = part * per_part + k;
            let t = stamp_ns(i, rate_hz);
            bag.write(topic, t, t, &imu(t, gyro(i, rate_hz)))
                .expect("write");
        }
        bag.finish().expect("finish");
        names.push(name);
    }
    let listed: Vec<&str> = names.iter().map(String::as_str).collect();
    std::fs::write(dir.join("metadata.yaml"), metadata_yaml("mcap", &listed)).expect("metadata");
    names
}

pub use eots_testkit::ulog::{SENSOR_COMBINED_FORMAT, sensor_combined, ulog_bytes};

/// A `sensor_combined` ULog of `n` samples at `rate_hz`, rates from `rate(i)`.
pub fn write_ulog(path: &Path, rate_hz: f64, n: usize, rate: impl Fn(usize) -> [f32; 3]) {
    let bytes = ulog_bytes(SENSOR_COMBINED_FORMAT, n, |i| {
        let t_us = (stamp_ns(i, rate_hz) / 1000) as u64;
        sensor_combined(t_us, rate(i))
    });
    std::fs::write(path, bytes).expect("write ulog");
}

/// [`gyro`] as the f32 a ULog holds.
pub fn gyro_f32(i: usize, rate_hz: f64) -> [f32; 3] {
    gyro(i, rate_hz).map(|v| v as f32)
}
