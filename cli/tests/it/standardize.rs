//! `eots standardize` on real flights and synthetic records: the paper's properties hold.

use crate::common;

use common::{eots, json};
use eots_testkit::{shared_file, workspace_root};

fn band_powers(axis: &serde_json::Value) -> Vec<f64> {
    axis["bands"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["averaged_power"].as_f64().unwrap())
        .collect()
}

#[test]
fn euroc_flight_standardized_rms_is_within_1_percent_of_raw() {
    let Some(csv) = shared_file("euroc_rms", "euroc-v1-01-easy/imu0.csv") else {
        return;
    };
    let out = json(&[
        "standardize".as_ref(),
        csv.as_os_str(),
        "--from".as_ref(),
        "5".as_ref(),
        "--to".as_ref(),
        "140".as_ref(),
        "--json".as_ref(),
    ]);
    assert_eq!(out["samples"], 27000);
    assert!((out["sample_rate_hz"].as_f64().unwrap() - 200.0).abs() < 0.01);
    // Raw RMS as the data README states it for 5-140 s: 0.277 / 0.119 / 0.174 rad/s.
    for (axis, readme) in [("roll", 0.277), ("pitch", 0.119), ("yaw", 0.174)] {
        let a = &out["axes"][axis];
        let raw = a["raw_rms_rad_s"].as_f64().unwrap();
        let std = a["standardized_rms_rad_s"].as_f64().unwrap();
        assert!((raw - readme).abs() < 0.0005, "{axis}: raw {raw}");
        assert!((std / raw - 1.0).abs() < 0.01, "{axis}: {std} vs {raw}");
        // Parseval: the band powers carry the mean square of the analysed signal.
        let bands = a["bands"].as_array().unwrap();
        assert_eq!(bands.len(), 25);
        let ms: f64 = bands
            .iter()
            .map(|b| b["averaged_power"].as_f64().unwrap() * b["bandwidth_hz"].as_f64().unwrap())
            .sum();
        assert!(
            (ms / (raw * raw) - 1.0).abs() < 1e-3,
            "{axis}: {ms} vs {}",
            raw * raw
        );
        let sel: Vec<f64> = bands
            .iter()
            .map(|b| b["selected_hz"].as_f64().unwrap())
            .collect();
        assert!(sel.windows(2).all(|w| w[0] < w[1]), "ascending");
        assert_eq!(sel[24], 100.0);
    }
}

#[test]
fn the_same_flight_gives_the_same_profile_from_csv_mcap_and_sqlite3() {
    let Some(csv) = shared_file("euroc_containers", "euroc-v1-01-easy/imu0.csv") else {
        return;
    };
    let data = csv.parent().unwrap().parent().unwrap().to_path_buf();
    let run = |p: &std::path::Path| {
        json(&[
            "standardize".as_ref(),
            p.as_os_str(),
            "--from".as_ref(),
            "5".as_ref(),
            "--json".as_ref(),
        ])
    };
    let a = run(&csv);
    let b = run(&data.join("euroc-v1-01-easy-rosbag2-mcap"));
    let c = run(&data.join("euroc-v1-01-easy-rosbag2-sqlite3"));
    assert_eq!(a["axes"], b["axes"]);
    assert_eq!(a["axes"], c["axes"]);
    assert_eq!(a["samples"], b["samples"]);
}

#[test]
fn paper_edges_mode_reproduces_table1_frequencies() {
    let Some(csv) = shared_file("paper_edges", "euroc-v1-01-easy/imu0.csv") else {
        return;
    };
    let out = json(&[
        "standardize".as_ref(),
        csv.as_os_str(),
        "--edges".as_ref(),
        "paper".as_ref(),
        "--json".as_ref(),
    ]);
    let sel: Vec<f64> = out["axes"]["yaw"]["bands"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["selected_hz"].as_f64().unwrap())
        .collect();
    assert_eq!(&sel[..4], &[0.1, 0.13, 0.18, 0.24]);
    assert_eq!(
        &sel[16..],
        &[10.01, 13.35, 17.8, 23.73, 31.64, 42.19, 56.25, 75.0, 100.0]
    );
    let rep = out["axes"]["yaw"]["bands"][16]["representative_hz"]
        .as_f64()
        .unwrap();
    assert!((rep - 8.76).abs() < 1e-12);
}

