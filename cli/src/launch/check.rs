//! `eots launch --check`: the plan of a run without running it.

use std::path::{Path, PathBuf};

use super::config::{LaunchConfig, RecordConfig, TimeMode};
use super::plan::{
    ParamOrigin, RUN_DIR_PLACEHOLDER, RUN_NAME_PLACEHOLDER, RunPaths, resolve_nodes,
};
use super::process::node_bin;
use anyhow::{Context, Result};

/// `eots launch --check`: what [`run`] would need before it spawns anything, and what each node
/// reads first (the gimbal config and its profile), without starting a node. With `--json`, the
/// nodes [`run`] would start, each with every parameter it would get and where that comes from
/// (the run folder's paths as [`RUN_DIR_PLACEHOLDER`]).
#[allow(clippy::too_many_arguments)]
pub(super) fn check(
    cfg: &LaunchConfig,
    name: &str,
    gimbal_config: &str,
    bin_dir: &Path,
    duration_s: f64,
    record: Option<&RecordConfig>,
    base_dir: Option<&Path>,
    json: bool,
) -> Result<()> {
    let gimbal = (!gimbal_config.is_empty()).then_some(Path::new(gimbal_config));
    let loaded = eots_io::load_gimbal_config(gimbal)
        .map_err(|e| anyhow::anyhow!("{name}: gimbal_config: {e}"))?;
    let run_dir = PathBuf::from(RUN_DIR_PLACEHOLDER);
    let bag = match record.and_then(|r| r.bag_dir.as_ref()) {
        None => run_dir.join("run.mcap"),
        Some(d) => match base_dir {
            Some(b) if d.is_relative() => b.join(d),
            _ => d.clone(),
        }
        .join(RUN_NAME_PLACEHOLDER)
        .join("run.mcap"),
    };
    let paths = RunPaths {
        summary: run_dir.join("summary.json"),
        run_dir,
        bag,
    };
    let nodes = resolve_nodes(cfg, record, gimbal_config, duration_s, &paths)?;
    let mut executables: Vec<&str> = nodes.iter().map(|n| n.entry.executable.as_str()).collect();
    executables.sort_unstable();
    executables.dedup();
    for exe in &executables {
        node_bin(bin_dir, exe).with_context(|| name.to_string())?;
    }
    if json {
        let nodes: Vec<serde_json::Value> = nodes
            .iter()
            .map(|n| {
                let params: serde_json::Map<String, serde_json::Value> = n
                    .params
                    .iter()
                    .map(|(k, p)| {
                        let v = serde_json::json!({
                            "value": p.value,
                            "origin": p.origin,
                            "implicit": p.origin != ParamOrigin::Config,
                        });
                        (k.clone(), v)
                    })
                    .collect();
                serde_json::json!({
                    "executable": n.entry.executable,
                    "name": n.name,
                    "implicit": n.implicit,
                    "restart": n.entry.restart,
                    "max_restarts": n.entry.max_restarts,
                    "parameters": params,
                })
            })
            .collect();
        let report = serde_json::json!({
            "config": name,
            "ok": true,
            "time": cfg.time,
            "duration_s": duration_s,
            "gimbal_config": gimbal_config,
            "gimbal_config_name": loaded.name,
            "record": record.is_some(),
            "run_dir": RUN_DIR_PLACEHOLDER,
            "nodes": nodes,
        });
        println!("{report}");
        return Ok(());
    }
    let time = match cfg.time {
        TimeMode::Lockstep => "lockstep",
        TimeMode::Realtime => "real time",
    };
    println!(
        "OK {name}: {time} for {duration_s} s, nodes {}, gimbal config {}",
        executables.join(", "),
        loaded.name
    );
    Ok(())
}
