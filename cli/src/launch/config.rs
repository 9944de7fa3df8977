//! The launch config (`eots-launch/1`): what a run is, as the YAML file says it.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Result, bail};
use eots_nodes::contract::registry::{self};
use serde::{Deserialize, Serialize};

/// The default launch config, built in so that `eots launch` needs no files.
pub(super) const DEFAULT_LAUNCH: &str = include_str!("../../../launch_configs/paper_launch.yaml");

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeMode {
    Lockstep,
    Realtime,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    #[default]
    Never,
    OnFailure,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NodeEntry {
    pub(super) executable: String,
    /// Node name (default: the executable's).
    pub(super) name: Option<String>,
    #[serde(default)]
    pub(super) restart: RestartPolicy,
    #[serde(default = "default_max_restarts")]
    pub(super) max_restarts: u32,
    #[serde(default)]
    pub(super) parameters: BTreeMap<String, serde_yaml_ng::Value>,
}

pub(super) fn default_max_restarts() -> u32 {
    3
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RecordConfig {
    #[serde(default = "yes")]
    pub(super) enabled: bool,
    #[serde(default = "default_out_dir")]
    pub(super) out_dir: PathBuf,
    #[serde(default)]
    pub(super) topics: Vec<String>,
    /// Folder the bag goes in (a run folder of its own inside it), instead of the run folder:
    /// e.g. a data disk, so a full one stops the recording and nothing else.
    pub(super) bag_dir: Option<PathBuf>,
}

pub(super) fn yes() -> bool {
    true
}

pub(super) fn default_out_dir() -> PathBuf {
    PathBuf::from("bags")
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LaunchConfig {
    pub(super) format: String,
    #[serde(default)]
    pub(super) description: String,
    /// Gimbal config, relative to the launch file.
    pub(super) gimbal_config: String,
    pub(super) time: TimeMode,
    pub(super) duration_s: f64,
    #[serde(default = "default_range")]
    pub(super) discovery_range: String,
    /// ROS_DOMAIN_ID of every node (default: the environment's): runs on one machine that must
    /// not hear each other need different domains.
    pub(super) domain_id: Option<u16>,
    #[serde(default = "default_shutdown_timeout")]
    pub(super) shutdown_timeout_s: f64,
    pub(super) record: Option<RecordConfig>,
    pub(super) nodes: Vec<NodeEntry>,
}

pub(super) fn default_range() -> String {
    "localhost".into()
}

pub(super) fn default_shutdown_timeout() -> f64 {
    10.0
}

impl LaunchConfig {
    pub(super) fn parse(text: &str, name: &str) -> Result<Self> {
        let cfg: LaunchConfig =
            serde_yaml_ng::from_str(text).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        if cfg.format != "eots-launch/1" {
            bail!("{name}: format is {:?}, expected eots-launch/1", cfg.format);
        }
        if !(cfg.duration_s.is_finite() && cfg.duration_s > 0.0 && cfg.duration_s <= MAX_DURATION_S)
        {
            bail!(
                "{name}: duration_s must be in (0, {MAX_DURATION_S:e}] s (got {})",
                cfg.duration_s
            );
        }
        // Applied with Duration::from_secs_f64 at shutdown, which panics on a negative, NaN or
        // overflowing value: refuse it before any node starts.
        if !(cfg.shutdown_timeout_s.is_finite() && (0.0..=3600.0).contains(&cfg.shutdown_timeout_s))
        {
            bail!(
                "{name}: shutdown_timeout_s must be in [0, 3600] s (got {})",
                cfg.shutdown_timeout_s
            );
        }
        if cfg.domain_id.is_some_and(|d| d > 232) {
            bail!("{name}: domain_id must be 0..232");
        }
        if !["localhost", "subnet"].contains(&cfg.discovery_range.as_str()) {
            bail!("{name}: discovery_range must be localhost or subnet");
        }
        for n in &cfg.nodes {
            if registry::node(&n.executable).is_none() {
                bail!(
                    "{name}: nodes: unknown executable {:?} (one of {})",
                    n.executable,
                    registry::executables().collect::<Vec<_>>().join(", ")
                );
            }
        }
        for needed in registry::NODES.iter().filter(|n| n.loop_member) {
            let needed = needed.executable;
            if !cfg.nodes.iter().any(|n| n.executable == needed) {
                bail!(
                    "{name}: nodes: {needed} is missing (the loop needs source, plant, controller and analyzer)"
                );
            }
        }
        Ok(cfg)
    }
}

/// Longest run, s: what the plant accepts as its `duration_s` (about 116 days).
pub(super) const MAX_DURATION_S: f64 = 1e7;
