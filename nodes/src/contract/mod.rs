//! What two sides must agree on, in one place: the nodes and the tools that read what they
//! write (`eots simulate --out`, `eots launch`, the recorder's bags, rclpy scripts).
//!
//! - [`topics`]: every topic's name, type and offered QoS, for the publishers and for the bags;
//! - [`axes`]: the pan/tilt ↔ `sensor_msgs/msg/Imu` mapping and the message builders of the
//!   gimbal's state (`gimbal/gyro`, `gimbal/joint_states`, `gimbal/los_error`);
//! - [`identification`]: a bench experiment's periods as `identification/samples` messages and
//!   back, and the identifier's report;
//! - [`registry`]: the node executables and the parameters a launcher gives them;
//! - [`reports`]: the stats files the nodes write and the launcher reads, typed, one spelling
//!   per stream.
//!
//! The random streams the nodes and the simulation share are `eots_core::streams`.

pub mod axes;
pub mod identification;
pub mod registry;
pub mod reports;
pub mod topics;
