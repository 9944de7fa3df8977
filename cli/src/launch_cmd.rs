//! `eots launch [LAUNCH.yaml]`: start the node suite, each node its own process with its
//! parameters, supervise it (exit codes, restart policy, clean shutdown on Ctrl-C), record the
//! run and print the LOS summary.
//!
//! A run gets its own folder (`<out_dir>/run-<UTC date>-<time>/`) holding the generated
//! parameter files, each node's log, the analyzer's `summary.json` and the recorder's bag.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::{Deserialize, Serialize};

/// The default launch config, built in so that `eots launch` needs no files.
const DEFAULT_LAUNCH: &str = include_str!("../../launch_configs/paper_launch.yaml");

#[derive(Args)]
pub struct LaunchArgs {
    /// Launch config YAML (`eots-launch/1`; default: the embedded launch_configs/paper_launch.yaml).
    pub config: Option<PathBuf>,
    /// Simulated (lockstep) or wall-clock (realtime) seconds, instead of the config's.
    #[arg(long = "duration", value_name = "S")]
    pub duration_s: Option<f64>,
    /// Where run folders go, instead of the config's record.out_dir.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// Do not record a bag.
    #[arg(long)]
    pub no_record: bool,
    /// Folder of the node executables (default: $EOTS_NODE_DIR, else beside this `eots` binary).
    #[arg(long, value_name = "DIR")]
    pub node_dir: Option<PathBuf>,
    /// Print one JSON object on stdout instead of tables.
    #[arg(long)]
    pub json: bool,
}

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
struct NodeEntry {
    executable: String,
    /// Node name (default: the executable's).
    name: Option<String>,
    #[serde(default)]
    restart: RestartPolicy,
    #[serde(default = "default_max_restarts")]
    max_restarts: u32,
    #[serde(default)]
    parameters: BTreeMap<String, serde_yaml_ng::Value>,
}

