//! `eots simulate --out run.mcap`: the simulated run as the node suite publishes it, one message
//! per control period on the suite's topics, built by the same code as the lockstep plant's
//! (`eots_nodes::contract`), stamped from t = 0 and with the QoS the suite's publishers offer,
//! so the same tools (Foxglove, PlotJuggler, rclpy readers, `eots info`) open both and the
//! `gimbal/*` messages of the two are equal.

use std::path::Path;

use anyhow::{Context, Result};
use eots_core::stabilization::AxisRun;
use eots_io::{BagWriter, BagWriterOptions};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::eots_msgs::LosError;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::{Float64MultiArray, Header};
use eots_nodes::contract::axes::{GimbalState, payload_gyro};
use eots_nodes::contract::topics::{self, SuiteTopic};

fn suite(name: &str) -> &'static SuiteTopic {
    topics::suite_topic(name).expect("the suite's own topic")
}

/// Write `runs` (pan then tilt) sampled at `loop_rate_hz`; returns the message count.
pub fn write(path: &Path, runs: &[AxisRun], loop_rate_hz: f64) -> Result<u64> {
    let ctx = || format!("{}: cannot write the run", path.display());
    let mut bag = BagWriter::create(path, BagWriterOptions::default()).with_context(ctx)?;
    // Offered as in a lockstep run, which this run reproduces.
    let add = |name: &str, type_name: &str| {
        let t = suite(name);
        debug_assert_eq!(t.type_name, type_name);
        (t.absolute_name(), t.bag_qos(true))
    };
    let (name, qos) = add(topics::GYRO, Imu::TYPE_NAME);
    let gyro = bag.add_topic::<Imu>(&name, qos)?;
    let (name, qos) = add(topics::JOINT_STATES, JointState::TYPE_NAME);
    let joints = bag.add_topic::<JointState>(&name, qos)?;
    let (name, qos) = add(topics::EFFORT, Float64MultiArray::TYPE_NAME);
    let effort = bag.add_topic::<Float64MultiArray>(&name, qos)?;
    let (name, qos) = add(topics::LOS_ERROR, LosError::TYPE_NAME);
    let los = bag.add_topic::<LosError>(&name, qos)?;
    let traces = [&runs[0].trace, &runs[1].trace];
    for k in 0..traces[0].los_rad.len() {
        let t_ns = (k as f64 * 1e9 / loop_rate_hz).round() as i64;
        let header = |frame: &str| Header {
            stamp: Time::from_nanos(t_ns).unwrap_or_default(),
            frame_id: frame.into(),
        };
        let now = GimbalState::of_traces(traces, k);
        let gyro_rad_s = [traces[0].gyro_rad_s[k], traces[1].gyro_rad_s[k]];
        bag.write(
            gyro,
            t_ns,
            t_ns,
            &payload_gyro(header("gimbal_payload"), gyro_rad_s),
        )?;
        bag.write(joints, t_ns, t_ns, &now.joint_state(header("")))?;
        let command = vec![traces[0].command_nm[k], traces[1].command_nm[k]];
        bag.write(effort, t_ns, t_ns, &Float64MultiArray::from_data(command))?;
        bag.write(los, t_ns, t_ns, &now.los_error(header("gimbal_payload")))?;
    }
    Ok(bag.finish().with_context(ctx)?.message_count)
}
