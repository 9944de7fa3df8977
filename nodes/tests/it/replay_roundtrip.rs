//! Record → replay → record: `disturbance_source` replaying a bag with `stamps:=recorded`
//! publishes every message exactly as recorded, so the recorder's bag holds the same payloads
//! byte for byte, at the recorded pace (the interval errors are printed). Done with the real
//! EuRoC flight bag (rosbags-written, 29,120 messages at 200 Hz) when ../shared is present,
//! and always with a bag of our own whose Imu fields are all set. Opens DDS: runs only inside
//! tests/run's network namespace.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use eots_io::{BagWriter, BagWriterOptions, OfferedQos};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::geometry_msgs::{Quaternion, Vector3};
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;

/// (log time ns, payload) of every message on `topic` of the MCAP files of bag `path`, in
/// log-time order.
fn payloads(path: &Path, topic: &str) -> Vec<(u64, Vec<u8>)> {
    let files: Vec<PathBuf> = if path.is_dir() {
        let mut f: Vec<PathBuf> = std::fs::read_dir(path)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
            .collect();
        f.sort();
        f
    } else {
        vec![path.to_path_buf()]
    };
    let mut out = Vec::new();
    for file in files {
        let bytes = std::fs::read(&file).unwrap();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == topic {
                out.push((m.log_time, m.data.to_vec()));
            }
        }
    }
    out.sort_by_key(|m| m.0);
    out
}

/// A bag of 2,000 Imu at 250 Hz with every field set, as a flight controller would fill them.
fn full_imu_bag(path: &Path) {
    let mut bag = BagWriter::create(path, BagWriterOptions::default()).unwrap();
    let id = bag
        .add_topic::<Imu>("/imu", OfferedQos::SENSOR_DATA)
        .unwrap();
    for i in 0..2_000i64 {
        let t = 1_700_000_000_000_000_000 + i * 4_000_000;
        let x = i as f64;
        let imu = Imu {
            header: Header {
                stamp: Time::from_nanos(t - 150_000).unwrap(),
                frame_id: "fc_imu".into(),
            },
            orientation: Quaternion {
                x: 0.01,
                y: -0.02,
                z: (x * 1e-3).sin(),
                w: 0.999,
            },
            orientation_covariance: [1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 4e-4],
            angular_velocity: Vector3 {
                x: 0.1 * (x * 0.05).sin(),
                y: -0.03,
                z: x * 1e-4,
            },
            angular_velocity_covariance: [2e-6; 9],
            linear_acceleration: Vector3 {
                x: 0.2,
                y: -0.1,
                z: 9.81 + 1e-3 * x,
            },
            linear_acceleration_covariance: [1e-3; 9],
        };
        bag.write(id, t, t, &imu).unwrap();
    }
    bag.finish().unwrap();
}

/// Replays `bag` (topic `bag_topic`) at `factor` with the recorded stamps while a recorder
/// writes `/disturbance/imu` to `out`; returns what the recorder's stats say it received.
fn replay_and_record(bag: &Path, bag_topic: &str, factor: f64, out: &Path, domain: &str) -> u64 {
    let stats = out.with_extension("json");
    let recorder = Command::new(env!("CARGO_BIN_EXE_recorder"))
        .args(["--ros-args", "-p"])
        .arg(format!("path:={}", out.display()))
        .args(["-p", "topics:=[/disturbance/imu]"])
        .args(["-p", &format!("stats_path:={}", stats.display())])
        .env("ROS_DOMAIN_ID", domain)
        .spawn()
        .unwrap();
    let mut recorder = common::KillOnDrop(recorder);
    let status = Command::new(env!("CARGO_BIN_EXE_disturbance_source"))
        .args(["--ros-args", "-p", "mode:=replay", "-p", "stamps:=recorded"])
        .arg("-p")
        .arg(format!("bag:={}", bag.display()))
        .args(["-p", &format!("bag_topic:={bag_topic}")])
        .args(["-p", &format!("rate_factor:={factor}")])
        .args(["-p", "wait_for_reader_s:=20.0"])
        .env("ROS_DOMAIN_ID", domain)
        .status()
        .unwrap();
    // The source stays 2 s after its last sample: the recorder has everything when it exits.
    assert!(status.success(), "replay of {} failed", bag.display());
    let ok = Command::new("kill")
        .args(["-INT", &recorder.0.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let until = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = recorder.0.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < until, "recorder did not stop");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "recorder: {status}");
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(stats["topics"][0]["dds_sequence_gaps"], 0, "{stats}");
    stats["topics"][0]["received"].as_u64().unwrap()
}

