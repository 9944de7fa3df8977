//! The plan of a run: every node in start order with every parameter it gets and where that
//! comes from, the run folder and its files.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::config::{
    LaunchConfig, NodeEntry, RecordConfig, RestartPolicy, TimeMode, default_max_restarts,
};
use anyhow::{Context, Result};
use eots_nodes::contract::registry::{self, LaunchParam};
use serde::Serialize;

/// Where node `name` of the run writes its `stats_path` JSON.
pub(super) fn stats_path(run_dir: &Path, name: &str) -> String {
    run_dir
        .join(format!("{name}.stats.json"))
        .display()
        .to_string()
}

/// Where a node parameter of a run comes from (`eots launch --check --json` prints it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum ParamOrigin {
    /// Written under the node's `parameters` in the launch config.
    Config,
    /// Added by `eots launch` from the config's other fields, unless `parameters` sets it:
    /// `use_sim_time` and `lockstep` (from `time`), `duration_s`, `config_file` (from
    /// `gimbal_config`), the implicit recorder's `topics` (from `record.topics`).
    Launcher,
    /// Added by `eots launch`, unless `parameters` sets it: a file in this run's folder
    /// (`summary_path`, `stats_path`, the recorder's `path`), which only this launcher makes.
    RunFolder,
}

#[derive(Debug, Clone)]
pub(super) struct ResolvedParam {
    pub(super) value: serde_yaml_ng::Value,
    pub(super) origin: ParamOrigin,
}

/// A node as `eots launch` starts it: its entry, name and every parameter it is given.
#[derive(Debug, Clone)]
pub(super) struct ResolvedNode {
    pub(super) entry: NodeEntry,
    pub(super) name: String,
    /// Not in the config's `nodes`: the recorder `eots launch` adds when `record` is on.
    pub(super) implicit: bool,
    pub(super) params: BTreeMap<String, ResolvedParam>,
}

/// The files of one run's folder that the nodes are told about.
pub(super) struct RunPaths {
    pub(super) run_dir: PathBuf,
    pub(super) summary: PathBuf,
    pub(super) bag: PathBuf,
}

/// Placeholder of the run folder in `eots launch --check --json`, which makes none.
pub(super) const RUN_DIR_PLACEHOLDER: &str = "{run_dir}";
/// Placeholder of the run folder's name (`run-<date>-<time>`) inside `record.bag_dir`.
pub(super) const RUN_NAME_PLACEHOLDER: &str = "{run_name}";

/// The nodes of a run in start order (consumers first, the source last) with every parameter
/// they get: the one place that decides it, for [`run`] and for `--check --json` alike.
pub(super) fn resolve_nodes(
    cfg: &LaunchConfig,
    record: Option<&RecordConfig>,
    gimbal_config: &str,
    duration_s: f64,
    paths: &RunPaths,
) -> Result<Vec<ResolvedNode>> {
    let lockstep = cfg.time == TimeMode::Lockstep;
    let mut entries: Vec<(NodeEntry, bool)> =
        cfg.nodes.iter().map(|n| (n.clone(), false)).collect();
    if record.is_some() {
        if !cfg.nodes.iter().any(|n| n.executable == "recorder") {
            entries.insert(
                0,
                // Restarted like a loop node: it goes on in a new file of the same bag.
                (
                    NodeEntry {
                        executable: "recorder".into(),
                        name: None,
                        restart: RestartPolicy::OnFailure,
                        max_restarts: default_max_restarts(),
                        parameters: BTreeMap::new(),
                    },
                    true,
                ),
            );
        }
    } else {
        entries.retain(|(n, _)| n.executable != "recorder");
    }
    let mut out = Vec::new();
    for (entry, implicit) in entries {
        let name = entry.name.clone().unwrap_or(entry.executable.clone());
        let mut params: BTreeMap<String, ResolvedParam> = entry
            .parameters
            .iter()
            .map(|(k, v)| {
                let p = ResolvedParam {
                    value: v.clone(),
                    origin: ParamOrigin::Config,
                };
                (k.clone(), p)
            })
            .collect();
        let mut set = |k: &str, v: serde_yaml_ng::Value, origin: ParamOrigin| {
            params
                .entry(k.to_string())
                .or_insert(ResolvedParam { value: v, origin });
        };
        use ParamOrigin::{Launcher, RunFolder};
        set("use_sim_time", lockstep.into(), Launcher);
        let spec = registry::node(&entry.executable)
            .ok_or_else(|| anyhow::anyhow!("unknown node executable {:?}", entry.executable))?;
        for &param in spec.launch_params {
            let (value, origin) = match param {
                LaunchParam::ConfigFile => (gimbal_config.into(), Launcher),
                LaunchParam::Lockstep => (lockstep.into(), Launcher),
                LaunchParam::DurationS => (duration_s.into(), Launcher),
                LaunchParam::StatsPath => (stats_path(&paths.run_dir, &name).into(), RunFolder),
                LaunchParam::SummaryPath => (paths.summary.display().to_string().into(), RunFolder),
                LaunchParam::BagPath => (paths.bag.display().to_string().into(), RunFolder),
                // Only the recorder the launcher adds records `record.topics`; one the config
                // lists records what its own `parameters` say.
                LaunchParam::RecordTopics => match record.filter(|_| implicit) {
                    Some(r) => (serde_yaml_ng::to_value(&r.topics)?, Launcher),
                    None => continue,
                },
            };
            set(param.name(), value, origin);
        }
        out.push(ResolvedNode {
            entry,
            name,
            implicit,
            params,
        });
    }
    Ok(out)
}

/// A ROS 2 parameters file for one node.
pub(super) fn write_params(
    path: &Path,
    node: &str,
    params: &BTreeMap<String, serde_yaml_ng::Value>,
) -> Result<()> {
    let mut inner = serde_yaml_ng::Mapping::new();
    for (k, v) in params {
        inner.insert(k.clone().into(), v.clone());
    }
    let mut section = serde_yaml_ng::Mapping::new();
    section.insert("ros__parameters".into(), inner.into());
    let mut doc = serde_yaml_ng::Mapping::new();
    doc.insert(format!("/{node}").into(), section.into());
    std::fs::write(path, serde_yaml_ng::to_string(&doc)?)
        .with_context(|| path.display().to_string())
}

/// The run folder's time stamp, UTC: `YYYYMMDD-HHMMSS`.
pub(super) fn utc_stamp() -> String {
    jiff::Timestamp::now().strftime("%Y%m%d-%H%M%S").to_string()
}
