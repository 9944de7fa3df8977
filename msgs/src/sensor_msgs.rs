//! `sensor_msgs`: the IMU and joint state messages.

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;
use crate::geometry_msgs::{Quaternion, Vector3};
use crate::std_msgs::Header;

/// `sensor_msgs/msg/Imu`.
///
/// Covariances are fixed `[f64; 9]` arrays (row major about x, y, z), as in the `.msg` file: CDR
/// writes a fixed array without a length prefix, so a `Vec` would encode differently.
/// `*_covariance[0] = -1` means "this estimate is not provided".
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: Vector3,
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: Vector3,
    pub linear_acceleration_covariance: [f64; 9],
}

impl Imu {
    pub const TYPE_NAME: &'static str = "sensor_msgs/msg/Imu";
    pub const MSG_DEFINITION: &'static str = include_str!("../definitions/sensor_msgs/msg/Imu.msg");
    /// RIHS01 type description hash (ROS 2 Iron and later), as in rosbag2's `topic_type_hash`.
    pub const TYPE_HASH: &'static str =
        "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b";

    /// An Imu carrying only an angular rate: orientation and linear acceleration are marked
    /// unknown (`covariance[0] = -1`), the angular velocity covariance is all zero ("unknown"
    /// in the `.msg` file's words, but the rate itself is valid).
    pub fn angular_rate_only(header: Header, xyz_rad_s: [f64; 3]) -> Imu {
        let mut unknown = [0.0; 9];
        unknown[0] = -1.0;
        Imu {
            header,
            orientation: Quaternion::default(),
            orientation_covariance: unknown,
            angular_velocity: Vector3 {
                x: xyz_rad_s[0],
                y: xyz_rad_s[1],
                z: xyz_rad_s[2],
            },
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: Vector3::default(),
            linear_acceleration_covariance: unknown,
        }
    }

    /// The header stamp and the angular velocity of a CDR-encoded Imu, read from their places
    /// without decoding the rest: what a reader of a long bag needs from each of millions of
    /// messages. `None` unless the buffer is a well-formed little-endian Imu of the length
    /// [`decode_cdr`](crate::decode_cdr) accepts (so a caller falls back to it, and to its
    /// error, for anything else: big-endian, a bad frame id, a wrong length).
    pub fn stamp_and_rate_from_cdr(bytes: &[u8]) -> Option<(Time, [f64; 3])> {
        let (header, body) = bytes.split_first_chunk::<4>()?;
        if [header[0], header[1]] != crate::cdr::CDR_LE_ID {
            return None;
        }
        let u32_at = |at: usize| Some(u32::from_le_bytes(*body.get(at..at + 4)?.first_chunk()?));
        let f64_at = |at: usize| Some(f64::from_le_bytes(*body.get(at..at + 8)?.first_chunk()?));
        let sec = u32_at(0)? as i32;
        let nanosec = u32_at(4)?;
        // frame_id: length (with its NUL), then the bytes; the doubles align to 8 after it.
        let len = u32_at(8)? as usize;
        let frame = body.get(12..12usize.checked_add(len)?)?;
        let (nul, text) = frame.split_last()?;
        if *nul != 0 || std::str::from_utf8(text).is_err() {
            return None;
        }
        let after_frame = (12 + len).next_multiple_of(8);
        // orientation (4 doubles) and its covariance (9) before the rate; after it the rate's
        // covariance (9), the acceleration (3) and its covariance (9).
        let rate_at = after_frame + 13 * 8;
        let end = rate_at + (3 + 9 + 3 + 9) * 8;
        if body.len() < end || body.len() - end > crate::cdr::MAX_TRAILING_PADDING {
            return None;
        }
        let rate = [
            f64_at(rate_at)?,
            f64_at(rate_at + 8)?,
            f64_at(rate_at + 16)?,
        ];
        Some((Time { sec, nanosec }, rate))
    }

    /// An Imu carrying an attitude (`x, y, z, w`, body to world) and the angular rate; the
    /// attitude's covariance all zero ("known, covariance unknown"), linear acceleration marked
    /// unknown.
    pub fn attitude_and_rate(header: Header, xyzw: [f64; 4], xyz_rad_s: [f64; 3]) -> Imu {
        let mut imu = Imu::angular_rate_only(header, xyz_rad_s);
        imu.orientation = Quaternion {
            x: xyzw[0],
            y: xyzw[1],
            z: xyzw[2],
            w: xyzw[3],
        };
        imu.orientation_covariance = [0.0; 9];
        imu
    }
}

/// `sensor_msgs/msg/JointState`: position, velocity and effort of named joints (the gimbal's
/// pan and tilt axes), as ros2_control's joint state broadcaster publishes them.
///
/// The arrays are parallel to `name`; any of them may be empty when not measured. Units are
/// rad, rad/s and N·m for revolute joints.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

impl JointState {
    pub const TYPE_NAME: &'static str = "sensor_msgs/msg/JointState";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/sensor_msgs/msg/JointState.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e";
}
