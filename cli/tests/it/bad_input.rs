//! Every kind of bad input ends in one clear line naming the file and the problem, exit code 2,
//! never a panic.

use crate::common;

use std::path::{Path, PathBuf};

use common::inputs::{
    SENSOR_COMBINED_FORMAT, gyro, gyro_f32, imu_cdr, metadata_yaml, sensor_combined, stamp_ns,
    ulog_bytes, write_array_mcap, write_db3, write_imu_db3, write_imu_mcap, write_raw_imu_mcap,
    write_split_bag, write_ulog, write_wrong_type_mcap,
};
use common::{assert_one_error_line, assert_refused, name, write_csv};
use eots_io::ChunkCompression;
use eots_nodes::ros_args;
use eots_testkit::{scratch_dir, shared_file};

fn standardize(path: &std::path::Path, extra: &[&str]) -> Vec<String> {
    let mut v = vec!["standardize".to_string(), path.display().to_string()];
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

#[test]
fn missing_and_empty_files() {
    let dir = scratch_dir("bad_missing");
    assert_refused(&standardize(&dir.join("nope.mcap"), &[]), &["nope.mcap"]);
    for ext in ["mcap", "db3", "csv", "ulg"] {
        let p = dir.join(format!("empty.{ext}"));
        std::fs::write(&p, b"").unwrap();
        assert_refused(&standardize(&p, &[]), &[&name(&p)]);
    }
    let unknown = dir.join("flight.bin");
    std::fs::write(&unknown, b"hello world, not a log").unwrap();
    assert_refused(&standardize(&unknown, &[]), &["flight.bin"]);
}

#[test]
fn truncated_and_corrupt_bags() {
    let Some(bag) = shared_file(
        "bad_truncated",
        "euroc-v1-01-easy-rosbag2-mcap/euroc-v1-01-easy-rosbag2-mcap.mcap",
    ) else {
        return;
    };
    let bytes = std::fs::read(&bag).unwrap();
    let dir = scratch_dir("bad_truncated");
    for cut in [10usize, 1000, bytes.len() / 2, bytes.len() - 100] {
        let p = dir.join(format!("cut{cut}.mcap"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        assert_refused(&standardize(&p, &[]), &[&name(&p)]);
    }
    // Our own bags carry chunk CRCs (zstd chunks): a flipped byte is caught. (rosbags-written
    // files may carry CRC 0, "not computed", where a flip in a float cannot be detected.)
    let ours = dir.join("ours.mcap");
    common::json(&[
        "synth".as_ref(),
        "--duration".as_ref(),
        "20".as_ref(),
        "--out".as_ref(),
        ours.as_os_str(),
        "--json".as_ref(),
    ]);
    let mut flipped = std::fs::read(&ours).unwrap();
    let mid = flipped.len() / 2;
    for b in &mut flipped[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let p = dir.join("flipped.mcap");
    std::fs::write(&p, &flipped).unwrap();
    assert_refused(&standardize(&p, &[]), &["flipped.mcap"]);

    let Some(db3) = shared_file(
        "bad_truncated",
        "euroc-v1-01-easy-rosbag2-sqlite3/euroc-v1-01-easy-rosbag2-sqlite3.db3",
    ) else {
        return;
    };
    let bytes = std::fs::read(&db3).unwrap();
    let p = dir.join("cut.db3");
    std::fs::write(&p, &bytes[..bytes.len() / 3]).unwrap();
    assert_refused(&standardize(&p, &[]), &["cut.db3"]);

    let Some(ulg) = shared_file("bad_truncated", "px4-ulog/sample.ulg") else {
        return;
    };
    let bytes = std::fs::read(&ulg).unwrap();
    let p = dir.join("cut.ulg");
    std::fs::write(&p, &bytes[..2000]).unwrap();
    assert_refused(&standardize(&p, &[]), &["cut.ulg"]);
}

#[test]
fn wrong_type_unknown_topic_and_wrong_encoding() {
    let Some(dir) = shared_file("bad_topics", "rosbag2-db3-imu") else {
        return;
    };
    assert_refused(
        &standardize(&dir, &["--topic", "/battery"]),
        &["/battery", "BatteryState"],
    );
    assert_refused(
        &standardize(&dir, &["--topic", "/nope"]),
        &["/nope", "/imu"],
    );
    // 25 Hz cannot resolve the 100 Hz top band.
    assert_refused(&standardize(&dir, &[]), &["rosbag2-db3-imu", "too low"]);
    let Some(data) = eots_testkit::shared_data("bad_topics") else {
        return;
    };
    let wrong =
        data.join("rosbag2-mcap/rosbag2_tests_resources_mcap_wrong_rmw_test_wrong_rmw_test_0.mcap");
    assert_refused(
        &["info".to_string(), wrong.display().to_string()],
        &["wrong_rmw_test_0.mcap", "wrong_format"],
    );
    let talker = data.join("rosbag2-mcap/rosbag2_py_test_resources_mcap_talker_talker.mcap");
    assert_refused(&standardize(&talker, &[]), &["talker.mcap", "Imu"]);
}

#[test]
fn bad_samples_and_timing_in_csv() {
    let dir = scratch_dir("bad_csv");
    type Edit = Box<dyn FnMut(usize, &mut i64, &mut [f64; 3])>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "nan.csv",
            Box::new(|i, _, g| {
                if i == 5000 {
                    g[1] = f64::NAN
                }
            }),
            "NaN",
        ),
        (
            "inf.csv",
            Box::new(|i, _, g| {
                if i == 7 {
                    g[0] = f64::INFINITY
                }
            }),
            "inf",
        ),
        (
            "backwards.csv",
            Box::new(|i, t, _| {
                if i == 3000 {
                    *t -= 20_000_000
                }
            }),
            "backwards",
        ),
        (
            "jump.csv",
            Box::new(|i, t, _| {
                if i >= 9000 {
                    *t += 2_000_000_000
                }
            }),
            "time jump",
        ),
    ];
    for (file, edit, needle) in cases {
        let p = dir.join(file);
        write_csv(&p, 200.0, 120.0, edit);
        assert_refused(&standardize(&p, &[]), &[file, needle]);
    }
    let slow = dir.join("slow.csv");
    write_csv(&slow, 150.0, 120.0, |_, _, _| {});
    assert_refused(&standardize(&slow, &[]), &["slow.csv", "too low", "--fmax"]);
    let short = dir.join("short.csv");
    write_csv(&short, 400.0, 12.0, |_, _, _| {});
    assert_refused(&standardize(&short, &[]), &["short.csv", "resolution"]);
    let ok = dir.join("ok.csv");
    write_csv(&ok, 400.0, 60.0, |_, _, _| {});
    assert_refused(&standardize(&ok, &["--from", "70"]), &["ok.csv", "--from"]);
    assert_refused(
        &standardize(&ok, &["--from", "30", "--to", "10"]),
        &["--from"],
    );
    let garbage = dir.join("garbage.csv");
    std::fs::write(&garbage, "#t,x,y,z\n1,2,3,4\n2,abc,3,4\n").unwrap();
    assert_refused(&standardize(&garbage, &[]), &["garbage.csv", "line 3"]);
    let partial = dir.join("partial.csv");
    std::fs::write(&partial, "#t,x,y,z\n1,2,3,4\n2,0.5,3").unwrap();
    assert_refused(&standardize(&partial, &[]), &["partial.csv"]);
}

#[test]
fn jittery_timing_is_resampled_and_reported() {
    let dir = scratch_dir("jitter");
    let p = dir.join("jitter.csv");
    write_csv(&p, 250.0, 80.0, |i, t, _| {
        if i % 4 == 1 {
            *t += 1_200_000
        }
    });
    let out = common::json(&standardize(&p, &["--json"]));
    let resampled = out["sources"][0]["resampled"].as_str().unwrap();
    assert!(
        resampled.contains("resampled (band-limited) to 250.000 Hz"),
        "{resampled}"
    );
}

#[test]
fn bad_profiles_and_arguments() {
    let dir = scratch_dir("bad_profile");
    let good = eots_core::paper::paper_profile().to_yaml();
    let mut edited = eots_core::paper::paper_profile();
    edited.axes.pitch.bands[3].amplitude_peak_rad_s = 9.0;
    let bad_amplitude = edited.to_yaml();
    let cases = [
        (
            "garbage.yaml",
            "this: [is not a profile".to_string(),
            "not valid YAML",
        ),
        (
            "units.yaml",
            good.replace("frequency: Hz", "frequency: rpm"),
            "units",
        ),
        (
            "format.yaml",
            good.replace("eots-disturbance-profile/1", "other/2"),
            "format",
        ),
        ("amplitude.yaml", bad_amplitude, "Eq. 2"),
        (
            "missing.yaml",
            good.replace("created_by:", "creator:"),
            "created_by",
        ),
        ("empty.yaml", String::new(), "profile"),
    ];
    for (file, text, needle) in cases {
        let p = dir.join(file);
        std::fs::write(&p, &text).unwrap();
        let args = [
            "synth".to_string(),
            "--profile".into(),
            p.display().to_string(),
        ];
        assert_refused(&args, &[file, needle]);
    }
    assert_refused(
        &["standardize", "x.csv", "--combine", "median"],
        &["median"],
    );
    assert_refused(&["standardize", "x.csv", "--ratio", "abc"], &["abc"]);
    assert_refused(&["standardize"], &["INPUT"]);
    assert_refused(&["frobnicate"], &["frobnicate"]);
}

// ---------------------------------------------------------------------------------------------
// The matrix of README "Bad input": every input kind × every fault, on inputs this file builds
// (no third-party files needed), each refused with one line naming the file and the problem.
// ---------------------------------------------------------------------------------------------

fn s(path: &Path) -> String {
    path.display().to_string()
}

/// `bytes` with `count` bytes from `at` inverted.
fn flip(bytes: &[u8], at: usize, count: usize) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for b in &mut out[at..at + count] {
        *b ^= 0xff;
    }
    out
}

/// A 120 s, 200 Hz Imu MCAP: long enough and fast enough for the default bands.
fn good_mcap(path: &Path, compression: ChunkCompression) {
    write_imu_mcap(path, 200.0, 24_000, compression, |i| gyro(i, 200.0));
}

#[test]
fn good_generated_inputs_are_accepted() {
    // The inputs every test below breaks are themselves good: a refusal below is the fault's.
    let dir = scratch_dir("bad_matrix_good");
    let mcap = dir.join("good.mcap");
    good_mcap(&mcap, ChunkCompression::Zstd);
    let db3 = dir.join("good.db3");
    write_imu_db3(&db3, 200.0, 24_000, |i| gyro(i, 200.0));
    let split = dir.join("split");
    write_split_bag(&split, 3, 8_000, 200.0);
    let ulg = dir.join("good.ulg");
    write_ulog(&ulg, 200.0, 24_000, |i| gyro_f32(i, 200.0));
    let csv = dir.join("good.csv");
    write_csv(&csv, 200.0, 120.0, |_, _, _| {});
    for input in [&mcap, &db3, &split, &ulg, &csv] {
        let out = common::json(&standardize(input, &["--json"]));
        assert_eq!(out["samples"], 24_000, "{}: {out}", input.display());
    }
}

// --- MCAP -----------------------------------------------------------------------------------

#[test]
fn mcap_cut_anywhere_is_refused() {
    let dir = scratch_dir("bad_mcap_cut");
    for compression in [ChunkCompression::Zstd, ChunkCompression::None] {
        let good = dir.join("good.mcap");
        good_mcap(&good, compression);
        let bytes = std::fs::read(&good).unwrap();
        for cut in [
            7,
            8,
            30,
            4_000,
            bytes.len() / 2,
            bytes.len() - 30,
            bytes.len() - 1,
        ] {
            let p = dir.join(format!("cut_{compression:?}_{cut}.mcap"));
            std::fs::write(&p, &bytes[..cut]).unwrap();
            assert_refused(&standardize(&p, &[]), &[&name(&p)]);
            assert_refused(&["info".to_string(), s(&p)], &[&name(&p)]);
        }
    }
}

#[test]
fn mcap_chunk_crc_mismatch_is_refused() {
    let dir = scratch_dir("bad_mcap_crc");
    // Uncompressed chunks: a flipped byte inside a float is still a well-formed message, so
    // only the chunk CRC can tell.
    let good = dir.join("good.mcap");
    good_mcap(&good, ChunkCompression::None);
    let bytes = std::fs::read(&good).unwrap();
    let value = gyro(12_345, 200.0)[1].to_le_bytes();
    let at = bytes
        .windows(8)
        .position(|w| w == value)
        .expect("sample 12345 is stored as is");
    let p = dir.join("crc.mcap");
    std::fs::write(&p, flip(&bytes, at + 3, 1)).unwrap();
    assert_refused(&standardize(&p, &[]), &["crc.mcap", "CRC"]);
    // `info` counts from the intact summary (and says so); `--verify` reads the chunks.
    let listed = common::json(&["info".to_string(), s(&p), "--json".into()]);
    assert_eq!(listed["verified"], false, "{listed}");
    assert_refused(
        &["info".to_string(), s(&p), "--verify".into()],
        &["crc.mcap", "CRC"],
    );
    // zstd chunks: damage inside the compressed data.
    let good = dir.join("good_zstd.mcap");
    good_mcap(&good, ChunkCompression::Zstd);
    let bytes = std::fs::read(&good).unwrap();
    let p = dir.join("zstd.mcap");
    std::fs::write(&p, flip(&bytes, bytes.len() / 2, 64)).unwrap();
    assert_refused(&standardize(&p, &[]), &["zstd.mcap"]);
}

#[test]
fn mcap_topic_of_another_type_is_refused() {
    let dir = scratch_dir("bad_mcap_type");
    let p = dir.join("array.mcap");
    write_wrong_type_mcap(&p, 100, 2);
    assert_refused(
        &standardize(&p, &[]),
        &[
            "array.mcap",
            "no sensor_msgs/msg/Imu topic",
            "Float64MultiArray",
        ],
    );
    assert_refused(
        &standardize(&p, &["--topic", "/imu"]),
        &["array.mcap", "/imu", "Float64MultiArray"],
    );
}

#[test]
fn mcap_imu_too_slow_for_the_bands_is_refused() {
    // A 20 Hz IMU cannot show the 0-100 Hz disturbance: refused, with the fix.
    let dir = scratch_dir("bad_mcap_rate");
    let p = dir.join("slow.mcap");
    write_imu_mcap(&p, 20.0, 2_400, ChunkCompression::Zstd, |i| gyro(i, 20.0));
    assert_refused(
        &standardize(&p, &[]),
        &["slow.mcap", "20.000 Hz is too low", "--fmax"],
    );
}

#[test]
fn mcap_imu_payload_cut_short_names_the_message() {
    let dir = scratch_dir("bad_mcap_payload");
    let p = dir.join("short_payload.mcap");
    // The header and orientation only: angular_velocity and what follows are missing.
    write_raw_imu_mcap(&p, 50, |i| imu_cdr(i, 200.0, gyro(i, 200.0))[..60].to_vec());
    assert_refused(
        &standardize(&p, &[]),
        &[
            "short_payload.mcap",
            "message 0 on '/imu'",
            "not a valid sensor_msgs/msg/Imu",
        ],
    );
}

#[test]
fn mcap_non_finite_rates_are_refused() {
    let dir = scratch_dir("bad_mcap_inf");
    for (file, bad, needle) in [
        ("inf.mcap", f64::INFINITY, "inf"),
        ("nan.mcap", f64::NAN, "NaN"),
    ] {
        let p = dir.join(file);
        write_imu_mcap(&p, 200.0, 24_000, ChunkCompression::Zstd, |i| {
            let mut g = gyro(i, 200.0);
            if i == 777 {
                g[2] = bad;
            }
            g
        });
        assert_refused(&standardize(&p, &[]), &[file, needle]);
    }
}

/// Found by the bad-input work and fixed: a finite rate whose square overflows
/// (1e300 rad/s) passes the NaN/Inf check, and `standardize` exits 0 with `inf` band powers,
/// NaN RMS, and writes a profile that `eots synth --profile` then refuses.
#[test]
fn finite_rates_whose_power_overflows_are_refused() {
    let dir = scratch_dir("bad_overflow");
    let csv = dir.join("huge.csv");
    write_csv(&csv, 200.0, 120.0, |i, _, g| {
        if i == 100 {
            g[0] = 1e300
        }
    });
    let mcap = dir.join("huge.mcap");
    write_imu_mcap(&mcap, 200.0, 24_000, ChunkCompression::Zstd, |i| {
        let g = gyro(i, 200.0);
        if i == 100 { [1e300, g[1], g[2]] } else { g }
    });
    let db3 = dir.join("huge.db3");
    write_imu_db3(&db3, 200.0, 24_000, |i| {
        let g = gyro(i, 200.0);
        if i == 100 { [1e300, g[1], g[2]] } else { g }
    });
    for p in [&csv, &mcap, &db3] {
        assert_refused(&standardize(p, &[]), &[&name(p)]);
    }
}

// --- rosbag2 sqlite3 (.db3) -----------------------------------------------------------------

#[test]
fn db3_cut_short_is_refused() {
    let dir = scratch_dir("bad_db3_cut");
    let good = dir.join("good.db3");
    write_imu_db3(&good, 200.0, 24_000, |i| gyro(i, 200.0));
    let bytes = std::fs::read(&good).unwrap();
    for cut in [10, 100, 4_096, bytes.len() / 3, bytes.len() - 4_096] {
        let p = dir.join(format!("cut_{cut}.db3"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        assert_refused(&standardize(&p, &[]), &[&name(&p)]);
    }
}

#[test]
fn db3_corrupt_pages_are_refused() {
    // sqlite3 keeps no checksums (a flipped bit inside a stored float goes unseen, see
    // io/tests/it/bad_inputs.rs); what it can see is a damaged page structure.
    let dir = scratch_dir("bad_db3_corrupt");
    let good = dir.join("good.db3");
    write_imu_db3(&good, 200.0, 24_000, |i| gyro(i, 200.0));
    let bytes = std::fs::read(&good).unwrap();
    let page = u16::from_be_bytes([bytes[16], bytes[17]]) as usize;
    // Page 2 onwards: b-tree pages of the tables. Overwrite several with noise.
    let mut damaged = bytes.clone();
    for (k, b) in damaged[page..page * 6].iter_mut().enumerate() {
        *b = (k as u32).wrapping_mul(2_654_435_761).to_le_bytes()[2];
    }
    let p = dir.join("pages.db3");
    std::fs::write(&p, &damaged).unwrap();
    assert_refused(&standardize(&p, &[]), &["pages.db3", "sqlite3"]);
    assert_refused(&["info".to_string(), s(&p)], &["pages.db3"]);
}

#[test]
fn db3_topic_of_another_type_is_refused() {
    let dir = scratch_dir("bad_db3_type");
    let p = dir.join("battery.db3");
    write_db3(&p, "sensor_msgs/msg/BatteryState", 200.0, 50, |_| {
        vec![0, 1, 0, 0]
    });
    assert_refused(
        &standardize(&p, &[]),
        &[
            "battery.db3",
            "no sensor_msgs/msg/Imu topic",
            "BatteryState",
        ],
    );
    assert_refused(
        &standardize(&p, &["--topic", "/imu"]),
        &["battery.db3", "/imu", "BatteryState"],
    );
}

#[test]
fn db3_imu_too_slow_for_the_bands_is_refused() {
    let dir = scratch_dir("bad_db3_rate");
    let p = dir.join("slow.db3");
    write_imu_db3(&p, 20.0, 2_400, |i| gyro(i, 20.0));
    assert_refused(&standardize(&p, &[]), &["slow.db3", "too low"]);
}

#[test]
fn db3_non_finite_rates_are_refused() {
    let dir = scratch_dir("bad_db3_inf");
    let p = dir.join("inf.db3");
    write_imu_db3(&p, 200.0, 24_000, |i| {
        let mut g = gyro(i, 200.0);
        if i == 4321 {
            g[0] = f64::NEG_INFINITY;
        }
        g
    });
    assert_refused(&standardize(&p, &[]), &["inf.db3", "inf"]);
}

#[test]
fn db3_missing_tables_or_fields_are_refused() {
    let dir = scratch_dir("bad_db3_missing");
    let no_topics = dir.join("no_topics.db3");
    let conn = rusqlite::Connection::open(&no_topics).unwrap();
    conn.execute_batch(
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                               timestamp INTEGER NOT NULL, data BLOB NOT NULL);
         INSERT INTO messages VALUES (1, 1, 5, x'00010000');",
    )
    .unwrap();
    drop(conn);
    assert_refused(&standardize(&no_topics, &[]), &["no_topics.db3", "topics"]);
    // Imu messages holding only a CDR header: the fields are missing.
    let short = dir.join("short_payload.db3");
    write_db3(&short, "sensor_msgs/msg/Imu", 200.0, 50, |i| {
        imu_cdr(i, 200.0, gyro(i, 200.0))[..40].to_vec()
    });
    assert_refused(
        &standardize(&short, &[]),
        &["short_payload.db3", "not a valid sensor_msgs/msg/Imu"],
    );
}

// --- split bag directories (metadata.yaml + several files) ----------------------------------

#[test]
fn split_bag_with_empty_metadata_or_an_empty_part_is_refused() {
    let dir = scratch_dir("bad_split_empty");
    let names = write_split_bag(&dir, 3, 8_000, 200.0);
    let meta = dir.join("metadata.yaml");
    let good_meta = std::fs::read_to_string(&meta).unwrap();
    std::fs::write(&meta, "").unwrap();
    assert_refused(&standardize(&dir, &[]), &["metadata.yaml"]);
    std::fs::write(&meta, good_meta).unwrap();
    std::fs::write(dir.join(&names[1]), b"").unwrap();
    assert_refused(&standardize(&dir, &[]), &[&names[1], "empty"]);
}

#[test]
fn split_bag_with_a_cut_part_names_that_part() {
    let dir = scratch_dir("bad_split_cut");
    let names = write_split_bag(&dir, 3, 8_000, 200.0);
    let part = dir.join(&names[1]);
    let bytes = std::fs::read(&part).unwrap();
    std::fs::write(&part, &bytes[..bytes.len() / 2]).unwrap();
    assert_refused(
        &standardize(&dir, &[]),
        &[&names[1], "truncated or corrupt MCAP"],
    );
    assert_refused(&["info".to_string(), s(&dir)], &[&names[1]]);
}

#[test]
fn split_bag_with_a_corrupt_part_names_that_part() {
    let dir = scratch_dir("bad_split_corrupt");
    let names = write_split_bag(&dir, 3, 8_000, 200.0);
    let part = dir.join(&names[2]);
    let bytes = std::fs::read(&part).unwrap();
    std::fs::write(&part, flip(&bytes, bytes.len() / 2, 32)).unwrap();
    assert_refused(&standardize(&dir, &[]), &[&names[2]]);
    assert_refused(
        &["info".to_string(), s(&dir), "--verify".into()],
        &[&names[2]],
    );
}

#[test]
fn split_bag_part_of_another_kind_or_type_is_refused() {
    let dir = scratch_dir("bad_split_type");
    let names = write_split_bag(&dir, 3, 8_000, 200.0);
    // A CSV (or any text) where metadata.yaml says there is an MCAP part.
    let part = dir.join(&names[1]);
    write_csv(&part, 200.0, 1.0, |_, _, _| {});
    assert_refused(&standardize(&dir, &[]), &[&names[1], "MCAP"]);
    // A part whose /imu is of another type: refused by its type, before any decoding.
    write_wrong_type_mcap(&part, 100, 2);
    assert_refused(
        &standardize(&dir, &[]),
        &[&names[1], "not sensor_msgs/msg/Imu"],
    );
}

/// Found by the bad-input work and fixed: the Imu topic is chosen by name, and every
/// message on that name is then decoded as an Imu whatever its channel's type: a later part of a
/// split bag whose `/imu` is `std_msgs/msg/Float64MultiArray` of 42 values (whose bytes happen
/// to decode as an Imu) is read as angular rate, exit 0.
#[test]
fn split_bag_part_with_imu_of_another_type_is_refused_by_its_type() {
    let dir = scratch_dir("bad_split_type_long");
    let names = write_split_bag(&dir, 3, 8_000, 200.0);
    // Seen as an Imu, 42 doubles are exactly one message: a zero stamp, a 42-byte frame_id of
    // NULs, and data[18..21] as angular_velocity.
    write_array_mcap(&dir.join(&names[1]), 8_000..16_000, 200.0, |i| {
        let mut d = vec![0.0; 42];
        d[18..21].copy_from_slice(&gyro(i, 200.0));
        d
    });
    assert_refused(
        &standardize(&dir, &["--stamp", "log"]),
        &[&names[1], "Float64MultiArray"],
    );
}

#[test]
fn split_bag_parts_out_of_order_or_too_slow_are_refused() {
    let dir = scratch_dir("bad_split_order");
    let names = write_split_bag(&dir, 3, 8_000, 200.0);
    let meta = dir.join("metadata.yaml");
    std::fs::write(
        &meta,
        metadata_yaml("mcap", &[&names[1], &names[0], &names[2]]),
    )
    .unwrap();
    assert_refused(&standardize(&dir, &[]), &["split", "backwards"]);
    let slow = scratch_dir("bad_split_rate");
    write_split_bag(&slow, 2, 1_200, 20.0);
    assert_refused(&standardize(&slow, &[]), &["bad_split_rate", "too low"]);
}

#[test]
fn split_bag_metadata_missing_a_file_or_fields_is_refused() {
    let dir = scratch_dir("bad_split_missing");
    let names = write_split_bag(&dir, 3, 8_000, 200.0);
    let meta = dir.join("metadata.yaml");
    std::fs::remove_file(dir.join(&names[2])).unwrap();
    assert_refused(
        &standardize(&dir, &[]),
        &["metadata.yaml", &format!("lists '{}'", names[2])],
    );
    let good = metadata_yaml("mcap", &[&names[0], &names[1]]);
    for (what, text) in [
        (
            "no file list",
            good.replace("relative_file_paths:", "relative_file_path:"),
        ),
        (
            "no bagfile information",
            good.replace("rosbag2_bagfile_information:", "bagfile_information:"),
        ),
        ("broken YAML", "rosbag2_bagfile_information: [".to_string()),
    ] {
        std::fs::write(&meta, text).unwrap();
        let line = assert_refused(&standardize(&dir, &[]), &["metadata.yaml"]);
        assert!(!line.contains("split_0"), "{what}: {line}");
    }
}

#[test]
fn split_bag_metadata_with_huge_values_is_refused() {
    let dir = scratch_dir("bad_split_huge");
    let names = write_split_bag(&dir, 2, 8_000, 200.0);
    let meta = dir.join("metadata.yaml");
    let good = metadata_yaml("mcap", &[&names[0], &names[1]]);
    std::fs::write(&meta, good.replace("version: 9", "version: 1e300")).unwrap();
    assert_refused(&standardize(&dir, &[]), &["metadata.yaml", "version"]);
    // A million listed files, none there: the first missing one is named, quickly.
    let many: Vec<String> = (0..1_000_000).map(|i| format!("gone_{i}.mcap")).collect();
    let listed: Vec<&str> = many.iter().map(String::as_str).collect();
    std::fs::write(&meta, metadata_yaml("mcap", &listed)).unwrap();
    assert_refused(&standardize(&dir, &[]), &["metadata.yaml", "gone_0.mcap"]);
}

// --- EuRoC / generic CSV --------------------------------------------------------------------

#[test]
fn csv_bytes_that_are_not_text_are_refused() {
    // CSV has no checksum (no CRC cell); damaged bytes are what it can have.
    let dir = scratch_dir("bad_csv_bytes");
    let p = dir.join("latin1.csv");
    std::fs::write(&p, b"#t,x,y,z\n1,0.5,0.5,0.5\n2,0.5,0.5,\xe9\n").unwrap();
    assert_refused(&standardize(&p, &[]), &["latin1.csv", "line 3", "UTF-8"]);
    let p = dir.join("binary.csv");
    let noise: Vec<u8> = (0..4000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 11) as u8)
        .collect();
    std::fs::write(&p, noise).unwrap();
    assert_refused(&standardize(&p, &[]), &["binary.csv", "line"]);
}

/// Spreadsheet tools save CSV with a UTF-8 byte order mark. It used to reach the parser as part
/// of the first field: a EuRoC file without a `#` header was refused quoting an invisible
/// character, one with a header read its header as data, and `identify` refused its header.
#[test]
fn csv_with_a_utf8_bom_reads_as_without() {
    let dir = scratch_dir("bad_csv_bom");
    let plain = dir.join("plain.csv");
    write_csv(&plain, 200.0, 120.0, |_, _, _| {});
    let text = std::fs::read(&plain).unwrap();
    let want = common::json(&standardize(&plain, &["--json"]));
    // With the header line, and with the first data row right after the mark.
    let first_row = text.iter().position(|&b| b == b'\n').unwrap() + 1;
    for (label, body) in [("header", &text[..]), ("no_header", &text[first_row..])] {
        let p = dir.join(format!("bom_{label}.csv"));
        let mut bytes = b"\xEF\xBB\xBF".to_vec();
        bytes.extend_from_slice(body);
        std::fs::write(&p, &bytes).unwrap();
        let got = common::json(&standardize(&p, &["--json"]));
        assert_eq!(got["samples"], want["samples"], "{label}");
        assert_eq!(got["axes"], want["axes"], "{label}");
    }
    // A mark elsewhere is still refused, and the error shows it escaped, not invisible.
    let p = dir.join("bom_inside.csv");
    let mut bytes = text[..first_row].to_vec();
    bytes.extend_from_slice(b"\xEF\xBB\xBF");
    bytes.extend_from_slice(&text[first_row..]);
    std::fs::write(&p, &bytes).unwrap();
    let err = assert_refused(
        &standardize(&p, &[]),
        &["bom_inside.csv", "line 2", "\\u{feff}"],
    );
    assert!(!err.contains('\u{feff}'), "{err}");
    // `eots identify` reads its experiment CSV the same way.
    let exp = dir.join("experiment.csv");
    common::json(&[
        "identify".as_ref(),
        "--generate".as_ref(),
        exp.as_os_str(),
        "--json".as_ref(),
    ]);
    let want = common::json(&["identify".as_ref(), exp.as_os_str(), "--json".as_ref()]);
    let bom = dir.join("experiment_bom.csv");
    let mut bytes = b"\xEF\xBB\xBF".to_vec();
    bytes.extend(std::fs::read(&exp).unwrap());
    std::fs::write(&bom, &bytes).unwrap();
    let mut got = common::json(&["identify".as_ref(), bom.as_os_str(), "--json".as_ref()]);
    got["experiment"] = want["experiment"].clone();
    assert_eq!(got, want);
}

#[test]
fn csv_of_another_layout_is_refused() {
    // `eots simulate --out run.csv` writes seconds as floats: not a EuRoC IMU file.
    let dir = scratch_dir("bad_csv_layout");
    let run = dir.join("run.csv");
    let out = common::eots(&[
        "simulate".to_string(),
        "--duration".into(),
        "6".into(),
        "--out".into(),
        s(&run),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_refused(&standardize(&run, &[]), &["run.csv", "line", "timestamp"]);
}

#[test]
fn csv_wrong_time_units_or_rate_are_refused() {
    let dir = scratch_dir("bad_csv_units");
    // Microseconds where nanoseconds are expected: 1000x the rate, 1/1000 the length.
    let us = dir.join("microseconds.csv");
    write_csv(&us, 200.0, 120.0, |_, t, _| *t /= 1000);
    assert_refused(&standardize(&us, &[]), &["microseconds.csv", "resolution"]);
    let slow = dir.join("rate20.csv");
    write_csv(&slow, 20.0, 200.0, |_, _, _| {});
    assert_refused(
        &standardize(&slow, &[]),
        &["rate20.csv", "20.000 Hz is too low", "--fmax"],
    );
}

#[test]
fn csv_row_missing_a_column_is_refused() {
    let dir = scratch_dir("bad_csv_missing");
    let p = dir.join("three_columns.csv");
    std::fs::write(&p, "#t,x,y\n1000,0.1,0.2\n2000,0.1,0.2\n").unwrap();
    assert_refused(
        &standardize(&p, &[]),
        &["three_columns.csv", "line 2", "missing w_z"],
    );
}

#[test]
fn csv_out_of_range_numbers_are_refused() {
    let dir = scratch_dir("bad_csv_huge");
    let p = dir.join("e400.csv");
    // 1e400 does not fit an f64: it reads as inf and is refused as such.
    write_csv(&p, 200.0, 120.0, |_, _, _| {});
    let text = std::fs::read_to_string(&p).unwrap();
    let row = text.lines().nth(500).unwrap();
    let t = row.split(',').next().unwrap();
    std::fs::write(&p, text.replace(row, &format!("{t},1e400,0,0"))).unwrap();
    assert_refused(&standardize(&p, &[]), &["e400.csv", "inf"]);
    let p = dir.join("big_stamp.csv");
    std::fs::write(&p, "#t,x,y,z\n9223372036854775808,0.1,0.2,0.3\n").unwrap();
    assert_refused(
        &standardize(&p, &[]),
        &["big_stamp.csv", "line 2", "timestamp"],
    );
    let p = dir.join("far_stamp.csv");
    write_csv(&p, 200.0, 120.0, |i, t, _| {
        if i > 50 {
            *t += 9_000_000_000_000_000_000
        }
    });
    assert_refused(&standardize(&p, &[]), &["far_stamp.csv", "time jump"]);
}

// --- PX4 ULog -------------------------------------------------------------------------------

#[test]
fn ulog_cut_short_is_refused() {
    let dir = scratch_dir("bad_ulog_cut");
    let good = dir.join("good.ulg");
    write_ulog(&good, 200.0, 24_000, |i| gyro_f32(i, 200.0));
    let bytes = std::fs::read(&good).unwrap();
    for cut in [10, 20, 60, 1_000, bytes.len() / 2 + 3, bytes.len() - 1] {
        let p = dir.join(format!("cut_{cut}.ulg"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        assert_refused(&standardize(&p, &[]), &[&name(&p)]);
    }
}

#[test]
fn ulog_corrupt_messages_are_refused() {
    // ULog keeps no checksums (no CRC cell); a damaged message header is what it can have.
    let dir = scratch_dir("bad_ulog_corrupt");
    let good = ulog_bytes(SENSOR_COMBINED_FORMAT, 24_000, |i| {
        sensor_combined((stamp_ns(i, 200.0) / 1000) as u64, gyro_f32(i, 200.0))
    });
    // The format message's size field claims more bytes than the file holds.
    let f_at = good
        .windows(16)
        .position(|w| w == b"sensor_combined:")
        .unwrap()
        - 3;
    let mut bad = good.clone();
    bad[f_at..f_at + 2].copy_from_slice(&u16::MAX.to_le_bytes());
    let p = dir.join("size.ulg");
    std::fs::write(&p, &bad).unwrap();
    assert_refused(&standardize(&p, &["--json"]), &["size.ulg", "corrupt ULog"]);
    // A data message's size field cut to 4: the rest of it reads as garbage messages.
    let d_at = f_at + 3 + SENSOR_COMBINED_FORMAT.len() + 3 + 3 + "sensor_combined".len() + 100 * 25;
    assert_eq!(good[d_at + 2], b'D');
    let mut bad = good.clone();
    bad[d_at..d_at + 2].copy_from_slice(&4u16.to_le_bytes());
    let p = dir.join("data_size.ulg");
    std::fs::write(&p, &bad).unwrap();
    assert_refused(&standardize(&p, &[]), &["data_size.ulg"]);
}

/// Found by the bad-input work and fixed: the ULog spec says a reader must not parse
/// a log with an unknown bit set in `incompat_flags`; such a log is read (exit 0).
#[test]
fn ulog_with_unknown_incompatible_flags_is_refused() {
    let dir = scratch_dir("bad_ulog_flags");
    let mut bytes = ulog_bytes(SENSOR_COMBINED_FORMAT, 24_000, |i| {
        sensor_combined((stamp_ns(i, 200.0) / 1000) as u64, gyro_f32(i, 200.0))
    });
    bytes[16 + 3 + 8] = 0x80; // incompat_flags[0], bit 7: not defined by the spec
    let p = dir.join("flags.ulg");
    std::fs::write(&p, &bytes).unwrap();
    assert_refused(&standardize(&p, &[]), &["flags.ulg"]);
}

#[test]
fn ulog_without_the_gyro_stream_or_of_another_type_is_refused() {
    let dir = scratch_dir("bad_ulog_type");
    let p = dir.join("status.ulg");
    let bytes = ulog_bytes(
        "vehicle_status:uint64_t timestamp;uint8_t arming_state;",
        50,
        |i| {
            let mut d = (i as u64 * 5_000).to_le_bytes().to_vec();
            d.push(1);
            d
        },
    );
    std::fs::write(&p, bytes).unwrap();
    assert_refused(
        &standardize(&p, &[]),
        &[
            "status.ulg",
            "no sensor_combined messages",
            "vehicle_status",
        ],
    );
    let p = dir.join("int_gyro.ulg");
    let bytes = ulog_bytes(
        "sensor_combined:uint64_t timestamp;int32_t[3] gyro_rad;",
        50,
        |i| sensor_combined(i as u64 * 5_000, [0.0; 3]),
    );
    std::fs::write(&p, bytes).unwrap();
    assert_refused(&standardize(&p, &[]), &["int_gyro.ulg", "sensor_combined"]);
}

/// `eots args` with its address space limited to 2 GiB (RLIMIT_AS), as on a companion
/// computer with a memory limit: an allocation beyond it aborts the process.
fn eots_memory_limited(args: &[String]) -> std::process::Output {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_eots"));
    child.args(args);
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        use std::os::unix::process::CommandExt;
        child.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: 2 << 30,
                rlim_max: 2 << 30,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    child.output().expect("run eots")
}

/// A format line may state any array length; the ULog parser reserved it: `float[4294967295]`
/// asked for 17 GB, an abort under a memory limit. No message holds more than 65535 bytes,
/// so such a format is refused, naming the field, before any allocation.
#[test]
fn ulog_arrays_larger_than_a_message_are_refused() {
    let dir = scratch_dir("bad_ulog_array");
    for (label, format) in [
        (
            "u32max",
            "sensor_combined:uint64_t timestamp;float[4294967295] gyro_rad;",
        ),
        (
            "just_over",
            "sensor_combined:uint64_t timestamp;float[16384] gyro_rad;",
        ),
        (
            "fields",
            "sensor_combined:uint64_t timestamp;float[3] gyro_rad;double[8000] a;double[8000] b;",
        ),
    ] {
        let p = dir.join(format!("{label}.ulg"));
        let bytes = ulog_bytes(format, 100, |i| {
            sensor_combined((stamp_ns(i, 200.0) / 1000) as u64, gyro_f32(i, 200.0))
        });
        std::fs::write(&p, bytes).unwrap();
        assert_one_error_line(
            &eots_memory_limited(&standardize(&p, &[])),
            "eots: error: ",
            &[
                &name(&p),
                "sensor_combined",
                "more than a ULog message holds",
            ],
        );
    }
    // The largest array a message can hold is read as usual (and then is the wrong layout).
    let p = dir.join("largest.ulg");
    let bytes = ulog_bytes(
        "sensor_combined:uint64_t timestamp;float[16381] gyro_rad;",
        10,
        |i| {
            let mut d = ((stamp_ns(i, 200.0) / 1000) as u64).to_le_bytes().to_vec();
            d.extend(vec![0u8; 16381 * 4]);
            d
        },
    );
    std::fs::write(&p, bytes).unwrap();
    assert_refused(&standardize(&p, &[]), &["largest.ulg", "16381 values"]);
}

#[test]
fn ulog_too_slow_for_the_bands_is_refused() {
    let dir = scratch_dir("bad_ulog_rate");
    let p = dir.join("slow.ulg");
    write_ulog(&p, 20.0, 2_400, |i| gyro_f32(i, 20.0));
    assert_refused(&standardize(&p, &[]), &["slow.ulg", "20.000 Hz is too low"]);
}

#[test]
fn ulog_missing_gyro_fields_are_refused() {
    let dir = scratch_dir("bad_ulog_missing");
    let p = dir.join("no_gyro.ulg");
    let bytes = ulog_bytes(
        "sensor_combined:uint64_t timestamp;float[3] accelerometer_m_s2;",
        50,
        |i| sensor_combined(i as u64 * 5_000, [0.0; 3]),
    );
    std::fs::write(&p, bytes).unwrap();
    assert_refused(&standardize(&p, &[]), &["no_gyro.ulg", "sensor_combined"]);
    let p = dir.join("two_axes.ulg");
    let bytes = ulog_bytes(
        "sensor_combined:uint64_t timestamp;float[2] gyro_rad;",
        50,
        |i| sensor_combined(i as u64 * 5_000, [0.0; 3])[..16].to_vec(),
    );
    std::fs::write(&p, bytes).unwrap();
    assert_refused(
        &standardize(&p, &[]),
        &["two_axes.ulg", "2 values, expected 3"],
    );
}

#[test]
fn ulog_huge_stamps_and_non_finite_rates_are_refused() {
    let dir = scratch_dir("bad_ulog_huge");
    let p = dir.join("stamp.ulg");
    let bytes = ulog_bytes(SENSOR_COMBINED_FORMAT, 100, |i| {
        let t = if i == 10 { u64::MAX } else { i as u64 * 5_000 };
        sensor_combined(t, gyro_f32(i, 200.0))
    });
    std::fs::write(&p, bytes).unwrap();
    assert_refused(&standardize(&p, &[]), &["stamp.ulg", "out of range"]);
    let p = dir.join("inf.ulg");
    write_ulog(&p, 200.0, 24_000, |i| {
        let mut g = gyro_f32(i, 200.0);
        if i == 999 {
            g[1] = f32::INFINITY;
        }
        g
    });
    assert_refused(&standardize(&p, &[]), &["inf.ulg", "inf"]);
}

// --- profile YAML (`eots synth --profile`) --------------------------------------------------

fn synth_profile(p: &Path) -> Vec<String> {
    vec![
        "synth".into(),
        "--profile".into(),
        s(p),
        "--duration".into(),
        "2".into(),
    ]
}

fn paper_profile_yaml() -> String {
    eots_core::paper::paper_profile().to_yaml()
}

#[test]
fn profile_cut_short_is_refused() {
    let dir = scratch_dir("bad_profile_cut");
    let good = paper_profile_yaml();
    for (k, cut) in [good.len() / 3, good.len() / 2, good.len() - 40]
        .into_iter()
        .enumerate()
    {
        let p = dir.join(format!("cut{k}.yaml"));
        std::fs::write(&p, &good[..cut]).unwrap();
        assert_refused(&synth_profile(&p), &[&name(&p)]);
    }
}

#[test]
fn profile_that_is_not_text_is_refused() {
    let dir = scratch_dir("bad_profile_bytes");
    let p = dir.join("binary.yaml");
    let mut bytes = paper_profile_yaml().into_bytes();
    bytes[200] = 0xff;
    bytes[201] = 0xfe;
    std::fs::write(&p, bytes).unwrap();
    assert_refused(&synth_profile(&p), &["binary.yaml", "UTF-8"]);
}

#[test]
fn profile_of_another_kind_or_type_is_refused() {
    let dir = scratch_dir("bad_profile_type");
    let root = eots_testkit::workspace_root();
    let config = root.join("launch_configs/paper.yaml");
    assert_refused(&synth_profile(&config), &["paper.yaml", "profile"]);
    let p = dir.join("string.yaml");
    std::fs::write(
        &p,
        paper_profile_yaml().replace("raw_rms_rad_s: 0.0841", "raw_rms_rad_s: high"),
    )
    .unwrap();
    assert_refused(&synth_profile(&p), &["string.yaml", "raw_rms_rad_s"]);
}

#[test]
fn profile_missing_an_axis_is_refused() {
    let dir = scratch_dir("bad_profile_missing");
    let good = paper_profile_yaml();
    let yaw = good.find("  yaw:").expect("yaw section");
    let p = dir.join("no_yaw.yaml");
    std::fs::write(&p, &good[..yaw]).unwrap();
    assert_refused(&synth_profile(&p), &["no_yaw.yaml", "yaw"]);
}

#[test]
fn profile_non_finite_values_are_refused() {
    let dir = scratch_dir("bad_profile_inf");
    let text = paper_profile_yaml();
    // The 6th row of the first axis (roll): bands[5].
    let row = text
        .lines()
        .filter(|l| l.contains("- {selected_hz:"))
        .nth(5)
        .expect("roll bands[5]")
        .to_string();
    let start = row.find("averaged_power:").unwrap() + "averaged_power:".len();
    let end = start + row[start..].find(',').unwrap();
    for (file, value, needle) in [
        ("inf.yaml", ".inf", "finite"),
        ("nan.yaml", ".nan", "finite"),
        // Beyond f64: not read as a number at all.
        ("e400.yaml", "1e400", "averaged_power"),
    ] {
        let bad = format!("{} {value}{}", &row[..start], &row[end..]);
        let p = dir.join(file);
        std::fs::write(&p, text.replacen(&row, &bad, 1)).unwrap();
        assert_refused(&synth_profile(&p), &[file, "bands[5]", needle]);
    }
}

/// Found by the bad-input work and fixed: a profile consistent with Eqs. 1-2 but with
/// averaged_power 1e300 (rad/s)²/Hz, i.e. ~1e151 rad/s RMS, is accepted and synthesized.
#[test]
fn profile_absurd_power_is_refused() {
    let dir = scratch_dir("bad_profile_huge");
    let mut profile = eots_core::paper::paper_profile();
    for band in &mut profile.axes.roll.bands {
        band.averaged_power = 1e300;
        band.amplitude_peak_rad_s = (2.0 * band.averaged_power * band.bandwidth_hz).sqrt();
    }
    let p = dir.join("absurd.yaml");
    std::fs::write(&p, profile.to_yaml()).unwrap();
    assert_refused(&synth_profile(&p), &["absurd.yaml", "averaged_power"]);
}

/// Found by the bad-input work and fixed: `eots standardize` refuses to make more than
/// 1000 bands, but a profile of 5000 bands per axis is read and synthesized (the sines cost
/// bands × samples: 20 000 bands took 7.5 s for 2 s at 400 Hz in a debug build).
#[test]
fn profile_with_more_bands_than_standardize_makes_is_refused() {
    let dir = scratch_dir("bad_profile_bands");
    let mut profile = eots_core::paper::paper_profile();
    let n = 5000;
    let bands: Vec<eots_core::profile::BandPower> = (0..n)
        .map(|k| {
            let (lo, hi) = (
                100.0 * k as f64 / n as f64,
                100.0 * (k + 1) as f64 / n as f64,
            );
            eots_core::profile::BandPower::new(lo, hi, 1e-6)
        })
        .collect();
    for axis in [
        &mut profile.axes.roll,
        &mut profile.axes.pitch,
        &mut profile.axes.yaw,
    ] {
        axis.bands = bands.clone();
    }
    let p = dir.join("bands.yaml");
    std::fs::write(&p, profile.to_yaml()).unwrap();
    assert_refused(&synth_profile(&p), &["bands.yaml", "bands"]);
}

// --- gimbal config YAML (`eots simulate --config`) ------------------------------------------

fn simulate_config(p: &Path) -> Vec<String> {
    vec![
        "simulate".into(),
        "--config".into(),
        s(p),
        "--duration".into(),
        "6".into(),
    ]
}

/// A folder holding a copy of the paper config (and the profile it names) to edit.
fn config_dir(name: &str) -> (PathBuf, String) {
    let dir = scratch_dir(name);
    let root = eots_testkit::workspace_root();
    std::fs::create_dir_all(dir.join("profiles")).unwrap();
    std::fs::copy(
        root.join("launch_configs/profiles/paper.yaml"),
        dir.join("profiles/paper.yaml"),
    )
    .unwrap();
    let text = std::fs::read_to_string(root.join("launch_configs/paper.yaml")).unwrap();
    (dir, text)
}

fn refused_config(dir: &Path, file: &str, text: &str, needles: &[&str]) {
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    let mut all = vec![file];
    all.extend(needles);
    assert_refused(&simulate_config(&p), &all);
}

#[test]
fn gimbal_config_empty_or_cut_short_is_refused() {
    let (dir, good) = config_dir("bad_config_cut");
    refused_config(&dir, "empty.yaml", "", &["config"]);
    refused_config(
        &dir,
        "cut.yaml",
        &good[..good.len() / 2],
        &["missing field"],
    );
    let p = dir.join("good.yaml");
    std::fs::write(&p, &good).unwrap();
    common::json(&[simulate_config(&p), vec!["--json".into()]].concat());
}

#[test]
fn gimbal_config_that_is_not_text_is_refused() {
    let (dir, good) = config_dir("bad_config_bytes");
    let p = dir.join("binary.yaml");
    let mut bytes = good.into_bytes();
    bytes[100] = 0xff;
    std::fs::write(&p, bytes).unwrap();
    assert_refused(&simulate_config(&p), &["binary.yaml", "UTF-8"]);
}

#[test]
fn gimbal_config_of_another_kind_or_type_is_refused() {
    let (dir, good) = config_dir("bad_config_type");
    refused_config(
        &dir,
        "profile.yaml",
        &paper_profile_yaml(),
        &["unknown field"],
    );
    refused_config(
        &dir,
        "string.yaml",
        &good.replace("inertia_kg_m2: 0.001670", "inertia_kg_m2: heavy"),
        &["pan.plant.inertia_kg_m2"],
    );
    refused_config(
        &dir,
        "shape.yaml",
        &good.replacen("shape: pi_lpf_lead", "shape: pid", 1),
        &["pan.controller.shape", "pid"],
    );
}

#[test]
fn gimbal_config_wrong_units_or_rates_are_refused() {
    let (dir, good) = config_dir("bad_config_units");
    // Table 4 prints kg·mm²: a field in other units is not silently read as kg·m².
    refused_config(
        &dir,
        "mm2.yaml",
        &good.replace("inertia_kg_m2: 0.001670", "inertia_kg_mm2: 1670"),
        &["inertia_kg_mm2"],
    );
    refused_config(
        &dir,
        "ratio.yaml",
        &good.replace("plant_rate_hz: 10000.0", "plant_rate_hz: 2500.5"),
        &["plant_rate_hz", "whole multiple"],
    );
    refused_config(
        &dir,
        "slow_loop.yaml",
        &good
            .replace("    rate_hz: 200.0", "    rate_hz: 10.0")
            .replace("loop_rate_hz: 1000.0", "loop_rate_hz: 20.0")
            .replace("plant_rate_hz: 10000.0", "plant_rate_hz: 200.0")
            // The pointing loop within such a loop (loop_rate_hz / 50), so that the rate loop's
            // own limit is what is refused.
            .replace("bandwidth_hz: 5.0", "bandwidth_hz: 0.2"),
        &["lead_pole_hz", "Nyquist"],
    );
}

#[test]
fn gimbal_config_missing_fields_are_refused() {
    let (dir, good) = config_dir("bad_config_missing");
    refused_config(
        &dir,
        "no_tilt.yaml",
        &good[..good.find("tilt:").unwrap()],
        &["missing field `tilt`"],
    );
    refused_config(
        &dir,
        "no_profile.yaml",
        &good.replace(
            "profile: profiles/paper.yaml",
            "profile: profiles/gone.yaml",
        ),
        &["disturbance.profile", "gone.yaml"],
    );
}

#[test]
fn gimbal_config_huge_values_are_refused() {
    let (dir, good) = config_dir("bad_config_huge");
    refused_config(
        &dir,
        "delay.yaml",
        &good.replace("delay_samples: 1", "delay_samples: 99999999999"),
        &["delay_samples"],
    );
    refused_config(
        &dir,
        "inf.yaml",
        &good.replace("inertia_kg_m2: 0.001670", "inertia_kg_m2: .inf"),
        &["pan.plant.inertia_kg_m2"],
    );
    // Without --duration, so that the config's own duration is used.
    let p = dir.join("duration.yaml");
    std::fs::write(&p, good.replace("duration_s: 60.0", "duration_s: 1e300")).unwrap();
    assert_refused(
        &["simulate".to_string(), "--config".into(), s(&p)],
        &["synthesis", "2^31"],
    );
}

/// Found by the bad-input work and fixed: a 1 GHz loop is refused only by the
/// synthesis ("synthesis: 6000000001 samples is more than the 2^31 allowed"), a line that names
/// neither the config file nor the field.
#[test]
fn gimbal_config_huge_rates_name_the_file_and_field() {
    let (dir, good) = config_dir("bad_config_rate_huge");
    refused_config(
        &dir,
        "ghz.yaml",
        &good
            .replace("loop_rate_hz: 1000.0", "loop_rate_hz: 1e9")
            .replace("plant_rate_hz: 10000.0", "plant_rate_hz: 1e9"),
        &["rate_hz"],
    );
}

// --- launch config YAML (`eots launch --check CFG`: validated, never started) ---------------

/// A folder of empty files named like the node executables: `--check` looks for them and
/// never runs them. Made once: the tests using it run in parallel.
fn fake_node_dir() -> PathBuf {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch_dir("bad_launch_fake_nodes");
        common::write_fake_nodes(&dir);
        dir
    })
    .clone()
}

/// A folder with the shipped paper_launch.yaml's gimbal config beside it; the launch text.
fn launch_dir(name: &str) -> (PathBuf, String) {
    let (dir, _) = config_dir(name);
    let root = eots_testkit::workspace_root();
    std::fs::copy(
        root.join("launch_configs/paper.yaml"),
        dir.join("paper.yaml"),
    )
    .unwrap();
    let text = std::fs::read_to_string(root.join("launch_configs/paper_launch.yaml")).unwrap();
    (dir, text)
}

fn launch_check(p: &Path, node_dir: &Path) -> Vec<String> {
    vec![
        "launch".into(),
        "--check".into(),
        s(p),
        "--node-dir".into(),
        s(node_dir),
    ]
}

fn refused_launch(dir: &Path, file: &str, text: &[u8], needles: &[&str]) {
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    let mut all = vec![file];
    all.extend(needles);
    assert_refused(&launch_check(&p, &fake_node_dir()), &all);
}

#[test]
fn launch_check_accepts_the_shipped_configs_and_starts_nothing() {
    let root = eots_testkit::workspace_root();
    let nodes = fake_node_dir();
    for cfg in ["paper_launch.yaml", "realtime_launch.yaml"] {
        let out = common::eots(&launch_check(
            &root.join("launch_configs").join(cfg),
            &nodes,
        ));
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            stdout.starts_with("OK ") && stdout.contains(cfg),
            "{stdout}"
        );
        assert_eq!(stdout.lines().count(), 1, "{stdout}");
    }
    let (dir, good) = launch_dir("bad_launch_ok");
    let p = dir.join("ok.yaml");
    assert!(good.contains("out_dir: ../bags"));
    std::fs::write(&p, good.replace("out_dir: ../bags", "out_dir: runs_here")).unwrap();
    let out = common::eots(&launch_check(&p, &nodes));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // `eots launch` would create runs_here/run-<stamp>/ before spawning; --check writes nothing.
    assert!(
        !dir.join("runs_here").exists(),
        "--check created the run folder"
    );
    // The node executables must be there (a fresh clone without a build is refused).
    let empty = scratch_dir("bad_launch_no_nodes");
    assert_refused(
        &launch_check(&p, &empty),
        &["ok.yaml", "node executable not found"],
    );
}

#[test]
fn launch_config_empty_or_cut_short_is_refused() {
    let (dir, good) = launch_dir("bad_launch_cut");
    refused_launch(&dir, "empty.yaml", b"", &[]);
    let cut = &good[..good.find("nodes:").unwrap()];
    refused_launch(&dir, "cut.yaml", cut.as_bytes(), &["missing field `nodes`"]);
}

#[test]
fn launch_config_that_is_not_text_is_refused() {
    let (dir, good) = launch_dir("bad_launch_bytes");
    let mut bytes = good.into_bytes();
    bytes[300] = 0xff;
    refused_launch(&dir, "binary.yaml", &bytes, &["UTF-8"]);
}

#[test]
fn launch_config_of_another_kind_or_type_is_refused() {
    let (dir, good) = launch_dir("bad_launch_type");
    let gimbal = std::fs::read(dir.join("paper.yaml")).unwrap();
    refused_launch(&dir, "gimbal.yaml", &gimbal, &["unknown field"]);
    refused_launch(
        &dir,
        "time.yaml",
        good.replace("time: lockstep", "time: 1000").as_bytes(),
        &["time"],
    );
    refused_launch(
        &dir,
        "nodes.yaml",
        (good[..good.find("nodes:").unwrap()].to_string() + "nodes: all\n").as_bytes(),
        &["nodes"],
    );
    // The gimbal config it names is checked as the nodes would read it.
    let bad_gimbal = String::from_utf8(gimbal)
        .unwrap()
        .replace("loop_rate_hz: 1000.0", "loop_rate_hz: fast");
    std::fs::write(dir.join("paper.yaml"), bad_gimbal).unwrap();
    refused_launch(
        &dir,
        "names_bad_gimbal.yaml",
        good.as_bytes(),
        &["gimbal_config", "loop_rate_hz"],
    );
}

#[test]
fn launch_config_wrong_units_are_refused() {
    let (dir, good) = launch_dir("bad_launch_units");
    for (file, text, needle) in [
        (
            "ms.yaml",
            good.replace("duration_s: 20.0", "duration_s: -20000"),
            "duration_s",
        ),
        (
            "hz.yaml",
            good.replace("time: lockstep", "time: 1kHz"),
            "time",
        ),
        (
            "domain.yaml",
            format!("{good}domain_id: 300\n"),
            "domain_id",
        ),
        (
            "grace.yaml",
            format!("{good}shutdown_timeout_s: -5\n"),
            "shutdown_timeout_s",
        ),
        (
            "range.yaml",
            good.replace("discovery_range: localhost", "discovery_range: lan"),
            "discovery_range",
        ),
    ] {
        refused_launch(&dir, file, text.as_bytes(), &[needle]);
    }
}

#[test]
fn launch_config_missing_fields_are_refused() {
    let (dir, good) = launch_dir("bad_launch_missing");
    refused_launch(
        &dir,
        "no_plant.yaml",
        good.replace("  - executable: gimbal_plant\n    restart: never\n", "")
            .as_bytes(),
        &["gimbal_plant is missing"],
    );
    refused_launch(
        &dir,
        "no_gimbal.yaml",
        good.replace("gimbal_config: paper.yaml", "").as_bytes(),
        &["gimbal_config"],
    );
    refused_launch(
        &dir,
        "gone_gimbal.yaml",
        good.replace("gimbal_config: paper.yaml", "gimbal_config: gone.yaml")
            .as_bytes(),
        &["gone.yaml"],
    );
}

#[test]
fn launch_config_huge_values_are_refused() {
    let (dir, good) = launch_dir("bad_launch_huge");
    for (file, text, needle) in [
        (
            "inf.yaml",
            good.replace("duration_s: 20.0", "duration_s: .inf"),
            "duration_s",
        ),
        (
            "e400.yaml",
            good.replace("duration_s: 20.0", "duration_s: 1e400"),
            "duration_s",
        ),
        (
            "domain.yaml",
            format!("{good}domain_id: 4294967296\n"),
            "domain_id",
        ),
        (
            "grace.yaml",
            format!("{good}shutdown_timeout_s: 1e300\n"),
            "shutdown_timeout_s",
        ),
        (
            "restarts.yaml",
            good.replacen(
                "restart: never",
                "restart: on-failure\n    max_restarts: 99999999999999",
                1,
            ),
            "max_restarts",
        ),
    ] {
        refused_launch(&dir, file, text.as_bytes(), &[needle]);
    }
    let p = dir.join("ok.yaml");
    std::fs::write(&p, &good).unwrap();
    assert_refused(
        &[
            launch_check(&p, &fake_node_dir()),
            vec!["--duration".into(), "inf".into()],
        ]
        .concat(),
        &["--duration"],
    );
}

/// Found by the bad-input work and fixed: `duration_s: 1e300` passes every check
/// `eots launch` makes before spawning; the gimbal_plant node refuses it (range [0, 1e7] s) only
/// after the suite has started.
#[test]
fn launch_check_refuses_a_duration_the_plant_refuses() {
    let (dir, good) = launch_dir("bad_launch_duration");
    refused_launch(
        &dir,
        "forever.yaml",
        good.replace("duration_s: 20.0", "duration_s: 1e300")
            .as_bytes(),
        &["duration_s"],
    );
}

// --- node parameter files and ROS arguments -------------------------------------------------

/// A parameters file as `eots launch` writes one for the plant.
const PLANT_PARAMS: &str = "/gimbal_plant:\n  ros__parameters:\n    config_file: ''\n    lockstep: true\n    duration_s: 20.0\n    watchdog_timeout_s: 0.05\n    lockstep_timeout_s: 10.0\n    use_sim_time: true\n";

/// Parameter-file faults, each with the text of the refusal: shared by the in-process test
/// and the node-binary test.
fn params_faults() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let cut = PLANT_PARAMS.find("ros__parameters").unwrap() + 10;
    let mut binary = PLANT_PARAMS.as_bytes().to_vec();
    binary[30] = 0xff;
    vec![
        (
            "empty.yaml",
            Vec::new(),
            "a parameters file is a map of node names",
        ),
        (
            "cut.yaml",
            PLANT_PARAMS.as_bytes()[..cut].to_vec(),
            "no ros__parameters",
        ),
        ("binary.yaml", binary, "UTF-8"),
        (
            "list.yaml",
            b"- /gimbal_plant\n- ros__parameters\n".to_vec(),
            "map of node names",
        ),
        (
            "mixed.yaml",
            PLANT_PARAMS
                .replace("duration_s: 20.0", "duration_s: [1, x]")
                .into_bytes(),
            "one type",
        ),
        (
            "null.yaml",
            PLANT_PARAMS
                .replace("duration_s: 20.0", "duration_s: ~")
                .into_bytes(),
            "no value",
        ),
    ]
}

#[test]
fn node_params_file_faults_are_refused_in_process() {
    let dir = scratch_dir("bad_params_inproc");
    for (file, text, needle) in params_faults() {
        let p = dir.join(file);
        std::fs::write(&p, text).unwrap();
        let err = ros_args::read_params_file(&p, "/gimbal_plant").expect_err(file);
        assert!(err.contains(file) && err.contains(needle), "{file}: {err}");
        assert!(!err.contains('\n'), "{file}: not one line: {err:?}");
        let args: Vec<String> = ["--ros-args", "--params-file", &s(&p)]
            .map(String::from)
            .into();
        let err = ros_args::parse(&args, "gimbal_plant").expect_err(file);
        assert!(err.contains(needle) && !err.contains('\n'), "{file}: {err}");
    }
    let good = dir.join("good.yaml");
    std::fs::write(&good, PLANT_PARAMS).unwrap();
    let params = ros_args::read_params_file(&good, "/gimbal_plant").unwrap();
    assert_eq!(params.len(), 6, "{params:?}");
}

#[test]
fn node_ros_arguments_faults_are_refused_in_process() {
    for (line, needle) in [
        ("", ""),
        ("--speed 3", "unexpected argument"),
        ("--ros-args -p", "needs a value"),
        ("--ros-args -p duration_s", "NAME:=VALUE"),
        ("--ros-args -r gyro", "NAME:=VALUE"),
        ("--ros-args -p duration_s:=[1,x]", "one type"),
        ("--ros-args -p duration_s:={a: [", "not a YAML value"),
        ("--ros-args --frobnicate", "unknown ROS argument"),
        ("--ros-args --params-file", "needs a value"),
    ] {
        let args: Vec<String> = line.split_whitespace().map(String::from).collect();
        match ros_args::parse(&args, "gimbal_plant") {
            Ok(_) if needle.is_empty() => {} // no arguments: the defaults
            Ok(a) => panic!("{line:?} accepted: {a:?}"),
            Err(e) => assert!(e.contains(needle) && !e.contains('\n'), "{line:?}: {e}"),
        }
    }
}

/// The node executables beside the `eots` binary (built by the workspace build).
fn node_bin(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_BIN_EXE_eots"))
        .parent()
        .unwrap()
        .join(name);
    assert!(
        p.is_file(),
        "{} not built: cargo build -p eots-nodes",
        p.display()
    );
    p
}

/// Runs a node that must refuse its command line before it opens DDS: one line
/// `<node>: error: …`, exit 2. A node that started anyway is killed after 20 s and fails the
/// test. Only inside tests/run's network namespace (checked by the caller).
fn assert_node_refused(node: &str, args: &[String], needles: &[&str]) {
    let mut child = std::process::Command::new(node_bin(node))
        .args(args)
        .env("ROS_DOMAIN_ID", "97")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let until = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while child.try_wait().unwrap().is_none() {
        if std::time::Instant::now() > until {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{node} {args:?} started instead of refusing its arguments");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    assert_one_error_line(&out, &format!("{node}: error: "), needles);
}

#[test]
fn node_params_file_faults_exit_2_before_dds() {
    if !eots_testkit::dds_allowed("node_params_file_faults_exit_2_before_dds") {
        return;
    }
    let dir = scratch_dir("bad_params_nodes");
    let mut faults = params_faults();
    faults.extend([
        (
            "type.yaml",
            PLANT_PARAMS
                .replace("duration_s: 20.0", "duration_s: long")
                .into_bytes(),
            "expected a double, got a string",
        ),
        (
            "units.yaml",
            // Milliseconds where seconds are expected.
            PLANT_PARAMS
                .replace("lockstep_timeout_s: 10.0", "lockstep_timeout_s: 10000")
                .into_bytes(),
            "parameter 'lockstep_timeout_s' must be in [0.1, 3600]",
        ),
        (
            "huge.yaml",
            PLANT_PARAMS
                .replace("duration_s: 20.0", "duration_s: 1e300")
                .into_bytes(),
            "parameter 'duration_s' must be in",
        ),
        (
            "nan.yaml",
            PLANT_PARAMS
                .replace("duration_s: 20.0", "duration_s: .nan")
                .into_bytes(),
            "parameter 'duration_s' must be in",
        ),
        (
            "typo.yaml",
            PLANT_PARAMS
                .replace("duration_s: 20.0", "duration_sec: 20.0")
                .into_bytes(),
            "is not a parameter of gimbal_plant",
        ),
    ]);
    for (file, text, needle) in faults {
        let p = dir.join(file);
        std::fs::write(&p, text).unwrap();
        let args = ["--ros-args", "--params-file", &s(&p)].map(String::from);
        assert_node_refused("gimbal_plant", &args, &[needle]);
    }
    // A bad gimbal config named by config_file: refused before DDS too.
    let bad = dir.join("bad_gimbal.yaml");
    std::fs::write(&bad, "format: eots-gimbal-config/1\n").unwrap();
    for node in ["gimbal_plant", "stabilization_controller", "los_analyzer"] {
        let args = ["--ros-args", "-p", &format!("config_file:={}", s(&bad))].map(String::from);
        assert_node_refused(node, &args, &["bad_gimbal.yaml"]);
    }
}

#[test]
fn node_ros_arguments_faults_exit_2_before_dds() {
    if !eots_testkit::dds_allowed("node_ros_arguments_faults_exit_2_before_dds") {
        return;
    }
    for (line, needle) in [
        ("--speed 3", "unexpected argument"),
        ("--ros-args -p", "needs a value"),
        (
            "--ros-args -p duration_s:=-1",
            "parameter 'duration_s' must be in [0, 1e7]",
        ),
        (
            "--ros-args -p duration_s:=.inf",
            "parameter 'duration_s' must be in",
        ),
        ("--ros-args -p duration_s:=abc", "expected a double"),
        ("--ros-args --frobnicate", "unknown ROS argument"),
    ] {
        let args: Vec<String> = line.split_whitespace().map(String::from).collect();
        assert_node_refused("gimbal_plant", &args, &[needle]);
    }
}

// --- the `eots` command line ----------------------------------------------------------------

#[test]
fn cli_empty_or_cut_short_arguments_are_refused() {
    assert_refused(&[] as &[&str], &[]);
    assert_refused(&["standardize", ""], &["INPUT"]);
    assert_refused(&["synth", "--duration"], &["--duration", "value"]);
    assert_refused(&["synth", "--profile", ""], &["profile"]);
}

/// Found by the bad-input work and fixed: `eots` alone exits 2 with one line, but the
/// line is the program's description ("eots: error: Line-of-sight stabilization toolkit …"), not
/// the problem: clap's "requires a subcommand" is dropped by main.rs's one-line rendering.
#[test]
fn cli_without_a_subcommand_says_so() {
    assert_refused(&[] as &[&str], &["subcommand"]);
}

#[test]
fn cli_arguments_that_are_not_text_are_refused() {
    use std::os::unix::ffi::OsStrExt;
    let bad = std::ffi::OsStr::from_bytes(b"--dur\xffation");
    assert_refused(
        &["synth".as_ref(), bad],
        &["unexpected argument", "--duration"],
    );
    let bad = std::ffi::OsStr::from_bytes(b"1\xff");
    assert_refused(
        &["synth".as_ref(), "--duration".as_ref(), bad],
        &["invalid UTF-8"],
    );
}

#[test]
fn cli_arguments_of_the_wrong_type_are_refused() {
    assert_refused(&["synth", "--duration", "long"], &["long", "--duration"]);
    assert_refused(&["synth", "--seed", "1.5"], &["1.5", "--seed"]);
    assert_refused(&["synth", "--method", "fast"], &["fast", "--method"]);
    assert_refused(
        &["simulate", "--controller", "pid"],
        &["--controller", "pid"],
    );
    assert_refused(&["standardize", "x.csv", "--window", "kaiser"], &["kaiser"]);
    assert_refused(&["synth", "--frobnicate"], &["--frobnicate"]);
}

#[test]
fn cli_arguments_in_wrong_units_are_refused() {
    let dir = scratch_dir("bad_cli_units");
    let ok = dir.join("ok.csv");
    write_csv(&ok, 400.0, 60.0, |_, _, _| {});
    assert_refused(&["synth", "--rate=-1000"], &["rate", "-1000"]);
    assert_refused(&["synth", "--rate", "0"], &["rate"]);
    assert_refused(&["synth", "--duration=-5"], &["duration", "-5"]);
    assert_refused(&["simulate", "--duration=-1"], &["duration_s", "-1"]);
    assert_refused(&["launch", "--check", "--duration=-1"], &["--duration"]);
    // Percent where a fraction is meant.
    assert_refused(&standardize(&ok, &["--ratio", "75"]), &["ratio", "75"]);
    assert_refused(&standardize(&ok, &["--overlap", "50"]), &["overlap", "50"]);
    // A top band above what 400 Hz can show.
    assert_refused(
        &standardize(&ok, &["--fmax", "250"]),
        &["ok.csv", "too low"],
    );
}

#[test]
fn cli_missing_arguments_are_refused() {
    assert_refused(&["identify"], &["EXPERIMENT"]);
    assert_refused(&["standardize", "--json"], &["INPUT"]);
    assert_refused(&["info"], &["BAG"]);
}

/// A bench plan that cannot work is refused before any node starts (no DDS is opened): holds
/// that would travel past the angle limit, a rest too short for the gyro's PSD.
#[test]
fn identify_live_refuses_an_impossible_plan_before_it_starts() {
    let dir = scratch_dir("bad_identify_plan");
    let out = dir.join("identified.yaml");
    let live = |extra: &[&str]| {
        let mut a = vec![
            "identify".to_string(),
            "--live".into(),
            "--out".into(),
            out.display().to_string(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    assert_refused(
        &live(&["--max-angle-rad", "0.5"]),
        &["travel 0.800 rad", "max_angle_rad 0.5"],
    );
    assert_refused(&live(&["--axis", "tilt", "--hold-s=-1"]), &["tilt", "> 0"]);
    assert_refused(&live(&["--rest-s", "0.1"]), &["rest_s 0.1", "at least 200"]);
    assert!(!dir.join("identified_experiment").exists());
}

#[test]
fn cli_huge_arguments_are_refused() {
    let dir = scratch_dir("bad_cli_huge");
    let ok = dir.join("ok.csv");
    write_csv(&ok, 400.0, 60.0, |_, _, _| {});
    assert_refused(&["synth", "--duration", "1e300"], &["synthesis", "2^31"]);
    assert_refused(
        &["synth", "--rate", "1e300", "--duration", "1"],
        &["synthesis", "2^31"],
    );
    assert_refused(&["synth", "--duration", "inf"], &["duration", "inf"]);
    assert_refused(&["synth", "--duration", "NaN"], &["duration", "NaN"]);
    assert_refused(&["simulate", "--duration", "1e9"], &["2^31"]);
    assert_refused(&["synth", "--seed", "18446744073709551616"], &["--seed"]);
    assert_refused(&["launch", "--check", "--duration", "NaN"], &["--duration"]);
    // 10^9-ish bands: refused before any PSD is computed.
    assert_refused(
        &standardize(&ok, &["--ratio", "0.999999999"]),
        &["bands", "1000 allowed"],
    );
    assert_refused(&standardize(&ok, &["--fmax", "1e300"]), &["bands"]);
    assert_refused(&standardize(&ok, &["--fmax", "NaN"]), &["fmax_hz", "NaN"]);
    assert_refused(&standardize(&ok, &["--segment-s", "0"]), &["segment_s"]);
}

/// Found by the bad-input work and fixed: `--max-gap-periods NaN` switches the
/// time-jump check off: a log with a 2 s hole is standardized (exit 0) as if continuous.
#[test]
fn cli_nan_gap_limit_is_refused() {
    let dir = scratch_dir("bad_cli_nan_gap");
    let p = dir.join("jump.csv");
    write_csv(&p, 200.0, 120.0, |i, t, _| {
        if i >= 9000 {
            *t += 2_000_000_000
        }
    });
    assert_refused(&standardize(&p, &[]), &["jump.csv", "time jump"]);
    assert_refused(
        &standardize(&p, &["--max-gap-periods", "NaN"]),
        &["max-gap-periods"],
    );
}