fn default_max_restarts() -> u32 {
    3
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RecordConfig {
    #[serde(default = "yes")]
    enabled: bool,
    #[serde(default = "default_out_dir")]
    out_dir: PathBuf,
    #[serde(default)]
    topics: Vec<String>,
}

fn yes() -> bool {
    true
}

fn default_out_dir() -> PathBuf {
    PathBuf::from("bags")
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct LaunchConfig {
    format: String,
    #[serde(default)]
    description: String,
    /// Gimbal config, relative to the launch file.
    gimbal_config: String,
    time: TimeMode,
    duration_s: f64,
    #[serde(default = "default_range")]
    discovery_range: String,
    /// ROS_DOMAIN_ID of every node (default: the environment's): runs on one machine that must
    /// not hear each other need different domains.
    domain_id: Option<u16>,
    #[serde(default = "default_shutdown_timeout")]
    shutdown_timeout_s: f64,
    record: Option<RecordConfig>,
    nodes: Vec<NodeEntry>,
}

fn default_range() -> String {
    "localhost".into()
}

fn default_shutdown_timeout() -> f64 {
    10.0
}

const KNOWN_NODES: [&str; 5] = [
    "disturbance_source",
    "gimbal_plant",
    "stabilization_controller",
    "los_analyzer",
    "recorder",
];

impl LaunchConfig {
    fn parse(text: &str, name: &str) -> Result<Self> {
        let cfg: LaunchConfig =
            serde_yaml_ng::from_str(text).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        if cfg.format != "eots-launch/1" {
            bail!("{name}: format is {:?}, expected eots-launch/1", cfg.format);
        }
        if !(cfg.duration_s.is_finite() && cfg.duration_s > 0.0) {
            bail!("{name}: duration_s must be > 0 s (got {})", cfg.duration_s);
        }
        if cfg.domain_id.is_some_and(|d| d > 232) {
            bail!("{name}: domain_id must be 0..232");
        }
        if !["localhost", "subnet"].contains(&cfg.discovery_range.as_str()) {
            bail!("{name}: discovery_range must be localhost or subnet");
        }
        for n in &cfg.nodes {
            if !KNOWN_NODES.contains(&n.executable.as_str()) {
                bail!(
                    "{name}: nodes: unknown executable {:?} (one of {})",
                    n.executable,
                    KNOWN_NODES.join(", ")
                );
            }
        }
        for needed in [
            "gimbal_plant",
            "stabilization_controller",
            "disturbance_source",
            "los_analyzer",
        ] {
            if !cfg.nodes.iter().any(|n| n.executable == needed) {
                bail!(
                    "{name}: nodes: {needed} is missing (the loop needs source, plant, controller and analyzer)"
                );
            }
        }
        Ok(cfg)
    }
}

/// A supervised node process.
struct Proc {
    entry: NodeEntry,
    name: String,
    params_file: PathBuf,
    child: Option<Child>,
    restarts: u32,
    exit_code: Option<i32>,
    /// Stopped by us (shutdown), not failed.
    stopping: bool,
}

/// Something the summary must tell.
#[derive(Debug, Serialize)]
struct Incident {
    t_s: f64,
    node: String,
    what: String,
}

fn node_bin(dir: &Path, exe: &str) -> Result<PathBuf> {
    let p = dir.join(exe);
    if !p.is_file() {
        bail!(
            "{}: node executable not found (build the suite: cargo build --release)",
            p.display()
        );
    }
    Ok(p)
}

/// A ROS 2 parameters file for one node.
fn write_params(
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

fn spawn(bin_dir: &Path, p: &mut Proc, logs: &Path, env: &[(String, String)]) -> Result<()> {
    let bin = node_bin(bin_dir, &p.entry.executable)?;
    let mut child = Command::new(&bin)
        .args(["--ros-args", "-r"])
        .arg(format!("__node:={}", p.name))
        .arg("--params-file")
        .arg(&p.params_file)
        .envs(env.iter().cloned())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot start {}", bin.display()))?;
    // Each line of the node's output goes to its log file and, prefixed, to our stderr.
    for (stream, suffix) in [
        (
            child
                .stdout
                .take()
                .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
            "out",
        ),
        (
            child
                .stderr
                .take()
                .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
            "err",
        ),
    ] {
        let Some(stream) = stream else { continue };
        let path = logs.join(format!("{}.{suffix}.log", p.name));
        let name = p.name.clone();
        std::thread::spawn(move || {
            let mut file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .ok();
            for line in BufReader::new(stream).lines().map_while(Result::ok) {
                if let Some(f) = file.as_mut() {
                    let _ = writeln!(f, "{line}");
                }
                if suffix == "err" {
                    eprintln!("[{name}] {line}");
                }
            }
        });
    }
    p.child = Some(child);
    p.exit_code = None;
    Ok(())
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on a pid we spawned and have not reaped yet, so it is still ours.
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

use libc::{SIGINT, SIGKILL};

/// Ask the named nodes to stop (SIGINT), wait up to `timeout`, then kill what is left.
fn stop(procs: &mut [Proc], names: &[&str], timeout: Duration) {
    for p in procs
        .iter_mut()
        .filter(|p| names.contains(&p.entry.executable.as_str()))
    {
        p.stopping = true;
        if let Some(c) = &p.child {
            signal(c, SIGINT);
        }
    }
    let until = Instant::now() + timeout;
    for p in procs
        .iter_mut()
        .filter(|p| names.contains(&p.entry.executable.as_str()))
    {
        if let Some(c) = p.child.as_mut() {
            loop {
                match c.try_wait() {
                    Ok(Some(status)) => {
                        p.exit_code = status.code();
                        break;
                    }
                    Ok(None) if Instant::now() < until => {
                        std::thread::sleep(Duration::from_millis(20))
                    }
                    _ => {
                        signal(c, SIGKILL);
                        let _ = c.wait();
                        p.exit_code = Some(-9);
                        break;
                    }
                }
            }
            p.child = None;
        }
    }
}

fn utc_stamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

pub fn run(args: &LaunchArgs) -> Result<()> {
    let (text, name, base_dir) = match &args.config {
        None => (
            DEFAULT_LAUNCH.to_string(),
            "embedded:launch_configs/paper_launch.yaml".to_string(),
            None,
        ),
        Some(p) => (
            std::fs::read_to_string(p)
                .with_context(|| format!("{}: cannot read launch config", p.display()))?,
            p.display().to_string(),
            Some(p.parent().unwrap_or(Path::new(".")).to_path_buf()),
        ),
    };
    let cfg = LaunchConfig::parse(&text, &name)?;
    let duration_s = args.duration_s.unwrap_or(cfg.duration_s);
    if !(duration_s.is_finite() && duration_s > 0.0) {
        bail!("--duration must be > 0 s (got {duration_s})");
    }
    // The gimbal config as an absolute path for the nodes; "" is the embedded paper config.
    let gimbal_config = match &base_dir {
        None => String::new(),
        Some(d) => {
            let p = d.join(&cfg.gimbal_config);
            p.canonicalize()
                .with_context(|| format!("{name}: gimbal_config {}", p.display()))?
                .display()
                .to_string()
        }
    };
    let bin_dir = match (&args.node_dir, std::env::var_os("EOTS_NODE_DIR")) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => PathBuf::from(d),
        (None, None) => std::env::current_exe()?
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    };
    let record = cfg.record.clone().filter(|r| r.enabled && !args.no_record);
    let out_root = match (&args.out_dir, &record, &base_dir) {
        (Some(d), _, _) => d.clone(),
        (None, Some(r), Some(b)) => b.join(&r.out_dir),
        _ => PathBuf::from("bags"),
    };
    let run_dir = out_root.join(format!("run-{}", utc_stamp()));
    let logs = run_dir.join("logs");
    std::fs::create_dir_all(&logs)
        .with_context(|| format!("{}: cannot create the run folder", run_dir.display()))?;
    let run_dir = run_dir.canonicalize()?;
    let summary_path = run_dir.join("summary.json");
    let bag_path = run_dir.join("run.mcap");
    let lockstep = cfg.time == TimeMode::Lockstep;

    let mut entries = cfg.nodes.clone();
    if let Some(r) = &record {
        if !entries.iter().any(|n| n.executable == "recorder") {
            entries.insert(
                0,
                NodeEntry {
                    executable: "recorder".into(),
                    name: None,
                    restart: RestartPolicy::Never,
                    max_restarts: 0,
                    parameters: BTreeMap::from([(
                        "topics".to_string(),
                        serde_yaml_ng::to_value(&r.topics)?,
                    )]),
                },
            );
        }
    } else {
        entries.retain(|n| n.executable != "recorder");
    }
    let mut procs = Vec::new();
    for e in entries {
        let node_name = e.name.clone().unwrap_or(e.executable.clone());
        let mut params = e.parameters.clone();
        let mut set = |k: &str, v: serde_yaml_ng::Value| {
            params.entry(k.to_string()).or_insert(v);
        };
        set("use_sim_time", lockstep.into());
        match e.executable.as_str() {
            "gimbal_plant" => {
                set("config_file", gimbal_config.clone().into());
                set("lockstep", lockstep.into());
                set("duration_s", duration_s.into());
            }
            "stabilization_controller" | "disturbance_source" => {
                set("config_file", gimbal_config.clone().into())
            }
            "los_analyzer" => {
                set("config_file", gimbal_config.clone().into());
                set("duration_s", duration_s.into());
                set("summary_path", summary_path.display().to_string().into());
            }
            "recorder" => set("path", bag_path.display().to_string().into()),
            _ => {}
        }
        let params_file = run_dir.join(format!("{node_name}.params.yaml"));
        write_params(&params_file, &node_name, &params)?;
        procs.push(Proc {
            entry: e,
            name: node_name,
            params_file,
            child: None,
            restarts: 0,
            exit_code: None,
            stopping: false,
        });
    }

    let mut env: Vec<(String, String)> = Vec::new();
    if cfg.discovery_range == "localhost" {
        env.push(("ROS_AUTOMATIC_DISCOVERY_RANGE".into(), "LOCALHOST".into()));
    }
    if let Some(d) = cfg.domain_id {
        env.push(("ROS_DOMAIN_ID".into(), d.to_string()));
    }
    let interrupted = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&interrupted))?;
    }
    if !args.json {
        eprintln!(
            "eots launch: {name}, {} for {duration_s} s, run folder {}\n  {}",
            if lockstep { "lockstep" } else { "real time" },
            run_dir.display(),
            cfg.description
        );
    }
    let started = Instant::now();
    let mut incidents: Vec<Incident> = Vec::new();
    // Consumers first, so nothing the loop publishes is missed; the source last.
    for p in procs.iter_mut() {
        spawn(&bin_dir, p, &logs, &env)?;
    }
    let mut outcome = "completed";
    'supervise: loop {
        std::thread::sleep(Duration::from_millis(20));
        if interrupted.load(Ordering::Relaxed) {
            outcome = "interrupted";
            break;
        }
        if !lockstep && started.elapsed().as_secs_f64() >= duration_s {
            break;
        }
        for p in procs.iter_mut() {
            let Some(c) = p.child.as_mut() else { continue };
            let Ok(Some(status)) = c.try_wait() else {
                continue;
            };
            p.child = None;
            p.exit_code = status.code();
            let t_s = started.elapsed().as_secs_f64();
            let code = status.code().unwrap_or(-1);
            if code == 0 && (p.entry.executable == "gimbal_plant" && lockstep) {
                break 'supervise; // the simulation is done
            }
            if code == 0 && p.entry.executable == "los_analyzer" {
                continue;
            }
            incidents.push(Incident {
                t_s,
                node: p.name.clone(),
                what: format!("exited with code {code}"),
            });
            if p.entry.restart == RestartPolicy::OnFailure && p.restarts < p.entry.max_restarts {
                p.restarts += 1;
                incidents.push(Incident {
                    t_s,
                    node: p.name.clone(),
                    what: format!("restarted ({} of {})", p.restarts, p.entry.max_restarts),
                });
                spawn(&bin_dir, p, &logs, &env)?;
            } else {
                outcome = "failed";
                break 'supervise;
            }
        }
    }
    let grace = Duration::from_secs_f64(cfg.shutdown_timeout_s);
    if outcome == "completed" {
        // Let the analyzer finish with the last samples, then stop the rest, the recorder last.
        stop(
            &mut procs,
            &[
                "disturbance_source",
                "gimbal_plant",
                "stabilization_controller",
            ],
            grace,
        );
        let until = Instant::now() + Duration::from_secs(30);
        for p in procs
            .iter_mut()
            .filter(|p| p.entry.executable == "los_analyzer")
        {
            while let Some(c) = p.child.as_mut() {
                if let Ok(Some(status)) = c.try_wait() {
                    p.exit_code = status.code();
                    p.child = None;
                } else if Instant::now() > until || !lockstep {
                    break;
                } else {
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        }
    }
    stop(
        &mut procs,
        &[
            "disturbance_source",
            "gimbal_plant",
            "stabilization_controller",
            "los_analyzer",
        ],
        grace,
    );
    stop(&mut procs, &["recorder"], grace);
    let wall_s = started.elapsed().as_secs_f64();

    let summary: Option<serde_json::Value> = std::fs::read_to_string(&summary_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let nodes: Vec<serde_json::Value> = procs
        .iter()
        .map(|p| serde_json::json!({"name": p.name, "executable": p.entry.executable, "exit_code": p.exit_code, "restarts": p.restarts}))
        .collect();
    let report = serde_json::json!({
        "config": name,
        "time": cfg.time,
        "duration_s": duration_s,
        "wall_s": wall_s,
        "outcome": outcome,
        "run_dir": run_dir.display().to_string(),
        "bag": record.as_ref().map(|_| bag_path.display().to_string()),
        "summary": summary,
        "nodes": nodes,
        "incidents": incidents,
    });
    if args.json {
        println!("{report}");
    } else {
        print_report(&report);
    }
    match outcome {
        "completed" if summary.is_some() => Ok(()),
        "completed" => bail!(
            "the run ended but the analyzer wrote no summary (see {})",
            logs.display()
        ),
        "interrupted" => Ok(()),
        _ => bail!(
            "a node failed: {} (logs in {})",
            incidents
                .last()
                .map(|i| format!("{} {}", i.node, i.what))
                .unwrap_or_default(),
            logs.display()
        ),
    }
}

fn print_report(r: &serde_json::Value) {
    println!(
        "run: {} ({}, {} s simulated, {:.1} s wall) in {}",
        r["outcome"].as_str().unwrap_or(""),
        r["time"].as_str().unwrap_or(""),
        r["duration_s"],
        r["wall_s"].as_f64().unwrap_or(0.0),
        r["run_dir"].as_str().unwrap_or("")
    );
    if let Some(axes) = r["summary"]["axes"].as_object() {
        println!(
            "  {:<5} {:>8} {:>14} {:>14} {:>22}",
            "axis", "samples", "los_rms_urad", "los_peak_urad", "los_rms_wideband_urad"
        );
        for (axis, a) in axes {
            println!(
                "  {:<5} {:>8} {:>14.3} {:>14.3} {:>22.3}",
                axis,
                a["samples"].as_u64().unwrap_or(0),
                a["los_rms_urad"].as_f64().unwrap_or(f64::NAN),
                a["los_peak_urad"].as_f64().unwrap_or(f64::NAN),
                a["los_rms_wideband_urad"].as_f64().unwrap_or(f64::NAN)
            );
        }
    }
    for n in r["nodes"].as_array().into_iter().flatten() {
        println!(
            "  node {:<26} exit {:>4}  restarts {}",
            n["name"].as_str().unwrap_or(""),
            n["exit_code"],
            n["restarts"]
        );
    }
    for i in r["incidents"].as_array().into_iter().flatten() {
        println!(
            "  incident at {:.2} s: {} {}",
            i["t_s"].as_f64().unwrap_or(0.0),
            i["node"].as_str().unwrap_or(""),
            i["what"].as_str().unwrap_or("")
        );
    }
    if let Some(b) = r["bag"].as_str() {
        println!("  bag: {b}");
    }
}
