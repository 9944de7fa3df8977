//! The readers over bytes in memory (`read_flight_log_bytes`, `bag_info_bytes`): the same
//! results as from the file, and property tests over damaged bytes: no input panics, every
//! refusal is one line naming the input, and a damaged MCAP is never read as other data (its
//! CRCs). `PROPTEST_CASES=20000` runs more cases; a failure prints the shrunk input's mutations.

use std::path::PathBuf;
use std::sync::OnceLock;

use proptest::prelude::*;

use crate::common::{
    IMU_CHANNEL, Layout, assert_bit_identical, assert_one_line_naming, imu_db3, no_panic, scratch,
    test_series, write_mcap,
};
use eots_io::{ReadOptions, bag_info, bag_info_bytes, read_flight_log, read_flight_log_bytes};
use eots_msgs::encode_cdr;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;

/// One MCAP of each layout: plain or zstd chunks, with or without a summary section. (Seeds are
/// written under a scratch folder of this process: nextest runs these tests side by side.)
fn mcap_seeds() -> &'static [(PathBuf, Vec<u8>)] {
    static SEEDS: OnceLock<Vec<(PathBuf, Vec<u8>)>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let dir = scratch(&format!("in-memory-mcap-{}", std::process::id()));
        let t = |i: usize| 1_000_000_000 + 5_000_000 * i as i64;
        [(false, true), (true, true), (false, false), (true, false)]
            .iter()
            .map(|&(zstd, summary)| {
                let path = dir.join(format!("zstd{zstd}_summary{summary}.mcap"));
                write_mcap(
                    &path,
                    &[IMU_CHANNEL],
                    300,
                    Layout { zstd, summary },
                    t,
                    |i| t(i) as u64,
                );
                let bytes = std::fs::read(&path).unwrap();
                (path, bytes)
            })
            .collect()
    })
}

/// A rosbag2 sqlite3 file of 200 Imu messages on `/imu`.
fn db3_seed() -> &'static (PathBuf, Vec<u8>) {
    static SEED: OnceLock<(PathBuf, Vec<u8>)> = OnceLock::new();
    SEED.get_or_init(|| {
        let path = scratch(&format!("in-memory-db3-{}", std::process::id())).join("bag.db3");
        let conn = imu_db3(&path, "cdr");
        let series = test_series(200, 2_000_000_000);
        for (k, &t) in series.t_ns.iter().enumerate() {
            let rates = [0, 1, 2].map(|a| series.rate_rad_s[a][k]);
            let imu = Imu::angular_rate_only(Header::default(), rates);
            conn.execute(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?1, ?2)",
                rusqlite::params![t, encode_cdr(&imu)],
            )
            .unwrap();
        }
        drop(conn);
        let bytes = std::fs::read(&path).unwrap();
        (path, bytes)
    })
}

/// An EuRoC `imu0.csv` of 100 rows.
fn csv_seed() -> &'static (PathBuf, Vec<u8>) {
    static SEED: OnceLock<(PathBuf, Vec<u8>)> = OnceLock::new();
    SEED.get_or_init(|| {
        let path = scratch(&format!("in-memory-csv-{}", std::process::id())).join("imu0.csv");
        let mut text = String::from(
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1]\n",
        );
        let series = test_series(100, 3_000_000_000);
        for (k, t) in series.t_ns.iter().enumerate() {
            let r = |a: usize| series.rate_rad_s[a][k];
            text.push_str(&format!("{t},{:e},{:e},{:e}\n", r(0), r(1), r(2)));
        }
        std::fs::write(&path, &text).unwrap();
        (path, text.into_bytes())
    })
}

#[test]
fn bytes_in_memory_read_as_their_file_does() {
    let mut seeds: Vec<(PathBuf, Vec<u8>)> = mcap_seeds().to_vec();
    seeds.push(db3_seed().clone());
    seeds.push(csv_seed().clone());
    // A real PX4 log, where ../shared/data is (skipped loudly where not).
    if let Some(ulog) = eots_testkit::shared_file(
        "bytes_in_memory_read_as_their_file_does",
        "px4-ulog/sample_log_small.ulg",
    ) {
        let bytes = std::fs::read(&ulog).unwrap();
        seeds.push((ulog, bytes));
    }
    let opts = ReadOptions::default();
    for (path, bytes) in &seeds {
        let from_file = read_flight_log(path, &opts, &mut |_, _| {}).unwrap();
        let from_bytes = read_flight_log_bytes(path, bytes, &opts).unwrap();
        assert_eq!(from_bytes.format, from_file.format, "{}", path.display());
        assert_eq!(from_bytes.source, from_file.source, "{}", path.display());
        assert_eq!(from_bytes.notes, from_file.notes, "{}", path.display());
        assert_bit_identical(
            &from_bytes.series,
            &from_file.series,
            &path.display().to_string(),
        );
        if !path.extension().is_some_and(|e| e == "csv" || e == "ulg") {
            assert_eq!(
                bag_info_bytes(path, bytes).unwrap(),
                bag_info(path).unwrap()
            );
        }
    }
}

