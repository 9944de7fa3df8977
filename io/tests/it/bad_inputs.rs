//! Every kind of broken input gives an `Err` that prints as one line naming the file, and
//! never a panic. Broken files are made from good ones in the scratch directory.

use crate::common;

use std::fs;
use std::path::{Path, PathBuf};

use common::{
    Channel, IMU_CHANNEL, Layout, UNCOMPRESSED, assert_one_line_naming, imu_db3, info, info_error,
    metadata_yaml, read, read_default, read_error, scratch, with_topic, write_mcap,
    write_simple_mcap,
};
use eots_io::{ReadErrorKind, ReadOptions, StampSource, UlogTopic};
use eots_testkit::shared_file;

fn write(path: &Path, bytes: impl AsRef<[u8]>) -> PathBuf {
    fs::write(path, bytes).expect("write scratch file");
    path.to_path_buf()
}

/// `bytes` with byte `at` inverted.
fn flipped(bytes: &[u8], at: usize) -> Vec<u8> {
    let mut out = bytes.to_vec();
    out[at] ^= 0xff;
    out
}

#[test]
fn missing_files_and_directories_are_named() {
    let dir = scratch("missing");
    for path in [dir.join("nope.mcap"), dir.join("no_such_bag_dir/")] {
        let err = read_error(&path, &ReadOptions::default());
        assert!(err.contains("no such file or directory"), "{err}");
        info_error(&path);
    }
}

#[test]
fn empty_files_are_errors_whatever_their_name() {
    let dir = scratch("empty");
    for name in ["flight.mcap", "bag_0.db3", "imu0.csv", "log.ulg", "noext"] {
        let path = write(&dir.join(name), b"");
        let err = read_error(&path, &ReadOptions::default());
        assert!(err.contains("file is empty"), "{err}");
        info_error(&path);
    }
    // A CSV with only its header has no samples.
    let path = write(
        &dir.join("header_only.csv"),
        "#timestamp [ns],w_x,w_y,w_z\n",
    );
    let err = read_error(&path, &ReadOptions::default());
    assert!(err.contains("the CSV has no samples"), "{err}");
}

#[test]
fn directory_without_metadata_suggests_its_files() {
    let dir = scratch("no-metadata");
    write_simple_mcap(&dir.join("rec_0.mcap"), 5, true);
    let err = read_error(&dir, &ReadOptions::default());
    assert!(
        err.contains("no metadata.yaml") && err.contains("rec_0.mcap"),
        "{err}"
    );
}