#[test]
fn two_flights_combine_by_mean_max_and_percentile() {
    let dir = eots_testkit::scratch_dir("combine");
    let (a, b) = (dir.join("a.csv"), dir.join("b.csv"));
    common::write_csv(&a, 400.0, 120.0, |_, _, _| {});
    common::write_csv(&b, 400.0, 120.0, |_, _, g| {
        for v in g.iter_mut() {
            *v *= 2.0;
        }
    });
    let run = |how: &str| {
        json(&[
            "standardize".as_ref(),
            a.as_os_str(),
            b.as_os_str(),
            "--combine".as_ref(),
            how.as_ref(),
            "--json".as_ref(),
        ])
    };
    let single = json(&["standardize".as_ref(), a.as_os_str(), "--json".as_ref()]);
    let p1 = band_powers(&single["axes"]["roll"]);
    for (how, factor) in [("mean", 2.5), ("max", 4.0), ("p50", 2.5), ("p0", 1.0)] {
        let out = run(how);
        assert_eq!(out["combine"], how);
        for (got, one) in band_powers(&out["axes"]["roll"]).iter().zip(&p1) {
            assert!(
                (got - factor * one).abs() <= 1e-9 * got.abs().max(1e-30),
                "{how}"
            );
        }
    }
    assert_eq!(run("mean")["sources"].as_array().unwrap().len(), 2);
}

#[test]
fn profile_and_plot_files_are_written() {
    let dir = eots_testkit::scratch_dir("standardize_out");
    let csv = dir.join("f.csv");
    common::write_csv(&csv, 250.0, 60.0, |_, _, _| {});
    let profile = dir.join("p.yaml");
    let png = dir.join("p.png");
    let out = eots(&[
        "standardize".as_ref(),
        csv.as_os_str(),
        "--out".as_ref(),
        profile.as_os_str(),
        "--plot".as_ref(),
        png.as_os_str(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("Table 1 analogue") && text.contains("Table 2 analogue"),
        "{text}"
    );
    let yaml = std::fs::read_to_string(&profile).unwrap();
    assert!(yaml.contains("format: eots-disturbance-profile/1"));
    assert!(yaml.contains("f.csv"), "source recorded");
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(
        png_bytes.len() > 20_000,
        "a real figure, {} bytes",
        png_bytes.len()
    );
    // The profile drives synthesis.
    let s = json(&[
        "synth".as_ref(),
        "--profile".as_ref(),
        profile.as_os_str(),
        "--duration".as_ref(),
        "10".as_ref(),
        "--json".as_ref(),
    ]);
    assert_eq!(s["samples"], 10_000);
}

#[test]
fn shipped_paper_profile_is_what_the_code_generates() {
    let out = eots(&["paper-profile"]);
    assert!(out.status.success());
    let shipped =
        std::fs::read_to_string(workspace_root().join("launch_configs/profiles/paper.yaml"))
            .unwrap();
    assert_eq!(String::from_utf8_lossy(&out.stdout), shipped);
}

#[test]
fn demo_recovers_the_paper_levels_from_its_own_bag() {
    let dir = eots_testkit::scratch_dir("demo");
    let out = json(&[
        "demo".as_ref(),
        "--out-dir".as_ref(),
        dir.as_os_str(),
        "--json".as_ref(),
    ]);
    for (axis, table2) in [("roll", 0.0841), ("pitch", 0.126), ("yaw", 0.0559)] {
        let a = &out["standardize"]["axes"][axis];
        let raw = a["raw_rms_rad_s"].as_f64().unwrap();
        let std = a["standardized_rms_rad_s"].as_f64().unwrap();
        assert!((raw / table2 - 1.0).abs() < 0.005, "{axis}: raw {raw}");
        assert!(
            (std / table2 - 1.0).abs() < 0.01,
            "{axis}: standardized {std}"
        );
    }
    for f in [
        "flight.mcap",
        "profile.yaml",
        "standardized.mcap",
        "standardize.png",
        "flight.png",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
}

#[test]
fn px4_log_with_logger_dropouts_is_refused_or_bridged_on_request() {
    let Some(ulg) = shared_file("px4_dropouts", "px4-ulog/sample.ulg") else {
        return;
    };
    common::assert_refused(
        &["standardize".as_ref(), ulg.as_os_str()],
        &["sample.ulg", "time jump", "--max-gap-periods"],
    );
    let out = json(&[
        "standardize".as_ref(),
        ulg.as_os_str(),
        "--max-gap-periods".as_ref(),
        "20".as_ref(),
        "--json".as_ref(),
    ]);
    let note = out["sources"][0]["resampled"].as_str().unwrap();
    assert!(
        note.contains("resampled (band-limited) to 250.000 Hz"),
        "{note}"
    );
    assert_eq!(out["sources"][0]["stream"], "sensor_combined.gyro_rad");
    for axis in ["roll", "pitch", "yaw"] {
        let a = &out["axes"][axis];
        let (raw, std) = (
            a["raw_rms_rad_s"].as_f64().unwrap(),
            a["standardized_rms_rad_s"].as_f64().unwrap(),
        );
        assert!(raw > 0.01 && raw < 2.0, "{axis}: {raw}");
        assert!((std / raw - 1.0).abs() < 0.01, "{axis}: {std} vs {raw}");
    }
}
