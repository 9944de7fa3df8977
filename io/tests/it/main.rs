//! Integration tests of `eots-io`: readers and writers over real and damaged files.
//!
//! One test binary per crate (one link, one process start per test under nextest); each
//! file below is one subject.

mod common;

mod bad_inputs;
mod bag_resume;
mod bag_split;
mod bag_writer;
mod bags;
mod imu_batch;
mod in_memory;
mod real_flights;
mod recover;
mod write_failures;
mod writer;