#[test]
fn garbage_is_refused_by_its_bytes_not_its_name() {
    let dir = scratch("garbage");
    let noise: Vec<u8> = (0..5000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    for name in ["flight.mcap", "flight.db3", "flight.ulg", "flight.bin"] {
        let path = write(&dir.join(name), &noise);
        let err = read_error(&path, &ReadOptions::default());
        assert!(err.contains("not a flight log"), "{err}");
        info_error(&path);
    }
    let mut mcap_magic = b"\x89MCAP0\r\n".to_vec();
    mcap_magic.extend(&noise);
    let path = write(&dir.join("magic_then_noise.mcap"), &mcap_magic);
    let err = read_error(&path, &ReadOptions::default());
    assert!(err.contains("truncated or corrupt MCAP"), "{err}");
    info_error(&path);
    let mut sqlite_magic = b"SQLite format 3\0".to_vec();
    sqlite_magic.extend(&noise);
    let path = write(&dir.join("magic_then_noise.db3"), &sqlite_magic);
    let err = read_error(&path, &ReadOptions::default());
    assert!(err.contains("sqlite3"), "{err}");
    info_error(&path);
    let mut ulog_magic = b"ULog\x01\x12\x35\x01".to_vec();
    ulog_magic.extend(&noise);
    let path = write(&dir.join("magic_then_noise.ulg"), &ulog_magic);
    read_error(&path, &ReadOptions::default());
}

fn cut_points(len: usize) -> Vec<usize> {
    let mut cuts = vec![
        1,
        4,
        8,
        9,
        17,
        30,
        100,
        1000,
        len / 4,
        len / 3,
        len / 2,
        len - 30,
        len - 9,
        len - 1,
    ];
    cuts.retain(|&c| c > 0 && c < len);
    cuts
}

#[test]
fn truncated_mcap_is_an_error_at_every_cut() {
    let dir = scratch("mcap-cut");
    for zstd in [true, false] {
        let good = dir.join(format!("good_{zstd}.mcap"));
        write_simple_mcap(&good, 2000, zstd);
        let bytes = fs::read(&good).unwrap();
        for cut in cut_points(bytes.len()) {
            let path = write(&dir.join(format!("cut_{zstd}_{cut}.mcap")), &bytes[..cut]);
            let err = read_error(&path, &ReadOptions::default());
            if cut >= 8 {
                assert!(
                    err.contains("truncated or corrupt MCAP"),
                    "cut {cut}: {err}"
                );
            }
            info_error(&path);
        }
    }
}

#[test]
fn real_mcap_cut_inside_a_chunk_is_an_error() {
    let Some(good) = shared_file(
        "real_mcap_cut_inside_a_chunk_is_an_error",
        "euroc-v1-01-easy-rosbag2-mcap/euroc-v1-01-easy-rosbag2-mcap.mcap",
    ) else {
        return;
    };
    let bytes = fs::read(&good).unwrap();
    let dir = scratch("real-mcap-cut");
    let path = write(
        &dir.join("euroc_cut.mcap"),
        &bytes[..bytes.len() / 2 + 12_345],
    );
    let err = read_error(&path, &ReadOptions::default());
    assert!(err.contains("truncated or corrupt MCAP"), "{err}");
    info_error(&path);
}

/// Flipping any byte either is caught (CRCs, structure) or changes nothing we read: never a
/// panic, never silently different data.
#[test]
fn flipped_mcap_bytes_never_pass_as_different_data() {
    let dir = scratch("mcap-flip");
    let mut panics = Vec::new();
    for (zstd, step) in [(false, 11), (true, 5)] {
        let good = dir.join(format!("good_{zstd}.mcap"));
        write_simple_mcap(&good, 120, zstd);
        let expected = read_default(&good).expect("good file").series;
        let bytes = fs::read(&good).unwrap();
        let path = dir.join(format!("flipped_{zstd}.mcap"));
        for (n, at) in (0..bytes.len()).step_by(step).enumerate() {
            write(&path, flipped(&bytes, at));
            match read_default(&path) {
                Ok(log) => assert_eq!(log.series, expected, "flip at {at} changed the data"),
                Err(err) => {
                    assert_one_line_naming(&err, &path);
                    if matches!(err.kind(), ReadErrorKind::ParserPanicked { .. }) {
                        panics.push(format!("zstd={zstd} flip at {at}: {err}"));
                    }
                }
            }
            if n % 4 == 0
                && let Err(err) = info(&path)
            {
                assert_one_line_naming(&err, &path);
            }
        }
    }
    // Not a failure: the panic was caught at our boundary. Printed for the record.
    for p in &panics {
        eprintln!("caught dependency panic: {p}");
    }
}

#[test]
fn truncated_db3_is_an_error() {
    let Some(good) = shared_file(
        "truncated_db3_is_an_error",
        "rosbag2-db3-imu/rosbag2_test_0.db3",
    ) else {
        return;
    };
    let bytes = fs::read(&good).unwrap();
    let dir = scratch("db3-cut");
    for cut in [50, 100, 4096, 20_000, bytes.len() / 3, bytes.len() / 2] {
        let path = write(&dir.join(format!("cut_{cut}.db3")), &bytes[..cut]);
        let err = read_error(&path, &ReadOptions::default());
        assert!(err.contains("sqlite3"), "cut {cut}: {err}");
        info_error(&path);
    }
}

/// sqlite has no checksums, so a flipped byte in message data can go unnoticed; what matters
/// is that damage never panics and, when found, names the file.
#[test]
fn flipped_db3_bytes_never_panic() {
    let Some(good) = shared_file(
        "flipped_db3_bytes_never_panic",
        "rosbags-testbag/test_bag_sqlite3/test_bag_sqlite3.db3",
    ) else {
        return;
    };
    let bytes = fs::read(&good).unwrap();
    let dir = scratch("db3-flip");
    let path = dir.join("flipped.db3");
    for at in (0..bytes.len()).step_by(331) {
        write(&path, flipped(&bytes, at));
        if let Err(err) = read(&path, &with_topic("/test/sensor_msgs/imu")) {
            assert_one_line_naming(&err, &path);
        }
        if let Err(err) = info(&path) {
            assert_one_line_naming(&err, &path);
        }
    }
}

#[test]
fn topic_choice_errors_list_the_candidates() {
    let Some(bag) = shared_file("topic_choice_errors_list_the_candidates", "rosbag2-db3-imu")
    else {
        return;
    };
    let err = read_error(&bag, &with_topic("/foo"));
    assert!(
        err.contains("no sensor_msgs/msg/Imu topic named '/foo'; Imu topics: /imu"),
        "{err}"
    );
    let err = read_error(&bag, &with_topic("/battery"));
    assert!(
        err.contains("topic '/battery' is sensor_msgs/msg/BatteryState"),
        "{err}"
    );

    let Some(talker) = shared_file(
        "topic_choice_errors_list_the_candidates",
        "rosbag2-mcap/rosbag2_py_test_resources_mcap_talker_talker.mcap",
    ) else {
        return;
    };
    let err = read_error(&talker, &ReadOptions::default());
    assert!(
        err.contains("no sensor_msgs/msg/Imu topic; topics: /parameter_events (rcl_interfaces/msg/ParameterEvent), /rosout (rcl_interfaces/msg/Log), /topic (std_msgs/msg/String)"),
        "{err}"
    );
    let err = read_error(&talker, &with_topic("/topic"));
    assert!(err.contains("is std_msgs/msg/String"), "{err}");
}

#[test]
fn two_imu_topics_need_a_choice_with_or_without_a_summary() {
    let dir = scratch("two-imu");
    let imu2 = Channel {
        topic: "/imu2",
        ..IMU_CHANNEL
    };
    let t = |i: usize| 1_000_000_000 + 5_000_000 * i as i64;
    for summary in [true, false] {
        let path = dir.join(format!("two_{summary}.mcap"));
        let layout = Layout {
            zstd: true,
            summary,
        };
        write_mcap(&path, &[IMU_CHANNEL, imu2], 100, layout, t, |i| t(i) as u64);
        let err = read_error(&path, &ReadOptions::default());
        assert!(
            err.contains("several sensor_msgs/msg/Imu topics (/imu, /imu2)"),
            "{err}"
        );
        let err = read_error(&path, &with_topic("/imu3"));
        assert!(err.contains("Imu topics: /imu, /imu2"), "{err}");
        let log = read(&path, &with_topic("/imu2")).expect("chosen");
        assert_eq!(log.series.len(), 50);
        assert_eq!(log.series.t_ns[0], t(1), "odd messages went to /imu2");
    }
}

#[test]
fn serialization_other_than_cdr_is_refused() {
    let dir = scratch("not-cdr");
    let ros1 = Channel {
        encoding: "ros1",
        ..IMU_CHANNEL
    };
    let path = dir.join("ros1.mcap");
    let t = |i: usize| 1_000_000_000 + i as i64;
    write_mcap(&path, &[ros1], 10, UNCOMPRESSED, t, |i| t(i) as u64);
    let err = read_error(&path, &ReadOptions::default());
    assert!(err.contains("serialization format 'ros1'"), "{err}");
    let err = info_error(&path);
    assert!(err.contains("serialization format 'ros1'"), "{err}");

    let db3 = dir.join("wrong.db3");
    drop(imu_db3(&db3, "wrong_format"));
    let err = read_error(&db3, &ReadOptions::default());
    assert!(err.contains("serialization format 'wrong_format'"), "{err}");
    let err = info_error(&db3);
    assert!(err.contains("serialization format"), "{err}");
}

#[test]
fn undecodable_imu_payload_names_the_message() {
    let dir = scratch("bad-payload");
    let db3 = dir.join("bad_payload.db3");
    imu_db3(&db3, "cdr")
        .execute_batch("INSERT INTO messages VALUES (1, 1, 5, x'0001000001000000');")
        .unwrap();
    let err = read_error(&db3, &ReadOptions::default());
    assert!(
        err.contains("message 0 on '/imu' is not a valid sensor_msgs/msg/Imu"),
        "{err}"
    );
}

#[test]
fn metadata_problems_are_reported_against_metadata_yaml() {
    let dir = scratch("bad-metadata");
    write_simple_mcap(&dir.join("bag_0.mcap"), 10, true);
    let meta = dir.join("metadata.yaml");
    let cases: [(&str, String); 5] = [
        (
            "lists 'gone.mcap'",
            metadata_yaml(9, "mcap", &["gone.mcap"], true),
        ),
        (
            "bad rosbag2 metadata.yaml",
            "rosbag2_bagfile_information: [unclosed".to_string(),
        ),
        ("bad rosbag2 metadata.yaml", String::new()),
        (
            "bad rosbag2 metadata.yaml",
            "something_else: 1\n".to_string(),
        ),
        (
            "decompress it first",
            metadata_yaml(9, "mcap", &["bag_0.mcap"], true)
                .replace("compression_mode: \"\"", "compression_mode: FILE")
                .replace("compression_format: \"\"", "compression_format: zstd"),
        ),
    ];
    for (expected, text) in cases {
        write(&meta, text);
        let err = match read_default(&dir) {
            Ok(_) => panic!("accepted a bag whose metadata should say: {expected}"),
            Err(err) => assert_one_line_naming(&err, &meta),
        };
        assert!(err.contains(expected), "{err}");
        let err = match info(&dir) {
            Ok(_) => panic!("bag_info accepted: {expected}"),
            Err(err) => assert_one_line_naming(&err, &meta),
        };
        assert!(err.contains(expected), "{err}");
    }
}

#[test]
fn csv_problems_name_the_line() {
    let dir = scratch("bad-csv");
    let header = "#timestamp [ns],w_x [rad s^-1],w_y [rad s^-1],w_z [rad s^-1]\n";
    let good = "1403715273262142976,-0.0991,0.1473,0.0272\n";
    let cases = [
        (
            "bad_number.csv",
            format!("{header}{good}1403715273267142912,0.1,abc,0.3\n"),
            "line 3: w_y 'abc' is not a number",
        ),
        (
            "short_row.csv",
            format!("{header}{good}1403715273267142912,0.1,0.2\n"),
            "line 3: too few columns (3 found",
        ),
        (
            "partial_line.csv",
            format!("{header}{good}1403715273267142912,0.1,0.2"),
            "line 3: last line has no newline",
        ),
        (
            "float_time.csv",
            format!("{header}1.4e18,0.1,0.2,0.3\n"),
            "line 2: timestamp '1.4e18' is not an integer",
        ),
        (
            "empty_field.csv",
            format!("{header}{good}1403715273267142912,,0.2,0.3\n"),
            "line 3: w_x '' is not a number",
        ),
    ];
    for (name, text, expected) in cases {
        let path = write(&dir.join(name), text);
        let err = read_error(&path, &ReadOptions::default());
        assert!(err.contains(expected), "{name}: {err}");
        let err = info_error(&path);
        assert!(err.contains("EuRoC CSV has no topics"), "{err}");
    }
    let path = write(&dir.join("latin1.csv"), b"#t\n1,0.5,0.5,0.5 \xe9\n");
    let err = read_error(&path, &ReadOptions::default());
    assert!(err.contains("line 2: not UTF-8"), "{err}");
    // Windows line endings, spaces and extra columns are fine.
    let path = write(&dir.join("crlf.csv"), "#t\r\n7, 0.5 ,0.25,1e-3,9.8,0,0\r\n");
    let log = read_default(&path).expect("crlf csv");
    assert_eq!(log.series.t_ns, [7]);
    assert_eq!(log.series.rate_rad_s, [vec![0.5], vec![0.25], vec![1e-3]]);
}

#[test]
fn truncated_ulog_is_an_error_at_every_cut() {
    let Some(good) = shared_file(
        "truncated_ulog_is_an_error_at_every_cut",
        "px4-ulog/sample_log_small.ulg",
    ) else {
        return;
    };
    let bytes = fs::read(&good).unwrap();
    let dir = scratch("ulog-cut");
    // 16 is the end of the file header: a log without messages, "no sensor_combined".
    for cut in [
        8,
        10,
        16,
        17,
        19,
        500,
        5_000,
        bytes.len() / 2 + 7,
        bytes.len() - 1,
    ] {
        let path = write(&dir.join(format!("cut_{cut}.ulg")), &bytes[..cut]);
        for topic in [UlogTopic::SensorCombined, UlogTopic::VehicleAngularVelocity] {
            let opts = ReadOptions {
                ulog_topic: topic,
                ..ReadOptions::default()
            };
            let err = read_error(&path, &opts);
            assert!(err.contains("cut short") || cut == 16, "cut {cut}: {err}");
        }
    }
}

#[test]
fn flipped_ulog_bytes_never_panic() {
    let Some(good) = shared_file(
        "flipped_ulog_bytes_never_panic",
        "px4-ulog/sample_log_small.ulg",
    ) else {
        return;
    };
    let bytes = fs::read(&good).unwrap();
    let dir = scratch("ulog-flip");
    let path = dir.join("flipped.ulg");
    // Dense in the header and definitions, sparse in the data.
    let mut positions: Vec<usize> = (0..4000).step_by(13).collect();
    positions.extend((4000..bytes.len()).step_by(bytes.len() / 40));
    for at in positions {
        write(&path, flipped(&bytes, at));
        if let Err(err) = read_default(&path) {
            assert_one_line_naming(&err, &path);
        }
    }
}

#[test]
fn all_zero_header_stamps_fall_back_to_log_time_and_say_so() {
    let dir = scratch("zero-stamps");
    let path = dir.join("zero.mcap");
    let log_t = |i: usize| 7_000_000_000 + 10_000_000 * i as u64;
    write_mcap(&path, &[IMU_CHANNEL], 20, UNCOMPRESSED, |_| 0, log_t);
    let log = read_default(&path).expect("zero stamps");
    assert_eq!(
        log.series.t_ns,
        (0..20).map(|i| log_t(i) as i64).collect::<Vec<_>>()
    );
    assert_eq!(log.notes.len(), 1);
    assert!(
        log.notes[0].contains("every header.stamp on /imu is zero"),
        "{:?}",
        log.notes
    );
    let by_log = read(
        &path,
        &ReadOptions {
            stamp: StampSource::Log,
            ..ReadOptions::default()
        },
    )
    .expect("log stamps");
    assert!(by_log.notes.is_empty());
}

#[test]
fn log_time_beyond_i64_is_an_error() {
    let dir = scratch("huge-log-time");
    let path = dir.join("huge.mcap");
    write_mcap(
        &path,
        &[IMU_CHANNEL],
        3,
        UNCOMPRESSED,
        |i| i as i64,
        |i| u64::MAX - i as u64,
    );
    let err = read_error(&path, &ReadOptions::default());
    assert!(err.contains("beyond i64"), "{err}");
}
