//! `eots synth`: seeded, reproducible, in the formats other tools read.

use crate::common;

use common::{assert_refused, eots, json};

fn synth_to(out: &std::path::Path, seed: &str, method: &str) -> serde_json::Value {
    json(&[
        "synth".as_ref(),
        "--duration".as_ref(),
        "5".as_ref(),
        "--rate".as_ref(),
        "500".as_ref(),
        "--seed".as_ref(),
        seed.as_ref(),
        "--method".as_ref(),
        method.as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--json".as_ref(),
    ])
}

#[test]
fn same_seed_gives_identical_files_and_another_seed_does_not() {
    let dir = eots_testkit::scratch_dir("synth_seed");
    for method in ["sines", "random-phase"] {
        for ext in ["csv", "mcap"] {
            let a = dir.join(format!("a-{method}.{ext}"));
            let b = dir.join(format!("b-{method}.{ext}"));
            let c = dir.join(format!("c-{method}.{ext}"));
            synth_to(&a, "42", method);
            synth_to(&b, "42", method);
            synth_to(&c, "43", method);
            let (a, b, c) = (
                std::fs::read(a).unwrap(),
                std::fs::read(b).unwrap(),
                std::fs::read(c).unwrap(),
            );
            assert_eq!(a, b, "{method} {ext}");
            assert_ne!(a, c, "{method} {ext}");
        }
    }
}

#[test]
fn synthesized_mcap_reads_back_through_our_reader() {
    let dir = eots_testkit::scratch_dir("synth_readback");
    let bag = dir.join("s.mcap");
    let report = synth_to(&bag, "7", "sines");
    let info = json(&["info".as_ref(), bag.as_os_str(), "--json".as_ref()]);
    assert_eq!(info["message_count"], 2500);
    assert_eq!(info["topics"][0]["name"], "/imu");
    assert_eq!(info["topics"][0]["type_name"], "sensor_msgs/msg/Imu");
    // From the summary, as reading every message finds it.
    let mut verified = json(&[
        "info".as_ref(),
        bag.as_os_str(),
        "--verify".as_ref(),
        "--json".as_ref(),
    ]);
    assert_eq!(
        (&info["verified"], &verified["verified"]),
        (&false.into(), &true.into())
    );
    verified["verified"] = false.into();
    assert_eq!(info, verified);
    let csv = dir.join("s.csv");
    synth_to(&csv, "7", "sines");
    for ext in [&bag, &csv] {
        let log = eots_io::read_flight_log(ext, &Default::default(), &mut |_, _| {}).unwrap();
        assert_eq!(log.series.len(), 2500);
        let rms = (log.series.rate_rad_s[2].iter().map(|v| v * v).sum::<f64>() / 2500.0).sqrt();
        assert_eq!(rms, report["axes"]["yaw"]["rms_rad_s"].as_f64().unwrap());
    }
}

#[test]
fn stats_are_reported_for_both_methods() {
    let dir = eots_testkit::scratch_dir("synth_stats");
    let s = synth_to(&dir.join("x.csv"), "1", "sines");
    let r = synth_to(&dir.join("y.csv"), "1", "random-phase");
    for axis in ["roll", "pitch", "yaw"] {
        for v in [&s, &r] {
            let a = &v["axes"][axis];
            assert!(a["rms_rad_s"].as_f64().unwrap() > 0.0);
            assert!(a["crest_factor"].as_f64().unwrap() > 1.0);
            assert!(a["kurtosis"].as_f64().unwrap() > 1.0);
        }
    }
    assert_eq!(s["method"], "sines");
    assert_eq!(r["method"], "random-phase");
}

#[test]
fn bad_synth_arguments_are_refused_in_one_line() {
    assert_refused(&["synth", "--duration", "0"], &["duration"]);
    assert_refused(&["synth", "--rate", "nan"], &["rate"]);
    assert_refused(&["synth", "--out", "x.wav"], &["x.wav", ".mcap"]);
    assert_refused(&["synth", "--method", "pink"], &["pink"]);
    assert_refused(
        &["synth", "--profile", "/no/such/profile.yaml"],
        &["profile.yaml"],
    );
    let out = eots(&["synth", "--help"]);
    assert!(out.status.success());
}
