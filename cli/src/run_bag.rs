//! `eots simulate --out run.mcap`: the simulated run as the node suite publishes it, one message
//! per control period on the suite's topics (`nodes/src/topics.rs`), stamped from t = 0, so the
//! same tools (Foxglove, PlotJuggler, rclpy readers, `eots info`) open both.

use std::path::Path;

use anyhow::{Context, Result};
use eots_core::stabilization::AxisRun;
use eots_io::{BagWriter, BagWriterOptions, OfferedQos};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::eots_msgs::LosError;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::{Float64MultiArray, Header};
use eots_nodes::topics;

/// Write `runs` (pan then tilt) sampled at `loop_rate_hz`; returns the message count.
pub fn write(path: &Path, runs: &[AxisRun], loop_rate_hz: f64) -> Result<u64> {
    let ctx = || format!("{}: cannot write the run", path.display());
    let mut bag = BagWriter::create(path, BagWriterOptions::default()).with_context(ctx)?;
    let qos = OfferedQos::reliable(2000).transient_local();
    let gyro = bag.add_topic::<Imu>(&format!("/{}", topics::GYRO), qos)?;
    let joints = bag.add_topic::<JointState>(
        &format!("/{}", topics::JOINT_STATES),
        OfferedQos::reliable(100),
    )?;
    let effort = bag.add_topic::<Float64MultiArray>(&format!("/{}", topics::EFFORT), qos)?;
    let los = bag.add_topic::<LosError>(&format!("/{}", topics::LOS_ERROR), qos)?;
    let (pan, tilt) = (&runs[0].trace, &runs[1].trace);
    let dt = 1.0 / loop_rate_hz;
    let mut base_angle = [0.0f64; 2];
    for k in 0..pan.los_rad.len() {
        let t_ns = (k as f64 * 1e9 / loop_rate_hz).round() as i64;
        let header = |frame: &str| Header {
            stamp: Time::from_nanos(t_ns).unwrap_or_default(),
            frame_id: frame.into(),
        };
        if k > 0 {
            // The base's own angle, trapezoid at the loop rate: joint angle = LOS − base angle.
            for (angle, tr) in base_angle.iter_mut().zip([pan, tilt]) {
                *angle += 0.5 * (tr.base_rate_rad_s[k - 1] + tr.base_rate_rad_s[k]) * dt;
            }
        }
        let imu = Imu::angular_rate_only(
            header("gimbal_payload"),
            [0.0, tilt.gyro_rad_s[k], pan.gyro_rad_s[k]],
        );
        bag.write(gyro, t_ns, t_ns, &imu)?;
        bag.write(
            joints,
            t_ns,
            t_ns,
            &JointState {
                header: header(""),
                name: vec!["pan".into(), "tilt".into()],
                position: vec![
                    pan.los_rad[k] - base_angle[0],
                    tilt.los_rad[k] - base_angle[1],
                ],
                velocity: vec![
                    pan.rate_rad_s[k] - pan.base_rate_rad_s[k],
                    tilt.rate_rad_s[k] - tilt.base_rate_rad_s[k],
                ],
                effort: vec![pan.torque_nm[k], tilt.torque_nm[k]],
            },
        )?;
        bag.write(
            effort,
            t_ns,
            t_ns,
            &Float64MultiArray::from_data(vec![pan.torque_nm[k], tilt.torque_nm[k]]),
        )?;
        bag.write(
            los,
            t_ns,
            t_ns,
            &LosError {
                header: header("gimbal_payload"),
                pan_rad: pan.los_rad[k],
                tilt_rad: tilt.los_rad[k],
            },
        )?;
    }
    Ok(bag.finish().with_context(ctx)?.message_count)
}
