//! Resampling an irregular log keeps its content up to the top of the band, and says so when
//! it cannot. Linear interpolation, used before, is a low-pass filter: on a 250 Hz PX4 log it
//! kept 42 % of the power at 100 Hz, and an 80 Hz sine on jittered stamps lost 28 % of its RMS,
//! without a word.

use crate::common;

use common::write_csv;
use eots_testkit::{scratch_dir, shared_file};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn standardize(args: &[&str]) -> (serde_json::Value, String) {
    let mut all = vec!["standardize"];
    all.extend(args);
    all.push("--json");
    let out = common::eots(&all);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    (
        serde_json::from_slice(&out.stdout).expect("one JSON object"),
        stderr,
    )
}

/// 120 s of an 80 Hz sine (0.1 rad/s on roll) sampled at about 250 Hz, each interval off by up
/// to ±10 % (seeded), every 50th sample dropped.
#[test]
fn an_80_hz_sine_on_irregular_stamps_keeps_its_rms() {
    let dir = scratch_dir("resample_80hz");
    let csv = dir.join("jittered.csv");
    let mut rng = ChaCha8Rng::seed_from_u64(8080);
    let mut t_ns = 1_000_000_000i64;
    write_csv(&csv, 250.0, 120.0, |i, t, g| {
        let dt = 4_000_000 + rng.random_range(-400_000..=400_000);
        t_ns += if i % 50 == 49 { 2 * dt } else { dt };
        *t = t_ns;
        let phase = std::f64::consts::TAU * 80.0 * (t_ns - 1_000_000_000) as f64 * 1e-9;
        *g = [0.1 * phase.sin(), 0.0, 0.0];
    });
    let (out, stderr) = standardize(&[csv.to_str().unwrap()]);
    let source = &out["sources"][0];
    assert!(
        source["resampled"]
            .as_str()
            .unwrap()
            .contains("band-limited")
    );
    let roll = out["axes"]["roll"]["raw_rms_rad_s"].as_f64().unwrap();
    let want = 0.1 * std::f64::consts::FRAC_1_SQRT_2;
    eprintln!(
        "80 Hz sine: RMS {roll:.5} of {want:.5}, response at 100 Hz {}",
        source["resampling"]
    );
    assert!((roll / want - 1.0).abs() < 0.02, "RMS {roll} vs {want}");
    let response = &source["resampling"];
    assert_eq!(response["frequency_hz"].as_f64(), Some(100.0));
    assert_eq!(response["lossy"].as_bool(), Some(false), "{response}");
    assert!(!stderr.contains("warning"), "{stderr}");
}

/// The real PX4 log: sensor_combined at 250 Hz with timing jitter and logger dropouts (bridged
/// with --max-gap-periods 20). Resampled, it keeps its power at 100 Hz within 5 % (linear
/// interpolation kept 42 %), and the RMS of every axis within 0.5 % of its raw samples'.
#[test]
fn a_px4_log_keeps_the_top_band_through_resampling() {
    let Some(ulg) = shared_file(
        "a_px4_log_keeps_the_top_band_through_resampling",
        "px4-ulog/sample.ulg",
    ) else {
        return;
    };
    let (out, stderr) = standardize(&[ulg.to_str().unwrap(), "--max-gap-periods", "20"]);
    let source = &out["sources"][0];
    let response = &source["resampling"];
    eprintln!(
        "sample.ulg: {}; response at 100 Hz {response}",
        source["resampled"]
    );
    let gain = response["power_gain"].as_f64().unwrap();
    assert!((gain - 1.0).abs() < 0.05, "{response}");
    assert_eq!(response["lossy"].as_bool(), Some(false));
    assert!(!stderr.contains("warning"), "{stderr}");
    let log = eots_io::read_flight_log(&ulg, &Default::default(), &mut |_, _| {}).unwrap();
    for (axis, raw) in ["roll", "pitch", "yaw"].iter().zip(&log.series.rate_rad_s) {
        let want = (raw.iter().map(|v| v * v).sum::<f64>() / raw.len() as f64).sqrt();
        let got = out["axes"][axis]["raw_rms_rad_s"].as_f64().unwrap();
        assert!((got / want - 1.0).abs() < 0.005, "{axis}: {got} vs {want}");
    }
}

/// A PX4 log whose `vehicle_angular_velocity` misses every other sample for long stretches:
/// what is above a quarter of its rate there cannot come back. One warning line says how much
/// of the power at the top of the band survives, and the JSON marks it lossy.
#[test]
fn a_px4_log_with_dropped_samples_is_flagged_lossy() {
    let Some(ulg) = shared_file(
        "a_px4_log_with_dropped_samples_is_flagged_lossy",
        "px4-ulog/sample_log_small.ulg",
    ) else {
        return;
    };
    let (out, stderr) = standardize(&[
        ulg.to_str().unwrap(),
        "--ulog-topic",
        "vehicle-angular-velocity",
        "--max-gap-periods",
        "100",
        "--fmin",
        "2",
    ]);
    let response = &out["sources"][0]["resampling"];
    eprintln!("sample_log_small.ulg: {response}; {}", stderr.trim());
    assert_eq!(response["lossy"].as_bool(), Some(true), "{response}");
    assert!(response["power_gain"].as_f64().unwrap() < 0.9, "{response}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(
        lines[0].starts_with("eots: warning: ")
            && lines[0].contains("sample_log_small.ulg")
            && lines[0].contains("% of the power at 100 Hz"),
        "{stderr}"
    );
}
