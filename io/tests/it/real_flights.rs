//! Real flight logs written by other people's software read correctly, and the same flight
//! gives the same bits whatever container it comes in.

use crate::common;

use common::{assert_bit_identical, read, read_default, read_error, with_topic};
use eots_io::{InputFormat, ReadOptions, StampSource, UlogTopic};
use eots_testkit::shared_file;

fn median_interval_s(t_ns: &[i64]) -> f64 {
    let mut d: Vec<i64> = t_ns.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_unstable();
    d[d.len() / 2] as f64 * 1e-9
}

fn rms(values: &[f64]) -> f64 {
    (values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt()
}

#[test]
fn euroc_flight_is_bit_identical_from_csv_mcap_and_sqlite3() {
    let name = "euroc_flight_is_bit_identical_from_csv_mcap_and_sqlite3";
    let Some(csv) = shared_file(name, "euroc-v1-01-easy/imu0.csv") else {
        return;
    };
    let Some(data) = eots_testkit::shared_data(name) else {
        return;
    };
    let from_csv = read_default(&csv).expect("EuRoC CSV");
    assert_eq!(from_csv.format, InputFormat::EurocCsv);
    assert_eq!(from_csv.series.len(), 29_120);

    // The first data row, parsed by hand with the standard library.
    let text = std::fs::read_to_string(&csv).expect("read csv");
    let first: Vec<&str> = text
        .lines()
        .find(|l| !l.starts_with('#'))
        .expect("a data row")
        .split(',')
        .collect();
    assert_eq!(from_csv.series.t_ns[0], first[0].parse::<i64>().unwrap());
    for axis in 0..3 {
        let expected: f64 = first[1 + axis].parse().unwrap();
        assert_eq!(
            from_csv.series.rate_rad_s[axis][0].to_bits(),
            expected.to_bits()
        );
    }
    let duration_s = (from_csv.series.t_ns[29_119] - from_csv.series.t_ns[0]) as f64 * 1e-9;
    assert!((duration_s - 145.6).abs() < 0.01, "{duration_s}");

    for (rel, format) in [
        ("euroc-v1-01-easy-rosbag2-mcap", InputFormat::Rosbag2Dir),
        (
            "euroc-v1-01-easy-rosbag2-mcap/euroc-v1-01-easy-rosbag2-mcap.mcap",
            InputFormat::Mcap,
        ),
        ("euroc-v1-01-easy-rosbag2-sqlite3", InputFormat::Rosbag2Dir),
        (
            "euroc-v1-01-easy-rosbag2-sqlite3/euroc-v1-01-easy-rosbag2-sqlite3.db3",
            InputFormat::Sqlite3,
        ),
        (
            "euroc-v1-01-easy-rosbag2-mcap/metadata.yaml",
            InputFormat::Rosbag2Dir,
        ),
    ] {
        let log = read_default(&data.join(rel)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(log.format, format, "{rel}");
        assert_eq!(log.source, "/imu", "{rel}");
        assert!(log.notes.is_empty(), "{rel}: {:?}", log.notes);
        assert_bit_identical(&log.series, &from_csv.series, rel);
    }
}

#[test]
fn euroc_flight_has_the_documented_gyro_rms() {
    let Some(csv) = shared_file(
        "euroc_flight_has_the_documented_gyro_rms",
        "euroc-v1-01-easy/imu0.csv",
    ) else {
        return;
    };
    let s = read_default(&csv).expect("EuRoC CSV").series;
    let t0 = s.t_ns[0];
    let in_flight: Vec<usize> = (0..s.len())
        .filter(|&i| (5.0..=140.0).contains(&((s.t_ns[i] - t0) as f64 * 1e-9)))
        .collect();
    let expected = [0.277, 0.119, 0.174];
    for (axis, want) in expected.iter().enumerate() {
        let values: Vec<f64> = in_flight.iter().map(|&i| s.rate_rad_s[axis][i]).collect();
        let got = rms(&values);
        assert!((got - want).abs() < 0.002, "axis {axis}: {got}");
    }
    assert!((median_interval_s(&s.t_ns) - 0.005).abs() < 1e-6);
}

#[test]
fn bag_log_time_stamps_are_offered_too() {
    let Some(bag) = shared_file(
        "bag_log_time_stamps_are_offered_too",
        "euroc-v1-01-easy-rosbag2-mcap",
    ) else {
        return;
    };
    let opts = ReadOptions {
        stamp: StampSource::Log,
        ..ReadOptions::default()
    };
    let by_log = read(&bag, &opts).expect("log stamps");
    let by_header = read_default(&bag).expect("header stamps");
    assert_eq!(by_log.series.len(), 29_120);
    assert_eq!(by_log.series.rate_rad_s, by_header.series.rate_rad_s);
    // rosbags wrote the CSV time as both header stamp and log time.
    assert_eq!(by_log.series.t_ns, by_header.series.t_ns);
}

#[test]
fn rosbags_testbag_imu_is_identical_from_mcap_and_sqlite3() {
    let name = "rosbags_testbag_imu_is_identical_from_mcap_and_sqlite3";
    let Some(data) = eots_testkit::shared_data(name) else {
        return;
    };
    let topic = with_topic("/test/sensor_msgs/imu");
    let mcap = read(&data.join("rosbags-testbag/test_bag_mcap"), &topic).expect("mcap bag");
    let sqlite = read(&data.join("rosbags-testbag/test_bag_sqlite3"), &topic).expect("db3 bag");
    assert_eq!(mcap.source, "/test/sensor_msgs/imu");
    assert_eq!(mcap.series.len(), 2);
    // The two copies were recorded a moment apart, so only their header stamps differ (in the
    // files themselves: the payloads past the stamp are byte-identical). The stamps below are
    // the sec/nanosec fields of the raw CDR, decoded independently.
    assert_eq!(
        mcap.series.t_ns,
        [1_749_315_324_953_324_032, 1_749_315_325_013_542_912]
    );
    assert_eq!(
        sqlite.series.t_ns,
        [1_749_315_324_728_548_096, 1_749_315_324_789_195_008]
    );
    let mut sqlite_restamped = sqlite.series.clone();
    sqlite_restamped.t_ns = mcap.series.t_ns.clone();
    assert_bit_identical(&mcap.series, &sqlite_restamped, "rosbags testbag");
    assert!(
        mcap.series
            .rate_rad_s
            .iter()
            .all(|axis| axis.iter().any(|v| *v != 0.0))
    );
    // It is the only Imu topic among ~90, so no --topic is needed either.
    let default = read_default(&data.join("rosbags-testbag/test_bag_mcap/test_bag_mcap.mcap"))
        .expect("single Imu topic chosen by itself");
    assert_bit_identical(&default.series, &mcap.series, "default topic");
}

#[test]
fn plotjuggler_db3_bag_reads_1565_samples_despite_its_stale_file_path() {
    let Some(bag) = shared_file(
        "plotjuggler_db3_bag_reads_1565_samples_despite_its_stale_file_path",
        "rosbag2-db3-imu",
    ) else {
        return;
    };
    // metadata.yaml (version 2) lists rosbag2_test/rosbag2_test_0.db3; the file is beside it.
    let log = read_default(&bag).expect("db3 bag");
    assert_eq!(log.format, InputFormat::Rosbag2Dir);
    assert_eq!(log.source, "/imu");
    assert_eq!(log.series.len(), 1_565);
    assert!((median_interval_s(&log.series.t_ns) - 0.04).abs() < 0.002);
    let err = read_error(&bag, &with_topic("/battery"));
    assert!(err.contains("sensor_msgs/msg/BatteryState"), "{err}");
}

#[test]
fn px4_sensor_combined_reads_at_250_hz_for_69_s() {
    let Some(ulg) = shared_file(
        "px4_sensor_combined_reads_at_250_hz_for_69_s",
        "px4-ulog/sample.ulg",
    ) else {
        return;
    };
    let log = read_default(&ulg).expect("sample.ulg");
    assert_eq!(log.format, InputFormat::Ulog);
    assert_eq!(log.source, "sensor_combined.gyro_rad");
    let s = &log.series;
    let duration_s = (s.t_ns[s.len() - 1] - s.t_ns[0]) as f64 * 1e-9;
    assert!((duration_s - 69.0).abs() < 1.0, "{duration_s}");
    let rate_hz = 1.0 / median_interval_s(&s.t_ns);
    assert!((rate_hz - 250.0).abs() < 10.0, "{rate_hz}");
    // Hand-held, never armed: rates of a few tenths of a rad/s, nothing absurd.
    for axis in &s.rate_rad_s {
        let r = rms(axis);
        assert!((0.01..2.0).contains(&r), "rms {r}");
        assert!(axis.iter().all(|v| v.abs() < 35.0), "beyond a gyro's range");
    }
    // ULog microseconds became nanoseconds.
    assert!(s.t_ns.iter().all(|t| t % 1000 == 0));
}

#[test]
fn px4_vehicle_angular_velocity_reads_at_400_hz() {
    let Some(ulg) = shared_file(
        "px4_vehicle_angular_velocity_reads_at_400_hz",
        "px4-ulog/sample_log_small.ulg",
    ) else {
        return;
    };
    let opts = ReadOptions {
        ulog_topic: UlogTopic::VehicleAngularVelocity,
        ..ReadOptions::default()
    };
    let log = read(&ulg, &opts).expect("sample_log_small.ulg");
    assert_eq!(log.source, "vehicle_angular_velocity.xyz");
    let s = &log.series;
    let rate_hz = 1.0 / median_interval_s(&s.t_ns);
    assert!((rate_hz - 400.0).abs() < 15.0, "{rate_hz}");
    let duration_s = (s.t_ns[s.len() - 1] - s.t_ns[0]) as f64 * 1e-9;
    assert!((duration_s - 6.5).abs() < 0.2, "{duration_s}");
    for axis in &s.rate_rad_s {
        assert!(rms(axis) < 1.0 && axis.iter().all(|v| v.is_finite() && v.abs() < 35.0));
    }
    assert!(
        s.t_ns.windows(2).all(|w| w[1] > w[0]),
        "timestamp_sample increases"
    );

    // sample.ulg predates vehicle_angular_velocity: the error lists what it does log.
    let Some(old) = shared_file(
        "px4_vehicle_angular_velocity_reads_at_400_hz",
        "px4-ulog/sample.ulg",
    ) else {
        return;
    };
    let err = read_error(&old, &opts);
    assert!(
        err.contains("vehicle_angular_velocity") && err.contains("sensor_combined"),
        "{err}"
    );
}
