//! Every kind of bad input ends in one clear line naming the file and the problem, exit code 2,
//! never a panic.

mod common;

use common::{assert_refused, name, write_csv};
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
        resampled.contains("resampled linearly to 250.000 Hz"),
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
