//! The ROS 2 node suite over `ros2-client` (pure-Rust DDS, no ROS install): shared plumbing for
//! the executables in `src/bin/` — ROS arguments and parameter files, the DDS context as rclpy
//! would make it, sim time, and the gimbal config. [`contract`] holds what the nodes, the
//! `eots` command and the launcher must agree on (topics and QoS, axis mapping and message
//! building, the node registry, the stats files). The numerics live in `eots-core`; each node
//! is a thin loop over it.

pub mod base_stream;
pub mod config;
pub mod contract;
pub mod controller_inputs;
pub mod input_guard;
pub mod params;
pub mod plant;
pub mod ros_args;
pub mod runtime;
pub mod sim_time;
pub mod wait;
