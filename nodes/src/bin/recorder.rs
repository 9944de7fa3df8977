//! Records topics of the suite to a rosbag2-compatible MCAP (zstd chunks, `metadata.yaml` beside
//! it): `ros2 bag info/play`, Foxglove and the Python bag readers open it. SIGINT/SIGTERM
//! finish the file; until then it is `<path>.partial`.
//!
//! Messages are taken typed and re-encoded: our CDR is byte-identical to ROS's (tested against
//! rclpy), and every recorded type is checked on the way in.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use eots_io::{BagWriter, BagWriterOptions, OfferedQos, TopicId};
use eots_msgs::RosMessage;
use eots_msgs::eots_msgs::{LosError, LosStatistics, PsdFrame};
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::params::{self, ParamSpec};
use eots_nodes::runtime::{NodeError, RosNode, run_node};
use eots_nodes::sim_time::wall_ns;
use eots_nodes::topics;
use eots_nodes::wait::Waiter;
use ros2_client::ParameterValue;

const NAME: &str = "recorder";

/// The suite's topics and their types: what `topics` may name without a `:TYPE` suffix.
const SUITE: [(&str, &str); 8] = [
    (topics::BASE_IMU, Imu::TYPE_NAME),
    (topics::GYRO, Imu::TYPE_NAME),
    (topics::JOINT_STATES, JointState::TYPE_NAME),
    (topics::EFFORT, Float64MultiArray::TYPE_NAME),
    (topics::LOS_ERROR, LosError::TYPE_NAME),
    (topics::LOS_STATISTICS, LosStatistics::TYPE_NAME),
    (topics::LOS_PSD, PsdFrame::TYPE_NAME),
    (topics::CLOCK, Clock::TYPE_NAME),
];

fn specs() -> Vec<ParamSpec> {
    vec![
        params::string(
            "path",
            "bags/recording.mcap",
            "MCAP file to write (its folder gets metadata.yaml)",
        ),
        params::strings(
            "topics",
            &[],
            "topics to record, NAME or NAME:pkg/msg/Type (empty: the suite's loop topics)",
        ),
    ]
}

fn validate(name: &str, value: &ParameterValue) -> Result<(), String> {
    match (name, value) {
        ("path", ParameterValue::String(p)) if !p.ends_with(".mcap") => {
            Err(format!("path must end in .mcap, got {p:?}"))
        }
        _ => Ok(()),
    }
}

/// One recorded topic: drains its subscription into the bag.
type Drain = Box<dyn FnMut(&mut BagWriter) -> Result<u64, NodeError>>;

fn recorder_for<M: RosMessage + 'static>(
    node: &mut RosNode,
    waiter: &mut Waiter,
    bag: &mut BagWriter,
    name: &str,
) -> Result<Drain, NodeError> {
    let mut sub = node.subscription::<M>(name, M::TYPE_NAME, topics::reliable_reader(10_000))?;
    waiter.watch(&mut sub)?;
    let id: TopicId = bag.add_topic::<M>(&node.resolve(name), OfferedQos::reliable(100))?;
    Ok(Box::new(move |bag: &mut BagWriter| {
        let mut n = 0;
        while let Ok(Some((msg, _))) = sub.take() {
            let t = wall_ns();
            bag.write(id, t, t, &msg)?;
            n += 1;
        }
        Ok(n)
    }))
}

fn main() {
    run_node(NAME, run)
}

fn run() -> Result<(), NodeError> {
    let mut node = RosNode::start(NAME, &specs(), Arc::new(validate))?;
    let path = node.param_string("path");
    let mut wanted = node.param_strings("topics");
    if wanted.is_empty() {
        wanted = SUITE.iter().take(5).map(|(t, _)| t.to_string()).collect();
    }
    let file = Path::new(&path);
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| NodeError(format!("{}: {e}", dir.display())))?;
    }
    let mut bag = BagWriter::create(
        file,
        BagWriterOptions {
            rosbag2_metadata_dir: file.parent().map(Path::to_path_buf),
            ..Default::default()
        },
    )?;
    let mut waiter = Waiter::new()?;
    let mut drains: Vec<(String, Drain, u64)> = Vec::new();
    for entry in &wanted {
        let (name, type_name) = match entry.split_once(':') {
            Some((n, t)) => (n.to_string(), t.to_string()),
            None => {
                let resolved = node.resolve(entry);
                let t = SUITE
                    .iter()
                    .find(|(t, _)| node.resolve(t) == resolved)
                    .map(|(_, ty)| ty.to_string())
                    .ok_or_else(|| NodeError(format!("topic {entry}: not a topic of the suite; give its type as {entry}:pkg/msg/Type")))?;
                (entry.clone(), t)
            }
        };
        let drain = match type_name.as_str() {
            Imu::TYPE_NAME => recorder_for::<Imu>(&mut node, &mut waiter, &mut bag, &name)?,
            JointState::TYPE_NAME => {
                recorder_for::<JointState>(&mut node, &mut waiter, &mut bag, &name)?
            }
            Float64MultiArray::TYPE_NAME => {
                recorder_for::<Float64MultiArray>(&mut node, &mut waiter, &mut bag, &name)?
            }
            LosError::TYPE_NAME => {
                recorder_for::<LosError>(&mut node, &mut waiter, &mut bag, &name)?
            }
            LosStatistics::TYPE_NAME => {
                recorder_for::<LosStatistics>(&mut node, &mut waiter, &mut bag, &name)?
            }
            PsdFrame::TYPE_NAME => {
                recorder_for::<PsdFrame>(&mut node, &mut waiter, &mut bag, &name)?
            }
            Clock::TYPE_NAME => recorder_for::<Clock>(&mut node, &mut waiter, &mut bag, &name)?,
            other => {
                return Err(NodeError(format!(
                    "topic {name}: type {other} cannot be recorded (known: {})",
                    SUITE.iter().map(|(_, t)| *t).collect::<Vec<_>>().join(", ")
                )));
            }
        };
        drains.push((node.resolve(&name), drain, 0));
    }
    node.info(&format!("recording {} topics to {path}", drains.len()));
    let mut failed = None;
    while node.running() && failed.is_none() {
        waiter.wait(Duration::from_millis(50));
        for (name, drain, count) in drains.iter_mut() {
            match drain(&mut bag) {
                Ok(n) => *count += n,
                Err(e) => {
                    failed = Some(format!("{name}: {}", e.0));
                    break;
                }
            }
        }
    }
    // Whatever arrived while stopping is still written, then the file is completed.
    if failed.is_none() {
        std::thread::sleep(Duration::from_millis(100));
        for (_, drain, count) in drains.iter_mut() {
            if let Ok(n) = drain(&mut bag) {
                *count += n;
            }
        }
    }
    let summary = bag.finish()?;
    let counts: Vec<String> = drains.iter().map(|(n, _, c)| format!("{n} {c}")).collect();
    node.info(&format!(
        "wrote {} ({} messages, {} bytes): {}",
        path,
        summary.message_count,
        summary.bytes,
        counts.join(", ")
    ));
    match failed {
        Some(e) => Err(NodeError(format!(
            "recording stopped: {e}; the file holds everything before"
        ))),
        None => Ok(()),
    }
}
