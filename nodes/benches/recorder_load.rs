//! The recorder under load loses nothing: 4 topics at 1 kHz each over reliable QoS for 10
//! minutes (`EOTS_LOAD_TEST_S` to change), split into files by duration. Every published
//! message is in the bag exactly once, in order, checked per topic by the sequence number each
//! payload carries; the recorder's DDS sequence check agrees; its memory stays bounded.
//!
//! A benchmark, not a test: ten minutes cannot share two cores with the test suite.
//! `benches/run` runs it for 10 minutes; `tests/run` (CI) for 60 s (`EOTS_LOAD_TEST_S=60`) after
//! the other tests, alone. It panics (exit code 101) on the first loss. Opens DDS: only inside a
//! loopback-only network namespace (`tests/isolated`, or `tests/run`'s own).
//!
//! ```sh
//! EOTS_LOAD_TEST_S=60 tests/isolated env EOTS_IN_NETNS=1 cargo bench --profile dev --workspace --bench recorder_load
//! ```

#[path = "../tests/it/common/mod.rs"]
mod common;

use std::collections::BTreeMap;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::decode_cdr;
use eots_msgs::eots_msgs::LosError;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::{Float64MultiArray, Header};

const RATE_HZ: u64 = 1000;
const T0_NS: i64 = 1_000_000_000;

fn header(seq: u64) -> Header {
    Header {
        stamp: Time::from_nanos(T0_NS + seq as i64 * 1_000_000).unwrap(),
        frame_id: "load".into(),
    }
}

