//! Integration tests of `eots-nodes`: the node binaries over DDS (each test in its own process: nextest; own ROS_DOMAIN_ID).
//!
//! One test binary per crate (one link, one process start per test under nextest); each
//! file below is one subject.

mod common;

mod analyzer_gyro;
mod controller_guard;
mod identification;
mod lockstep_late_reader;
mod los_command;
mod recorder_crash;
mod relay_px4;
mod replay;
mod replay_roundtrip;
mod synth_attitude;
mod synth_batches;