/// One change to a file's bytes; positions are taken modulo the length.
#[derive(Debug, Clone)]
enum Damage {
    FlipBit {
        at: usize,
        bit: u8,
    },
    Overwrite {
        at: usize,
        with: Vec<u8>,
    },
    Insert {
        at: usize,
        bytes: Vec<u8>,
    },
    Delete {
        at: usize,
        len: usize,
    },
    Truncate {
        at: usize,
    },
    /// A copy of `len` bytes from `from` written over `at` (a record or chunk duplicated).
    Copy {
        from: usize,
        at: usize,
        len: usize,
    },
}

fn damage() -> impl Strategy<Value = Damage> {
    let bytes = proptest::collection::vec(any::<u8>(), 1..9);
    prop_oneof![
        4 => (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Damage::FlipBit { at, bit }),
        2 => (any::<usize>(), bytes.clone()).prop_map(|(at, with)| Damage::Overwrite { at, with }),
        1 => (any::<usize>(), bytes).prop_map(|(at, bytes)| Damage::Insert { at, bytes }),
        1 => (any::<usize>(), 1usize..64).prop_map(|(at, len)| Damage::Delete { at, len }),
        1 => any::<usize>().prop_map(|at| Damage::Truncate { at }),
        1 => (any::<usize>(), any::<usize>(), 1usize..256)
            .prop_map(|(from, at, len)| Damage::Copy { from, at, len }),
    ]
}

fn apply(bytes: &mut Vec<u8>, d: &Damage) {
    if bytes.is_empty() {
        return;
    }
    let n = bytes.len();
    match d {
        Damage::FlipBit { at, bit } => bytes[at % n] ^= 1 << bit,
        Damage::Overwrite { at, with } => {
            for (k, b) in with.iter().enumerate() {
                if let Some(x) = bytes.get_mut(at % n + k) {
                    *x = *b;
                }
            }
        }
        Damage::Insert { at, bytes: new } => {
            let at = at % (n + 1);
            bytes.splice(at..at, new.iter().copied());
        }
        Damage::Delete { at, len } => {
            let at = at % n;
            bytes.drain(at..(at + len).min(n));
        }
        Damage::Truncate { at } => bytes.truncate(at % n),
        Damage::Copy { from, at, len } => {
            let from = from % n;
            let piece: Vec<u8> = bytes[from..(from + len).min(n)].to_vec();
            let at = at % n;
            for (k, b) in piece.into_iter().enumerate() {
                if let Some(x) = bytes.get_mut(at + k) {
                    *x = b;
                }
            }
        }
    }
}

fn damaged(bytes: &[u8], damage: &[Damage]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for d in damage {
        apply(&mut out, d);
    }
    out
}

