//! The gimbal config a node runs on: its `config_file` parameter ("" for the embedded paper
//! config), read through the loader the CLI uses.

use std::path::Path;

pub use eots_io::LoadedConfig;

use crate::ros_args::RosArgs;

pub fn load(path: &str) -> Result<LoadedConfig, String> {
    eots_io::load_gimbal_config((!path.is_empty()).then_some(Path::new(path)))
}

/// The `-p`/`--params-file` values of the command line, read before the node starts (the node's
/// start reports a bad command line with the full story; here it only means "none").
pub fn args_parameters(
    node_name: &str,
) -> std::collections::BTreeMap<String, ros2_client::ParameterValue> {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    crate::ros_args::parse(&argv, node_name)
        .map(|a| a.parameters)
        .unwrap_or_default()
}

/// The config named by the `config_file` parameter of the command line, read before the node
/// starts because the config gives the other parameters their defaults.
pub fn load_from_args(node_name: &str) -> Result<LoadedConfig, String> {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    // A bad command line is reported by the node's start with the full story; here it only
    // means "no config_file given".
    let args: RosArgs = crate::ros_args::parse(&argv, node_name).unwrap_or_default();
    match args.parameters.get("config_file") {
        Some(ros2_client::ParameterValue::String(s)) => load(s),
        _ => load(""),
    }
}