/// VmRSS of `pid`, KiB.
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn interrupt(child: &Child) {
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// The sequence number message `data` of `topic` carries.
fn sequence_of(topic: &str, data: &[u8]) -> u64 {
    let stamp_seq = |h: &Header| ((h.stamp.to_nanos() - T0_NS) / 1_000_000) as u64;
    match topic {
        "/gimbal/gyro" => stamp_seq(&decode_cdr::<Imu>(data).unwrap().header),
        "/gimbal/joint_states" => {
            let js = decode_cdr::<JointState>(data).unwrap();
            assert_eq!(js.position[0] as u64, stamp_seq(&js.header));
            stamp_seq(&js.header)
        }
        "/gimbal/effort_command" => decode_cdr::<Float64MultiArray>(data).unwrap().data[0] as u64,
        "/gimbal/los_error" => stamp_seq(&decode_cdr::<LosError>(data).unwrap().header),
        other => panic!("unexpected topic {other}"),
    }
}

fn main() {
    if !eots_testkit::dds_allowed("recorder_load") {
        // Not a pass: a bench that could not run says so with its exit code.
        std::process::exit(2);
    }
    recorder_keeps_every_message_of_four_1khz_topics();
}

fn recorder_keeps_every_message_of_four_1khz_topics() {
    let duration_s: u64 = std::env::var("EOTS_LOAD_TEST_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600);
    let split_s = (duration_s / 10).max(1);
    let domain = "84";
    let dir = eots_testkit::scratch_dir("nodes_recorder_load");
    let stats_path = dir.join("stats.json");
    let mut node = common::test_node("load_publisher", domain);
    let qos = eots_nodes::contract::topics::loop_stream(true);
    let publisher = |node: &ros2_client::Node, name: &str, pkg: &str, ty: &str| {
        common::topic(node, name, pkg, ty, &qos)
    };
    let t = publisher(&node, "/gimbal/gyro", "sensor_msgs", "Imu");
    let gyro = node.create_publisher::<Imu>(&t, None).unwrap();
    let t = publisher(&node, "/gimbal/joint_states", "sensor_msgs", "JointState");
    let joints = node.create_publisher::<JointState>(&t, None).unwrap();
    let t = publisher(
        &node,
        "/gimbal/effort_command",
        "std_msgs",
        "Float64MultiArray",
    );
    let effort = node
        .create_publisher::<Float64MultiArray>(&t, None)
        .unwrap();
    let t = publisher(&node, "/gimbal/los_error", "eots_msgs", "LosError");
    let los = node.create_publisher::<LosError>(&t, None).unwrap();

    common::spin(&mut node);
    let recorder = Command::new(env!("CARGO_BIN_EXE_recorder"))
        .args(["--ros-args", "-p"])
        .arg(format!("path:={}", dir.join("load.mcap").display()))
        .args([
            "-p",
            "topics:=[/gimbal/gyro,/gimbal/joint_states,/gimbal/effort_command,/gimbal/los_error]",
        ])
        .args(["-p", &format!("max_bag_duration_s:={split_s}.0")])
        .args(["-p", &format!("stats_path:={}", stats_path.display())])
        .env("ROS_DOMAIN_ID", domain)
        .spawn()
        .unwrap();
    let mut recorder = common::KillOnDrop(recorder);
    common::wait_for_subscriber(&node, &gyro, "/gimbal/gyro");
    common::wait_for_subscriber(&node, &joints, "/gimbal/joint_states");
    common::wait_for_subscriber(&node, &effort, "/gimbal/effort_command");
    common::wait_for_subscriber(&node, &los, "/gimbal/los_error");

    // 1 kHz on absolute deadlines; every message carries its sequence number.
    let n = duration_s * RATE_HZ;
    let period = Duration::from_nanos(1_000_000_000 / RATE_HZ);
    let start = Instant::now();
    let mut rss_samples: Vec<(f64, u64)> = Vec::new();
    let mut publish_failures = 0u64;
    for seq in 0..n {
        let h = header(seq);
        let x = seq as f64;
        let results = [
            gyro.publish(Imu::angular_rate_only(h.clone(), [x, 0.0, -x]))
                .is_ok(),
            joints
                .publish(JointState {
                    header: h.clone(),
                    name: vec!["pan".into(), "tilt".into()],
                    position: vec![x, 0.5],
                    velocity: vec![0.0, 0.0],
                    effort: vec![0.0, 0.0],
                })
                .is_ok(),
            effort
                .publish(Float64MultiArray::from_data(vec![x, -x]))
                .is_ok(),
            los.publish(LosError {
                header: h,
                pan_rad: 1e-6 * x,
                tilt_rad: 0.0,
            })
            .is_ok(),
        ];
        publish_failures += results.iter().filter(|ok| !**ok).count() as u64;
        if seq % (10 * RATE_HZ) == 0
            && let Some(kib) = rss_kib(recorder.0.id())
        {
            rss_samples.push((start.elapsed().as_secs_f64(), kib));
        }
        let deadline = start + period * (seq as u32 + 1);
        if let Some(wait) = deadline.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let publish_s = start.elapsed().as_secs_f64();
    assert_eq!(publish_failures, 0, "publish calls failed");
    std::thread::sleep(Duration::from_secs(2)); // let the last acknowledgements come back
    interrupt(&recorder.0);
    let until = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(status) = recorder.0.try_wait().unwrap() {
            break status;
        }
        assert!(
            Instant::now() < until,
            "the recorder did not finish within 60 s of SIGINT"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(status.success(), "recorder exited with {status}");

    // The bag: every file complete, listed in order, and every sequence number once per topic.
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats_path).unwrap()).unwrap();
    let files: Vec<String> = stats["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    assert!(files.len() >= 10, "split every {split_s} s: {files:?}");
    let mut seen: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    let mut bytes = 0;
    for file in &files {
        let data = std::fs::read(file).unwrap();
        bytes += data.len();
        let summary = mcap::Summary::read(&data).unwrap().expect("complete file");
        assert!(
            summary
                .chunk_indexes
                .iter()
                .all(|c| c.compression == "zstd"),
            "{file}: zstd chunks"
        );
        let mut in_file: Vec<(u64, String, u64)> = mcap::MessageStream::new(&data)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                let seq = sequence_of(&m.channel.topic, &m.data);
                (m.log_time, m.channel.topic.clone(), seq)
            })
            .collect();
        in_file.sort_by_key(|m| m.0);
        for (_, topic, seq) in in_file {
            seen.entry(topic).or_default().push(seq);
        }
    }
    assert_eq!(seen.len(), 4, "{:?}", seen.keys().collect::<Vec<_>>());
    for (topic, seqs) in &seen {
        let mut sorted = seqs.clone();
        sorted.sort_unstable();
        sorted.dedup();
        let missing = n - sorted.len() as u64;
        assert_eq!(
            seqs.len() as u64,
            n,
            "{topic}: {} of {n} recorded ({missing} missing, {} repeated)",
            seqs.len(),
            seqs.len() - sorted.len()
        );
        assert_eq!(
            sorted,
            (0..n).collect::<Vec<_>>(),
            "{topic}: every sequence number once"
        );
    }
    let meta = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    assert!(
        meta.contains(&format!("message_count: {}", 4 * n)),
        "metadata.yaml counts {}",
        4 * n
    );
    let mut gaps = 0;
    for topic in stats["topics"].as_array().unwrap() {
        assert_eq!(topic["received"], n, "{topic}");
        gaps += topic["dds_sequence_gaps"].as_u64().unwrap();
    }
    assert_eq!(gaps, 0, "the recorder's DDS sequence check agrees");

    // Bounded memory: after the first minute, resident memory grows by no more than 32 MiB.
    let peak_kib = stats["peak_rss_kib"].as_u64().unwrap();
    let settled = rss_samples
        .iter()
        .filter(|(t, _)| *t <= 60.0)
        .map(|s| s.1)
        .max()
        .unwrap_or(0);
    let last = rss_samples.last().map_or(0, |s| s.1);
    eprintln!(
        "load test: {n} messages x 4 topics in {publish_s:.1} s ({:.0} msg/s), {} files, {:.1} MiB, \
         recorder peak RSS {peak_kib} KiB (after 1 min {settled} KiB, at the end {last} KiB)",
        4.0 * n as f64 / publish_s,
        files.len(),
        bytes as f64 / 1048576.0
    );
    assert!(
        last <= settled + 32 * 1024,
        "recorder memory grew: {settled} KiB after a minute, {last} KiB at the end: {rss_samples:?}"
    );
}
