//! Integration tests of `eots-cli`: the `eots` command, run as a user runs it.
//!
//! One test binary per crate (one link, one process start per test under nextest); each
//! file below is one subject.

mod common;

mod bad_input;
mod faults;
mod fuzz_parsers;
mod gimbal;
mod identify_live;
mod launch;
mod launch_check_json;
mod recover_corpus;
mod resampling;
mod snapshots;
mod standardize;
mod synth;
mod write_failures;