/// (stamp, rate bits) of every sample of a series.
fn samples(series: &eots_core::series::RateSeries) -> Vec<(i64, [u64; 3])> {
    (0..series.t_ns.len())
        .map(|k| {
            (
                series.t_ns[k],
                [0, 1, 2].map(|a| series.rate_rad_s[a][k].to_bits()),
            )
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::default() })]

    /// MCAP checks a CRC over every chunk, the data section and the summary: damage is refused
    /// in one line, or read as exactly what was written (a damaged summary is only skipped).
    #[test]
    fn damaged_mcap_is_refused_in_one_line_or_read_as_written(
        seed in 0usize..4,
        damage in proptest::collection::vec(damage(), 1..4),
    ) {
        let (path, good) = &mcap_seeds()[seed];
        let bytes = damaged(good, &damage);
        let opts = ReadOptions::default();
        let original = samples(&read_flight_log_bytes(path, good, &opts).unwrap().series);
        match no_panic("damaged MCAP", || read_flight_log_bytes(path, &bytes, &opts)) {
            Ok(log) => {
                let got = samples(&log.series);
                let first = (0..got.len().max(original.len())).find(|&k| got.get(k) != original.get(k));
                prop_assert!(
                    first.is_none(),
                    "read as other data: {} samples of {}, first difference at sample {:?}",
                    got.len(),
                    original.len(),
                    first
                );
            }
            Err(err) => { assert_one_line_naming(&err, path); }
        }
        if let Err(err) = no_panic("damaged MCAP info", || bag_info_bytes(path, &bytes)) {
            assert_one_line_naming(&err, path);
        }
    }

    /// sqlite3 has no checksums: a damaged value can pass unnoticed. What must hold is that no
    /// damage panics and every refusal is one line naming the file.
    #[test]
    fn damaged_db3_is_refused_in_one_line_or_read(
        damage in proptest::collection::vec(damage(), 1..4),
    ) {
        let (path, good) = db3_seed();
        let bytes = damaged(good, &damage);
        if let Err(err) = no_panic("damaged db3", || {
            read_flight_log_bytes(path, &bytes, &ReadOptions::default())
        }) {
            assert_one_line_naming(&err, path);
        }
        if let Err(err) = no_panic("damaged db3 info", || bag_info_bytes(path, &bytes)) {
            assert_one_line_naming(&err, path);
        }
    }

    /// CSV text with damaged bytes or a field replaced by a number a parser may choke on.
    #[test]
    fn damaged_csv_is_refused_in_one_line_or_read(
        damage in proptest::collection::vec(damage(), 0..3),
        line in 0usize..102,
        field in 0usize..4,
        token in prop::sample::select(vec![
            "NaN", "inf", "-inf", "1e309", "-0", "", "18446744073709551616",
            "-9223372036854775809", "9223372036854775807", "0x10", " 1", "1,2",
        ]),
    ) {
        let (path, good) = csv_seed();
        let text = String::from_utf8_lossy(good);
        let edited: Vec<String> = text
            .lines()
            .enumerate()
            .map(|(k, l)| {
                if k != line {
                    return l.to_string();
                }
                let mut fields: Vec<&str> = l.split(',').collect();
                if let Some(f) = fields.get_mut(field) {
                    *f = token;
                }
                fields.join(",")
            })
            .collect();
        let bytes = damaged((edited.join("\n") + "\n").as_bytes(), &damage);
        if let Err(err) = no_panic("damaged CSV", || {
            read_flight_log_bytes(path, &bytes, &ReadOptions::default())
        }) {
            assert_one_line_naming(&err, path);
        }
    }
}

/// ULogs of both streams the reader knows, 60 samples each, and the real small PX4 log where
/// `../shared/data` is.
fn ulog_seeds() -> &'static [(PathBuf, Vec<u8>)] {
    use eots_testkit::ulog::{SENSOR_COMBINED_FORMAT, sensor_combined, ulog_bytes};
    static SEEDS: OnceLock<Vec<(PathBuf, Vec<u8>)>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let t_us = |i: usize, rate_hz: f64| 1_000_000 + (i as f64 * 1e6 / rate_hz) as u64;
        let rate = |i: usize| [0.001 * i as f32, -(i as f32) / 7.0, 0.5];
        let mut seeds = vec![
            (
                PathBuf::from("sensor_combined.ulg"),
                ulog_bytes(SENSOR_COMBINED_FORMAT, 60, |i| {
                    sensor_combined(t_us(i, 200.0), rate(i))
                }),
            ),
            (
                PathBuf::from("vehicle_angular_velocity.ulg"),
                ulog_bytes(
                    "vehicle_angular_velocity:uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz;",
                    60,
                    |i| {
                        let mut d = t_us(i, 400.0).to_le_bytes().to_vec();
                        d.extend(sensor_combined(t_us(i, 400.0), rate(i)));
                        d
                    },
                ),
            ),
        ];
        if let Some(real) = eots_testkit::shared_file(
            "damaged_ulog_is_refused_in_one_line_or_read",
            "px4-ulog/sample_log_small.ulg",
        ) {
            let bytes = std::fs::read(&real).unwrap();
            seeds.push((real, bytes));
        }
        seeds
    })
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::default() })]

    /// ULog has no checksums: no damage may panic, and every refusal is one line naming the
    /// file, whichever stream is asked for.
    #[test]
    fn damaged_ulog_is_refused_in_one_line_or_read(
        seed in 0usize..3,
        vehicle_angular_velocity in any::<bool>(),
        damage in proptest::collection::vec(damage(), 1..4),
    ) {
        let seeds = ulog_seeds();
        let (path, good) = &seeds[seed % seeds.len()];
        let bytes = damaged(good, &damage);
        let opts = ReadOptions {
            ulog_topic: if vehicle_angular_velocity {
                eots_io::UlogTopic::VehicleAngularVelocity
            } else {
                eots_io::UlogTopic::SensorCombined
            },
            ..ReadOptions::default()
        };
        if let Err(err) = no_panic("damaged ULog", || read_flight_log_bytes(path, &bytes, &opts)) {
            assert_one_line_naming(&err, path);
        }
    }
}
