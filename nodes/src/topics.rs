//! Topic names (relative, so `__ns:=` moves the whole suite), message types and QoS of the suite.
//! The README's topic table is this file.

use ros2_client::QosProfile;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};

/// Drone body angular rate (`sensor_msgs/msg/Imu`, frame `base_link`, x roll, y pitch, z yaw).
pub const BASE_IMU: &str = "disturbance/imu";
/// Payload gyro of the gimbal (`sensor_msgs/msg/Imu`, frame `gimbal_payload`: z pan, y tilt).
pub const GYRO: &str = "gimbal/gyro";
/// Pan and tilt joints (`sensor_msgs/msg/JointState`: position, velocity relative to the base,
/// effort applied).
pub const JOINT_STATES: &str = "gimbal/joint_states";
/// Motor torque command (`std_msgs/msg/Float64MultiArray`, [pan, tilt] N·m), the convention of
/// ros2_control's effort forward command controller (remap to `/<controller>/commands`).
pub const EFFORT: &str = "gimbal/effort_command";
/// Optional inertial rate command of the payload (`std_msgs/msg/Float64MultiArray`,
/// [pan, tilt] rad/s).
pub const RATE_COMMAND: &str = "gimbal/rate_command";
/// True LOS error from the simulator (`eots_msgs/msg/LosError`).
pub const LOS_ERROR: &str = "gimbal/los_error";
/// Running LOS statistics per axis (`eots_msgs/msg/LosStatistics`).
pub const LOS_STATISTICS: &str = "los/statistics";
/// Running PSD of the LOS error per axis (`eots_msgs/msg/PsdFrame`).
pub const LOS_PSD: &str = "los/psd";
/// Simulation time (`rosgraph_msgs/msg/Clock`), published by the plant in lockstep mode.
pub const CLOCK: &str = "/clock";
/// PX4's body rate over the uXRCE-DDS bridge (`px4_msgs/msg/VehicleAngularVelocity`).
pub const PX4_ANGULAR_VELOCITY: &str = "/fmu/out/vehicle_angular_velocity";

/// Streams the loop runs on (disturbance, gyro, effort): reliable so lockstep and the LOS
/// figures lose nothing, transient-local so a node that matches late still gets the first
/// samples. A reliable writer also serves best-effort readers such as rclpy's
/// `qos_profile_sensor_data`. `on_sim_time` picks how long a write may wait for a slow reliable
/// reader: in lockstep nothing may be dropped, so up to a second; on the wall clock a loop must
/// not stall behind a slow subscriber, so 2 ms, after which that sample is dropped.
pub fn loop_stream(on_sim_time: bool) -> QosProfile {
    let max_blocking = if on_sim_time {
        std::time::Duration::from_secs(1)
    } else {
        std::time::Duration::from_millis(2)
    };
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(max_blocking))
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 2000 })
}

/// Everything else we publish: reliable, volatile, keep last 100 (rclpy's default subscriber
/// matches it).
pub fn reliable() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 100 })
}

/// ROS's sensor-data profile (best effort, volatile, keep last 5): what PX4's bridge offers, so
/// a relay subscribing `/fmu/out/...` must ask no more.
pub fn sensor_data() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

/// A reader that accepts what a reliable writer offers and keeps a deep queue.
pub fn reliable_reader(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// The reader side of [`loop_stream`].
pub fn loop_stream_reader() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 100_000 })
}
