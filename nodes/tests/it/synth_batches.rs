//! On sim time the synthesizing source sends the drone's rate a control period per
//! `eots_msgs/ImuBatch` on `disturbance/imu_batch` (issue 15: one DDS message per lockstep
//! period, not ten): the very samples, bit for bit, that `batch_samples:=0` sends one per
//! `sensor_msgs/Imu` on `disturbance/imu`, and any batch size gives them too, the last batch
//! short. Opens DDS: runs only inside tests/run's network namespace.

use std::process::Command;
use std::time::{Duration, Instant};

use crate::common;

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::eots_msgs::ImuBatch;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::Imu;
use eots_nodes::contract::topics;
use ros2_client::{Node, Publisher, Subscription};

const DOMAIN: &str = "94";

/// 0.3 s of the paper profile at its plant rate (10 kHz): samples 0..=3000.
const SAMPLES: usize = 3001;

fn subscribe<M: serde::de::DeserializeOwned + 'static>(
    node: &mut Node,
    name: &str,
    package: &str,
    type_name: &str,
) -> Subscription<M> {
    // Transient local, as the lockstep nodes read: on sim time the source does not wait for
    // readers, and a late match still gets every sample.
    let qos = topics::loop_stream_reader(true);
    let t = common::topic(node, &format!("/{name}"), package, type_name, &qos);
    node.create_subscription::<M>(&t, None).unwrap()
}

/// Runs the source on sim time with `batch_samples`, `/clock` moving 1 ms every 2 ms of wall
/// time from `clock` (the source publishes 20 ms ahead of it: what it sent before the test's
/// reader matched comes as history), and collects what `take` gets until the source has exited
/// and nothing more came for a while.
fn run_source<T>(
    batch_samples: i64,
    clock: &Publisher<Clock>,
    mut take: impl FnMut() -> Option<T>,
) -> Vec<T> {
    let source = Command::new(env!("CARGO_BIN_EXE_disturbance_source"))
        .args([
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            "mode:=synth",
            "-p",
            "duration_s:=0.3",
            "-p",
            &format!("batch_samples:={batch_samples}"),
        ])
        .env("ROS_DOMAIN_ID", DOMAIN)
        .spawn()
        .unwrap();
    let mut source = common::KillOnDrop(source);
    let mut got = Vec::new();
    let until = Instant::now() + Duration::from_secs(30);
    let mut quiet_since = Instant::now();
    let (mut clock_ns, mut ticked) = (0i64, Instant::now());
    while Instant::now() < until {
        if clock_ns <= 400_000_000 && ticked.elapsed() > Duration::from_millis(2) {
            let now = Clock {
                clock: Time::from_nanos(clock_ns).unwrap(),
            };
            clock.publish(now).unwrap();
            clock_ns += 1_000_000;
            ticked = Instant::now();
        }
        match take() {
            Some(m) => {
                got.push(m);
                quiet_since = Instant::now();
            }
            None => {
                let exited = matches!(source.0.try_wait(), Ok(Some(_)));
                if exited && quiet_since.elapsed() > Duration::from_millis(500) {
                    break;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        }
    }
    let status = source.0.wait().unwrap();
    assert!(
        status.success(),
        "source (batch_samples {batch_samples}): {status}"
    );
    got
}

#[test]
fn on_sim_time_the_disturbance_comes_a_period_per_batch_with_the_same_samples() {
    let name = "on_sim_time_the_disturbance_comes_a_period_per_batch_with_the_same_samples";
    if !eots_testkit::dds_allowed(name) {
        return;
    }
    let mut node = common::test_node("batch_check", DOMAIN);
    let singles: Subscription<Imu> = subscribe(&mut node, topics::BASE_IMU, "sensor_msgs", "Imu");
    let batches: Subscription<ImuBatch> =
        subscribe(&mut node, topics::BASE_IMU_BATCH, "eots_msgs", "ImuBatch");
    common::spin(&mut node);
    let clock_topic = common::topic(
        &node,
        topics::CLOCK,
        "rosgraph_msgs",
        "Clock",
        &topics::reliable(),
    );
    let clock: Publisher<Clock> = node.create_publisher(&clock_topic, None).unwrap();
    let take_batch = || batches.take().ok().flatten().map(|(b, _)| b);

    // The default on sim time: one control period (plant 10 kHz / loop 1 kHz) per batch.
    let by_period = run_source(-1, &clock, take_batch);
    let one_by_one: Vec<Imu> =
        run_source(0, &clock, || singles.take().ok().flatten().map(|(m, _)| m));
    let by_seven = run_source(7, &clock, take_batch);

    assert_eq!(one_by_one.len(), SAMPLES, "one Imu per sample");
    let stamps: Vec<i64> = one_by_one
        .iter()
        .map(|m| m.header.stamp.to_nanos())
        .collect();
    assert_eq!(stamps[0], 0);
    assert!(
        stamps.windows(2).all(|w| w[1] - w[0] == 100_000),
        "10 kHz grid"
    );
    assert_eq!(by_period.len(), SAMPLES.div_ceil(10));
    assert!(
        by_period[..by_period.len() - 1]
            .iter()
            .all(|b| b.len() == 10)
    );
    assert_eq!(by_seven.len(), SAMPLES.div_ceil(7));
    assert_eq!(by_seven.last().unwrap().len(), SAMPLES % 7);
    for (what, batched) in [("10 per batch", &by_period), ("7 per batch", &by_seven)] {
        let flat: Vec<Imu> = batched
            .iter()
            .flat_map(|b| b.samples().expect("arrays of one length"))
            .collect();
        assert_eq!(flat.len(), SAMPLES, "{what}");
        for (i, (a, b)) in flat.iter().zip(&one_by_one).enumerate() {
            assert_eq!(
                a, b,
                "{what}: sample {i} differs from the one-per-message stream"
            );
        }
    }
    println!(
        "{SAMPLES} samples: {} batches of one period, {} of 7, equal to the {} single messages",
        by_period.len(),
        by_seven.len(),
        one_by_one.len()
    );
}
