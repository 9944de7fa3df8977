//! `px4_msgs`: PX4's uORB messages as its uXRCE-DDS bridge publishes them to ROS 2.

use serde::{Deserialize, Serialize};

/// `px4_msgs/msg/VehicleAngularVelocity` (PX4 v1.14 and later): the bias-corrected body rate
/// the flight controller's rate loop uses, `/fmu/out/vehicle_angular_velocity` on the uXRCE-DDS
/// bridge.
///
/// Times are microseconds since the flight controller booted, not ROS time. Body axes are
/// FRD (forward, right, down), not ROS's FLU: the same rate in FLU has y and z negated.
/// `f32` fixed arrays, as in the `.msg` file (CDR writes them without a length prefix).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct VehicleAngularVelocity {
    /// When PX4 published the message, µs since boot.
    pub timestamp: u64,
    /// When the gyro sample it is based on was taken, µs since boot.
    pub timestamp_sample: u64,
    /// Angular velocity about FRD x, y, z, rad/s.
    pub xyz: [f32; 3],
    /// Angular acceleration about FRD x, y, z, rad/s².
    pub xyz_derivative: [f32; 3],
}

impl VehicleAngularVelocity {
    pub const TYPE_NAME: &'static str = "px4_msgs/msg/VehicleAngularVelocity";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/px4_msgs/msg/VehicleAngularVelocity.msg");
    /// px4_msgs ships no type description; computed from the `.msg` file by
    /// `tools/type_hashes.py` with ROS 2's rosidl_generator_type_description.
    pub const TYPE_HASH: &'static str =
        "RIHS01_a9085b1ed1b428c4e7a6c7f5564f3c0b026de1c5791c3362dd1982092a7699da";
}

/// `px4_msgs/msg/VehicleAttitude` (PX4 v1.14 and v1.15 fields): the estimator's attitude,
/// `/fmu/out/vehicle_attitude` on the uXRCE-DDS bridge.
///
/// `q` is `[w, x, y, z]`, the rotation from the FRD body frame to the NED earth frame; ROS's
/// is FLU body to ENU world (REP 103), see `eots_nodes::contract::axes::px4_attitude_to_ros`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct VehicleAttitude {
    /// When PX4 published the message, µs since boot.
    pub timestamp: u64,
    /// When the data it is based on was taken, µs since boot.
    pub timestamp_sample: u64,
    /// FRD body to NED earth, `[w, x, y, z]`.
    pub q: [f32; 4],
    /// How much `q` changed at the last estimator reset.
    pub delta_q_reset: [f32; 4],
    /// Counts the estimator's resets of `q`.
    pub quat_reset_counter: u8,
}

impl VehicleAttitude {
    pub const TYPE_NAME: &'static str = "px4_msgs/msg/VehicleAttitude";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/px4_msgs/msg/VehicleAttitude.msg");
    /// Computed from the `.msg` file by `tools/type_hashes.py`, as for
    /// [`VehicleAngularVelocity`].
    pub const TYPE_HASH: &'static str =
        "RIHS01_9af74ac6c01335f3a8612e3579d4eaa89a9d81550d933ed057f5d6252dc7e50c";
}