/// Interval errors, µs, of `got`'s log times against `want`'s divided by `factor`:
/// (p50, p99, max) of |Δgot − Δwant/factor|.
fn interval_errors_us(want: &[(u64, Vec<u8>)], got: &[(u64, Vec<u8>)], factor: f64) -> [f64; 3] {
    let mut e: Vec<f64> = want
        .windows(2)
        .zip(got.windows(2))
        .map(|(w, g)| {
            let dw = (w[1].0 - w[0].0) as f64 / factor;
            let dg = (g[1].0 - g[0].0) as f64;
            (dg - dw).abs() * 1e-3
        })
        .collect();
    e.sort_by(f64::total_cmp);
    let q = |p: f64| e[((e.len() - 1) as f64 * p) as usize];
    [q(0.5), q(0.99), q(1.0)]
}

/// A → B → C on `domain`: payloads identical at every step, pace as recorded.
fn round_trip(name: &str, a: &Path, topic: &str, factor: f64, domain: &str) {
    let dir = eots_testkit::scratch_dir(&format!("nodes_replay_roundtrip/{name}"));
    let want = payloads(a, topic);
    assert!(want.len() > 1000, "{name}: {} messages", want.len());
    let b = dir.join("b/b.mcap");
    let received = replay_and_record(a, topic, factor, &b, domain);
    let got_b = payloads(&b, "/disturbance/imu");
    assert_eq!(received, want.len() as u64, "{name}: A → B received");
    assert_eq!(got_b.len(), want.len(), "{name}: A → B recorded");
    for (i, (w, g)) in want.iter().zip(&got_b).enumerate() {
        assert!(w.1 == g.1, "{name}: A → B message {i} differs");
    }
    let [p50, p99, max] = interval_errors_us(&want, &got_b, factor);
    eprintln!(
        "{name}: A → B {} messages identical; interval error vs recorded/{factor}: p50 {p50:.0} µs, p99 {p99:.0} µs, max {max:.0} µs",
        want.len()
    );
    assert!(
        p50 < 500.0 && p99 < 5_000.0,
        "{name}: pace off: p50 {p50} µs, p99 {p99} µs"
    );

    let c = dir.join("c/c.mcap");
    replay_and_record(&b, "/disturbance/imu", 1.0, &c, domain);
    let got_c = payloads(&c, "/disturbance/imu");
    assert_eq!(got_c.len(), got_b.len(), "{name}: B → C recorded");
    for (i, (w, g)) in got_b.iter().zip(&got_c).enumerate() {
        assert!(w.1 == g.1, "{name}: B → C message {i} differs");
    }
    let [p50, p99, max] = interval_errors_us(&got_b, &got_c, 1.0);
    eprintln!(
        "{name}: B → C identical; interval error vs recorded: p50 {p50:.0} µs, p99 {p99:.0} µs, max {max:.0} µs"
    );
    assert!(
        p50 < 500.0 && p99 < 5_000.0,
        "{name}: pace off: p50 {p50} µs, p99 {p99} µs"
    );
}

#[test]
fn record_replay_record_keeps_every_payload_byte() {
    if !eots_testkit::dds_allowed("record_replay_record_keeps_every_payload_byte") {
        return;
    }
    // The two round trips at once, each on a domain of its own (a replay at 200-500 Hz is
    // light work; the pace bounds hold with the other running).
    let own = eots_testkit::scratch_dir("nodes_replay_roundtrip_src").join("full_imu.mcap");
    full_imu_bag(&own);
    let own_trip = std::thread::spawn(move || round_trip("full-fields", &own, "/imu", 2.0, "85"));
    if let Some(euroc) = eots_testkit::shared_file(
        "record_replay_record_keeps_every_payload_byte (EuRoC part)",
        "euroc-v1-01-easy-rosbag2-mcap",
    ) {
        round_trip("euroc", &euroc, "/imu", 10.0, "89");
    }
    if let Err(panic) = own_trip.join() {
        std::panic::resume_unwind(panic);
    }
}
