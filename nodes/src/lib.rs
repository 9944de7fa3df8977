//! The ROS 2 node suite over `ros2-client` (pure-Rust DDS, no ROS install): shared plumbing for
//! the executables in `src/bin/` — ROS arguments and parameter files, the DDS context as rclpy
//! would make it, topic names and QoS, sim time, and the gimbal config. The numerics live in
//! `eots-core`; each node is a thin loop over it.

pub mod config;
pub mod input_guard;
pub mod params;
pub mod ros_args;
pub mod runtime;
pub mod sim_time;
pub mod topics;
pub mod wait;
