//! ROS 2 messages for EOTS line-of-sight work, standard ones and the project's own, with CDR
//! exactly as ROS 2 writes it, so bags can be read and written without a ROS install.
//!
//! Each type mirrors its `.msg` file field for field and carries its ROS name, its `.msg` text
//! and its RIHS01 type hash; [`ros2msg_schema`] gives the complete definition rosbag2 stores in
//! an MCAP schema record. [`encode_cdr`] and [`decode_cdr`] add and check the 4-byte
//! encapsulation header, with alignment counted after it as ROS 2 does.
//!
//! ```
//! use eots_msgs::{decode_cdr, encode_cdr, RosMessage};
//! use eots_msgs::builtin_interfaces::Time;
//! use eots_msgs::sensor_msgs::Imu;
//! use eots_msgs::std_msgs::Header;
//!
//! let header = Header { stamp: Time::from_nanos(1_403_715_273_262_142_976)?, frame_id: "imu0".into() };
//! let imu = Imu::angular_rate_only(header, [0.01, -0.02, 0.3]);
//!
//! let bytes = encode_cdr(&imu);
//! assert_eq!(bytes[..4], [0x00, 0x01, 0x00, 0x00]); // little-endian plain CDR
//! let back: Imu = decode_cdr(&bytes)?;
//! assert_eq!(back, imu);
//! assert_eq!(back.header.stamp.to_nanos(), 1_403_715_273_262_142_976);
//!
//! // A short buffer is an error, never a panic.
//! assert!(decode_cdr::<Imu>(&bytes[..40]).is_err());
//!
//! assert_eq!(Imu::TYPE_NAME, "sensor_msgs/msg/Imu");
//! assert!(Imu::ros2msg_schema().contains("MSG: std_msgs/Header\n"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Packages
//!
//! - [`builtin_interfaces`], [`std_msgs`], [`geometry_msgs`], [`sensor_msgs`] (`Imu`,
//!   `JointState`), [`rosgraph_msgs`] (`Clock`): standard ROS 2 Jazzy types.
//!   [`std_msgs::Float64MultiArray`] is the effort command of ros2_control's forward command
//!   controller.
//! - [`px4_msgs`] (`VehicleAngularVelocity`, `VehicleAttitude`): PX4's body rate and attitude,
//!   as its uXRCE-DDS bridge publishes them.
//! - [`eots_msgs`]: this project's own interface package, below.
//!
//! ## The `eots_msgs` package
//!
//! This crate's directory is also a colcon-buildable ROS 2 interface package, `eots_msgs`
//! (`package.xml`, `CMakeLists.txt`, `msg/`), so nodes in C++ or Python get the same types:
//!
//! | type | content |
//! |---|---|
//! | [`eots_msgs::IdentificationSample`] | one period of a bench identification experiment: phase, torque, rate, angle |
//! | [`eots_msgs::LosError`] | the simulator's true LOS error about pan and tilt, rad |
//! | [`eots_msgs::LosStatistics`] | one axis's windowed jitter RMS, peak and mean; gap and rejection counts |
//! | [`eots_msgs::PsdFrame`] | one-sided Welch PSD of one axis's LOS error, rad²/Hz |
//!
//! The structs embed the `msg/*.msg` files themselves. ROS installs no type hash for them, so
//! `tools/type_hashes.py` computes it with ROS 2's own generator.

pub mod builtin_interfaces;
mod cdr;
pub mod definition;
pub mod eots_msgs;
pub mod geometry_msgs;
pub mod px4_msgs;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;

pub use cdr::{
    CDR_BE_ID, CDR_LE_HEADER, CDR_LE_ID, CdrError, MAX_TRAILING_PADDING, decode_cdr, encode_cdr,
    try_encode_cdr,
};
pub use definition::ros2msg_schema;

use serde::{Serialize, de::DeserializeOwned};

/// What a bag writer or reader needs to know about a message type besides its fields.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// Full ROS name, `pkg/msg/Type`, as in rosbag2 topic metadata and MCAP schema names.
    const TYPE_NAME: &'static str;
    /// The type's own `.msg` text, verbatim from the package that defines it (ROS 2 Jazzy for
    /// the standard types).
    const MSG_DEFINITION: &'static str;
    /// RIHS01 type description hash, as rosbag2 writes it to `topic_type_hash`.
    const TYPE_HASH: &'static str;

    /// The complete `ros2msg` definition (this type and every type it uses), laid out as
    /// rosbag2 writes it into MCAP schema records.
    fn ros2msg_schema() -> String {
        // Every type implementing this trait here has all its dependencies in the table; the
        // test `every_type_has_a_complete_schema` holds that.
        definition::ros2msg_schema(Self::TYPE_NAME)
            .unwrap_or_else(|| panic!("{} lacks a dependency definition", Self::TYPE_NAME))
    }
}

macro_rules! ros_message {
    ($($ty:ty),*) => {$(
        impl RosMessage for $ty {
            const TYPE_NAME: &'static str = <$ty>::TYPE_NAME;
            const MSG_DEFINITION: &'static str = <$ty>::MSG_DEFINITION;
            const TYPE_HASH: &'static str = <$ty>::TYPE_HASH;
        }
    )*};
}

ros_message!(
    builtin_interfaces::Time,
    std_msgs::Header,
    std_msgs::Float64MultiArray,
    std_msgs::MultiArrayLayout,
    std_msgs::MultiArrayDimension,
    geometry_msgs::Vector3,
    geometry_msgs::Quaternion,
    geometry_msgs::Vector3Stamped,
    sensor_msgs::Imu,
    sensor_msgs::JointState,
    rosgraph_msgs::Clock,
    px4_msgs::VehicleAngularVelocity,
    px4_msgs::VehicleAttitude,
    eots_msgs::IdentificationSample,
    eots_msgs::ImuBatch,
    eots_msgs::LosError,
    eots_msgs::LosStatistics,
    eots_msgs::PsdFrame
);

/// The RIHS01 type hash of the message type `type_name` (`pkg/msg/Type`), for every type this
/// crate defines; `None` for a type it does not know. Endpoints announce it in discovery.
pub fn type_hash(type_name: &str) -> Option<&'static str> {
    macro_rules! lookup {
        ($($ty:ty),*) => {
            $(if type_name == <$ty as RosMessage>::TYPE_NAME {
                return Some(<$ty as RosMessage>::TYPE_HASH);
            })*
        };
    }
    lookup!(
        builtin_interfaces::Time,
        std_msgs::Header,
        std_msgs::Float64MultiArray,
        std_msgs::MultiArrayLayout,
        std_msgs::MultiArrayDimension,
        geometry_msgs::Vector3,
        geometry_msgs::Quaternion,
        geometry_msgs::Vector3Stamped,
        sensor_msgs::Imu,
        sensor_msgs::JointState,
        rosgraph_msgs::Clock,
        px4_msgs::VehicleAngularVelocity,
        px4_msgs::VehicleAttitude,
        eots_msgs::IdentificationSample,
        eots_msgs::ImuBatch,
        eots_msgs::LosError,
        eots_msgs::LosStatistics,
        eots_msgs::PsdFrame
    );
    None
}

/// The complete `ros2msg` schema text of `sensor_msgs/msg/Imu`, what an MCAP schema record for
/// an Imu channel holds.
pub fn imu_ros2msg_schema() -> String {
    <sensor_msgs::Imu as RosMessage>::ros2msg_schema()
}
