//! Integration tests of `eots-msgs`: CDR bytes as ROS 2 writes them.
//!
//! One test binary per crate (one link, one process start per test under nextest); each
//! file below is one subject.

mod cdr;
mod every_type;
mod rclpy_bytes;
mod real_bags;
