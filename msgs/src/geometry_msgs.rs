//! `geometry_msgs`: vectors and orientations.

use serde::{Deserialize, Serialize};

use crate::std_msgs::Header;

/// `geometry_msgs/msg/Vector3`. In an Imu message: rad/s or m/s^2 about/along body x, y, z.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vector3 {
    pub const TYPE_NAME: &'static str = "geometry_msgs/msg/Vector3";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/geometry_msgs/msg/Vector3.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d";
}

/// `geometry_msgs/msg/Quaternion`, x y z w.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Quaternion {
    pub const TYPE_NAME: &'static str = "geometry_msgs/msg/Quaternion";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/geometry_msgs/msg/Quaternion.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684";
}

/// The identity rotation, as the `.msg` file's defaults (`w 1`) make it in ROS 2.
impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Vector3Stamped`: a vector in `header.frame_id` at `header.stamp`. The suite
/// sends angles in it: a tracker's LOS error (rad, about the payload's axes: z pan, y tilt) and
/// a commanded LOS (a direction in the world frame).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3Stamped {
    pub header: Header,
    pub vector: Vector3,
}

impl Vector3Stamped {
    pub const TYPE_NAME: &'static str = "geometry_msgs/msg/Vector3Stamped";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/geometry_msgs/msg/Vector3Stamped.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a";
}
