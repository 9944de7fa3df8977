//! The DDS floor under lockstep: two processes of this crate's node plumbing (ros2-client, its
//! spinner, parameter services and `/rosout`, the same `Waiter`) trade one message each way per
//! round trip, with the QoS the lockstep loop streams use (reliable, transient local, keep last
//! 10 000; `topics::loop_stream`). The ping sends the gyro's message type (`sensor_msgs/Imu`),
//! the pong answers with the effort's (`std_msgs/Float64MultiArray`), carrying the ping's
//! sequence number back. A lockstep period is at least one such round trip (gyro out, effort
//! back), so `benches/run` reports lockstep steps/s as a share of these round trips/s.
//!
//! ```sh
//! tests/isolated sh -c 'target/release/examples/ping_pong --ros-args -p role:=pong & \
//!   target/release/examples/ping_pong --ros-args -p role:=ping -p duration_s:=5; kill %1'
//! ```
//!
//! The ping prints one JSON line (`round_trips`, `wall_s`, `round_trips_per_s`) and writes it
//! to `stats_path` if given. Opens DDS: only inside a loopback-only network namespace.

use std::sync::Arc;
use std::time::{Duration, Instant};

use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::contract::axes::payload_gyro;
use eots_nodes::contract::topics;
use eots_nodes::params::{self, ParamSpec};
use eots_nodes::runtime::{NodeError, RosNode, run_node, write_stats};
use eots_nodes::sim_time::header;
use eots_nodes::wait::Waiter;
use ros2_client::ParameterValue;

const PING: &str = "bench/ping";
const PONG: &str = "bench/pong";

fn specs() -> Vec<ParamSpec> {
    vec![
        params::string("role", "ping", "ping (sends and times) or pong (answers)"),
        params::double(
            "duration_s",
            5.0,
            "ping: time the round trips for this long, s",
        )
        .range(0.1, 3600.0),
        params::double(
            "wait_for_pong_s",
            10.0,
            "ping: give up when no pong has matched within this long, s",
        )
        .range(0.1, 3600.0),
        params::string("stats_path", "", "ping: write the figures as JSON here"),
    ]
}

fn validate(name: &str, value: &ParameterValue) -> Result<(), String> {
    match (name, value) {
        ("role", ParameterValue::String(r)) if r != "ping" && r != "pong" => {
            Err(format!("parameter 'role' must be ping or pong, got {r:?}"))
        }
        _ => Ok(()),
    }
}

#[derive(serde::Serialize)]
struct PingStats {
    round_trips: u64,
    wall_s: f64,
    round_trips_per_s: f64,
}

fn main() {
    run_node("ping_pong", run)
}

fn run() -> Result<(), NodeError> {
    let mut node = RosNode::start("ping_pong", &specs(), Arc::new(validate))?;
    let lockstep_qos = topics::loop_stream(true);
    let reader_qos = topics::loop_stream_reader(true);
    let mut waiter = Waiter::new()?;
    if node.param_string("role") == "pong" {
        let mut pings = node.subscription::<Imu>(PING, Imu::TYPE_NAME, reader_qos)?;
        let pongs = node.publisher::<Float64MultiArray>(PONG, lockstep_qos)?;
        waiter.watch(&mut pings)?;
        while node.running() {
            waiter.wait(Duration::from_millis(50));
            while let Ok(Some((ping, _))) = pings.take() {
                let seq = ping.angular_velocity.z;
                let _ = pongs.publish(Float64MultiArray::from_data(vec![seq, 0.0]));
            }
        }
        return Ok(());
    }
    let pings = node.publisher::<Imu>(PING, lockstep_qos)?;
    let mut pongs =
        node.subscription::<Float64MultiArray>(PONG, Float64MultiArray::TYPE_NAME, reader_qos)?;
    waiter.watch(&mut pongs)?;
    let wait = Duration::from_secs_f64(node.param_f64("wait_for_pong_s"));
    if !node.wait_for_subscriber(&pings, wait) {
        return Err(NodeError(format!("no pong matched {PING} within {wait:?}")));
    }
    // The pong's side of the match, and its publisher's, complete meanwhile.
    std::thread::sleep(Duration::from_millis(500));
    // A failed publish shows as a ping that is never answered.
    let send = |seq: u64| {
        let stamp_ns = seq as i64 * 1_000_000;
        let _ = pings.publish(payload_gyro(header(stamp_ns, "ping"), [seq as f64, 0.0]));
    };
    let duration = Duration::from_secs_f64(node.param_f64("duration_s"));
    let started = Instant::now();
    let mut seq = 0u64;
    send(seq);
    let mut last_answer = Instant::now();
    while node.running() && started.elapsed() < duration {
        waiter.wait(Duration::from_millis(50));
        while let Ok(Some((pong, _))) = pongs.take() {
            if pong.data.first() == Some(&(seq as f64)) {
                seq += 1;
                last_answer = Instant::now();
                send(seq);
            }
        }
        if last_answer.elapsed() > wait {
            return Err(NodeError(format!(
                "no answer to ping {seq} within {wait:?}"
            )));
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let stats = PingStats {
        round_trips: seq,
        wall_s,
        round_trips_per_s: seq as f64 / wall_s,
    };
    println!(
        "{}",
        serde_json::to_string(&stats).map_err(|e| NodeError(e.to_string()))?
    );
    let path = node.param_string("stats_path");
    if !path.is_empty() {
        write_stats(&path, &stats)?;
    }
    Ok(())
}
