//! Bag replay: every sample of the log comes out, in order, with its values, at the recorded
//! pace times the rate factor; a start offset, a loop, `/clock` and a topic remap do what they
//! say. Opens DDS: runs only inside tests/run's network namespace.

use std::process::Command;
use std::time::{Duration, Instant};

use crate::common;

use eots_io::ImuMcapWriter;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::Imu;
use eots_nodes::contract::topics;

#[test]
fn replay_publishes_every_sample_at_the_recorded_pace() {
    if !eots_testkit::dds_allowed("replay_publishes_every_sample_at_the_recorded_pace") {
        return;
    }
    let dir = eots_testkit::scratch_dir("nodes_replay");
    let bag = dir.join("flight.mcap");
    let n = 400usize;
    let value = |i: usize| [i as f64 * 1e-3, -(i as f64) * 2e-3, (i as f64 * 0.1).sin()];
    let mut w = ImuMcapWriter::new(&bag, "/imu", "imu0").unwrap();
    for i in 0..n {
        // 200 Hz from t = 1000 s.
        w.write(1_000_000_000_000 + i as i64 * 5_000_000, value(i))
            .unwrap();
    }
    w.finish().unwrap();

    let mut node = common::test_node("replay_check", "78");
    let sub: ros2_client::Subscription<Imu> = common::loop_reader(
        &mut node,
        &format!("/{}", topics::BASE_IMU),
        "sensor_msgs",
        "Imu",
    );
    // The spinner keeps the node's view of discovery current (and drains its events).
    common::spin(&mut node);
    let source = Command::new(env!("CARGO_BIN_EXE_disturbance_source"))
        .args([
            "--ros-args",
            "-p",
            "mode:=replay",
            "-p",
            &format!("bag:={}", bag.display()),
            "-p",
            "rate_factor:=4.0",
            // Time for the reader's side of the match on a busy machine (the source waits for
            // the writer's side itself).
            "-p",
            "start_delay_s:=2.0",
        ])
        .spawn()
        .unwrap();
    let mut source = common::KillOnDrop(source);
    // Read while the source runs: transient local serves a reader that matched late only while
    // the writer is alive.
    let mut got: Vec<(Instant, Imu)> = Vec::new();
    let mut take_errors: Vec<String> = Vec::new();
    let until = Instant::now() + Duration::from_secs(30);
    while got.len() < n && Instant::now() < until {
        match sub.take() {
            Ok(Some((imu, _))) => got.push((Instant::now(), imu)),
            Ok(None) => std::thread::sleep(Duration::from_millis(2)),
            Err(e) => {
                take_errors.push(format!("{e:?}"));
                std::thread::sleep(Duration::from_millis(2));
            }
        }
    }
    let status = source.0.wait().unwrap();
    assert!(status.success(), "source: {status}");
    assert!(take_errors.is_empty(), "take() failed: {take_errors:?}");
    assert_eq!(
        got.len(),
        n,
        "samples received ({} matched publishers now)",
        sub.get_publisher_count(&node)
    );
    assert_eq!(got.len(), n, "samples received");
    for (i, (_, imu)) in got.iter().enumerate() {
        let w = &imu.angular_velocity;
        assert_eq!([w.x, w.y, w.z], value(i), "sample {i}");
    }
    // Transient local delivered them all; the stamps (wall clock at publishing) show the pace:
    // 399 intervals of 5 ms / 4.
    let span_ns = got[n - 1].1.header.stamp.to_nanos() - got[0].1.header.stamp.to_nanos();
    let expect_ns = (n as i64 - 1) * 5_000_000 / 4;
    assert!(
        (span_ns - expect_ns).abs() < expect_ns / 20,
        "span {span_ns} ns, expected {expect_ns}"
    );

    // From 1 s into the log, looped, with /clock, on a remapped topic.
    let remapped: ros2_client::Subscription<Imu> =
        common::loop_reader(&mut node, "/flight/imu", "sensor_msgs", "Imu");
    let clock_topic = common::topic(
        &node,
        "/clock",
        "rosgraph_msgs",
        "Clock",
        &topics::reliable_reader(10_000),
    );
    let clock = node
        .create_subscription::<Clock>(&clock_topic, None)
        .unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_disturbance_source"))
        .args(["--ros-args", "-p", "mode:=replay", "-p", "rate_factor:=4.0"])
        .arg("-p")
        .arg(format!("bag:={}", bag.display()))
        .args(["-p", "start_offset_s:=1.0", "-p", "loop:=true"])
        .args([
            "-p",
            "publish_clock:=true",
            "-r",
            "disturbance/imu:=/flight/imu",
        ])
        .spawn()
        .unwrap();
    let mut child = common::KillOnDrop(child);
    let per_pass = n - 200;
    let mut values: Vec<[f64; 3]> = Vec::new();
    let mut clocks: Vec<i64> = Vec::new();
    let until = Instant::now() + Duration::from_secs(20);
    while values.len() < 2 * per_pass + 10 && Instant::now() < until {
        let mut idle = true;
        if let Ok(Some((imu, _))) = remapped.take() {
            let w = imu.angular_velocity;
            values.push([w.x, w.y, w.z]);
            idle = false;
        }
        if let Ok(Some((c, _))) = clock.take() {
            clocks.push(c.clock.to_nanos());
            idle = false;
        }
        if idle {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let _ = Command::new("kill")
        .args(["-INT", &child.0.id().to_string()])
        .status();
    let _ = child.0.wait();
    assert!(
        values.len() >= 2 * per_pass + 10,
        "{} samples looped",
        values.len()
    );
    for (k, v) in values.iter().enumerate() {
        assert_eq!(
            *v,
            value(200 + k % per_pass),
            "sample {k}: from 1 s in, round again"
        );
    }
    let t200 = 1_000_000_000_000 + 200 * 5_000_000;
    assert_eq!(
        clocks.first(),
        Some(&t200),
        "/clock starts at the log time 1 s in"
    );
    assert!(
        clocks.windows(2).filter(|w| w[1] < w[0]).count() >= 1,
        "/clock restarts with the loop"
    );

    // duration_s holds in replay too: a looped 2 s log stops by itself after 3 s of signal,
    // having published exactly the samples before 3 s (600 at 200 Hz: a pass and a half).
    let limited: ros2_client::Subscription<Imu> =
        common::loop_reader(&mut node, "/limited/imu", "sensor_msgs", "Imu");
    let child = Command::new(env!("CARGO_BIN_EXE_disturbance_source"))
        .args(["--ros-args", "-p", "mode:=replay", "-p", "rate_factor:=4.0"])
        .arg("-p")
        .arg(format!("bag:={}", bag.display()))
        .args(["-p", "loop:=true", "-p", "duration_s:=3.0"])
        .args([
            "-p",
            "start_delay_s:=2.0",
            "-r",
            "disturbance/imu:=/limited/imu",
        ])
        .spawn()
        .unwrap();
    let mut child = common::KillOnDrop(child);
    let mut got: Vec<[f64; 3]> = Vec::new();
    let until = Instant::now() + Duration::from_secs(30);
    let mut exited = None;
    while Instant::now() < until {
        while let Ok(Some((imu, _))) = limited.take() {
            let w = imu.angular_velocity;
            got.push([w.x, w.y, w.z]);
        }
        if exited.is_none() {
            exited = child.0.try_wait().unwrap();
        }
        if exited.is_some() && got.len() >= 600 {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = exited.expect("replay with duration_s did not stop by itself");
    assert!(status.success(), "source: {status}");
    assert_eq!(got.len(), 600, "samples of the first 3 s of signal");
    for (k, v) in got.iter().enumerate() {
        assert_eq!(*v, value(k % n), "sample {k}");
    }
}
