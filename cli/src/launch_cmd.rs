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
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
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
    /// Only validate: the launch config, the gimbal config and profile it names, and the node
    /// executables; print `OK …` and exit 0, or one error line and exit 2. Starts no node and
    /// opens no DDS (values under a node's `parameters` are checked by the node itself). With
    /// `--json`: one object listing the nodes a run would start, in start order, each with every
    /// parameter it would get and its origin (`config`: the file's `parameters`; `launcher`:
    /// added from the file's other fields; `run_folder`: a path in the run folder, shown under
    /// `{run_dir}`).
    #[arg(long)]
    pub check: bool,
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
    /// Folder the bag goes in (a run folder of its own inside it), instead of the run folder:
    /// e.g. a data disk, so a full one stops the recording and nothing else.
    bag_dir: Option<PathBuf>,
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
    /// What the node's output threads saw: its last error line, and a log write that failed.
    output: Arc<Mutex<NodeOutput>>,
}

#[derive(Debug, Default)]
struct NodeOutput {
    /// The node's last line on stderr that says `error` (its one-line reason for exiting).
    last_error: Option<String>,
    /// The first failed write of its log files.
    log_failure: Option<String>,
}

/// Something the summary must tell.
#[derive(Debug, Serialize)]
struct Incident {
    t_s: f64,
    node: String,
    what: String,
    /// A fault (the loop opened, a node died, samples or recording were lost) makes the run
    /// `degraded` and the exit non-zero; a note (a restart, short hiccups) does not.
    fault: bool,
}

/// A disturbance outage this long is a fault of the run; a shorter one a note.
const DISTURBANCE_OUTAGE_FAULT_S: f64 = 0.5;

impl Incident {
    fn new(fault: bool, t_s: f64, node: &str, what: String) -> Self {
        Incident {
            t_s,
            node: node.to_string(),
            what,
            fault,
        }
    }

    fn fault(t_s: f64, node: &str, what: String) -> Self {
        Self::new(true, t_s, node, what)
    }

    fn note(t_s: f64, node: &str, what: String) -> Self {
        Self::new(false, t_s, node, what)
    }
}

/// Longest run, s: what the plant accepts as its `duration_s` (about 116 days).
const MAX_DURATION_S: f64 = 1e7;

fn unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Where node `name` of the run writes its `stats_path` JSON.
fn stats_path(run_dir: &Path, name: &str) -> String {
    run_dir
        .join(format!("{name}.stats.json"))
        .display()
        .to_string()
}

/// The incidents in the stats JSON of node `p` (plant, recorder, controller), if it wrote one;
/// the file is then kept as `NAME.stats.N.json`, N counting the node's instances from 0.
fn harvest_stats(run_dir: &Path, p: &Proc, t0_unix_s: f64) -> Vec<Incident> {
    if !matches!(
        p.entry.executable.as_str(),
        "gimbal_plant" | "recorder" | "stabilization_controller"
    ) {
        return Vec::new();
    }
    let path = PathBuf::from(stats_path(run_dir, &p.name));
    if !path.exists() {
        return Vec::new();
    }
    let stats = read_json(&path);
    let kept = run_dir.join(format!("{}.stats.{}.json", p.name, p.restarts));
    let mut out = node_incidents(&p.name, stats.as_ref(), t0_unix_s);
    if let Err(e) = std::fs::rename(&path, &kept) {
        out.push(Incident::fault(
            unix_s() - t0_unix_s,
            &p.name,
            format!("cannot keep its stats as {}: {e}", kept.display()),
        ));
    }
    out
}

fn read_json(path: &Path) -> Option<serde_json::Value> {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
}

/// An exit as a person reads it: the code, or the signal that ended the process.
fn describe_exit(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exited with code {code}"),
        (None, Some(sig)) => format!("killed by signal {sig}"),
        (None, None) => "ended".to_string(),
    }
}

/// The faults a plant or recorder noted in its stats JSON: input outages (the watchdog acting)
/// and samples lost on the way (DDS sequence gaps).
fn node_incidents(node: &str, stats: Option<&serde_json::Value>, t0_unix_s: f64) -> Vec<Incident> {
    let Some(stats) = stats else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for o in stats["outages"].as_array().into_iter().flatten() {
        let lasted = match o["lasted_s"].as_f64() {
            Some(s) => format!("back after {s:.2} s"),
            None => "not back before the end".to_string(),
        };
        // No command is the loop open: a fault however short. No disturbance sample is the
        // simulated base standing still: a hiccup of a source at normal priority is a note, a
        // source gone for longer a fault.
        let fault = o["stream"] == "effort command"
            || o["lasted_s"]
                .as_f64()
                .is_none_or(|s| s >= DISTURBANCE_OUTAGE_FAULT_S);
        out.push(Incident::new(
            fault,
            o["at_unix_s"].as_f64().unwrap_or(t0_unix_s) - t0_unix_s,
            node,
            format!(
                "watchdog: no {} for {:.1} ms, {} ({lasted})",
                o["stream"].as_str().unwrap_or("input"),
                o["silent_ms"].as_f64().unwrap_or(f64::NAN),
                if o["stream"] == "effort command" {
                    "torque set to zero"
                } else {
                    "base rate taken as zero"
                }
            ),
        ));
    }
    for t in stats["topics"].as_array().into_iter().flatten() {
        let gaps = t["dds_sequence_gaps"].as_u64().unwrap_or(0);
        if gaps > 0 {
            out.push(Incident::fault(
                stats["wall_s"].as_f64().unwrap_or(0.0),
                node,
                format!(
                    "{gaps} samples of {} never arrived (DDS sequence gaps)",
                    t["name"].as_str().unwrap_or("?")
                ),
            ));
        }
    }
    out
}

/// The gaps the analyzer listed: its input stream stopping, or the effort commands (the loop
/// open). Real-time stamps are wall clock; lockstep stamps are simulated seconds.
fn analyzer_incidents(
    node: &str,
    summary: &serde_json::Value,
    lockstep: bool,
    t0_unix_s: f64,
) -> Vec<Incident> {
    let gaps: Vec<&serde_json::Value> = summary["gap_list"]
        .as_array()
        .into_iter()
        .flatten()
        .collect();
    // A real-time stream hiccups by a few periods on a busy machine: those are counted in
    // one line; a gap as long as the plant's watchdog is an incident of its own.
    let is_short = |g: &&serde_json::Value| {
        !lockstep
            && g["length_ms"]
                .as_f64()
                .is_some_and(|ms| ms < INCIDENT_GAP_MS)
    };
    let short = gaps.iter().filter(|g| is_short(g)).count();
    let mut out: Vec<Incident> = gaps
        .into_iter()
        .filter(|g| !is_short(g))
        .map(|g| {
            let resumed = g["resumed_at_s"].as_f64().unwrap_or(0.0);
            let ms = g["length_ms"].as_f64().unwrap_or(f64::NAN);
            let what = match g["stream"].as_str() {
                Some("effort_command") => format!("loop open: no effort command for {ms:.1} ms"),
                _ => format!("gap of {ms:.1} ms in the LOS stream"),
            };
            let (t_s, what) = if lockstep {
                (resumed, format!("{what} (at simulated t = {resumed:.3} s)"))
            } else {
                (resumed - ms * 1e-3 - t0_unix_s, what)
            };
            // The analyzer runs at normal priority: on a loaded machine it is late by itself.
            // The loop's own record of an open loop is the plant's watchdog; a gap here is a
            // fault only when the LOS figures miss a good part of a second.
            Incident::new(ms >= ANALYZER_GAP_FAULT_MS, t_s, node, what)
        })
        .collect();
    if short > 0 {
        out.push(Incident::note(
            summary["duration_s"].as_f64().unwrap_or(0.0),
            node,
            format!("{short} short gaps (under {INCIDENT_GAP_MS} ms) in its streams over the run"),
        ));
    }
    out
}

/// Shortest real-time gap listed as an incident of its own, ms: the plant's default watchdog.
const INCIDENT_GAP_MS: f64 = 50.0;

/// An analyzer gap this long is a fault of the run, a shorter one a note.
const ANALYZER_GAP_FAULT_MS: f64 = 500.0;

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

/// Where a node parameter of a run comes from (`eots launch --check --json` prints it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
enum ParamOrigin {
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
struct ResolvedParam {
    value: serde_yaml_ng::Value,
    origin: ParamOrigin,
}

/// A node as `eots launch` starts it: its entry, name and every parameter it is given.
#[derive(Debug, Clone)]
struct ResolvedNode {
    entry: NodeEntry,
    name: String,
    /// Not in the config's `nodes`: the recorder `eots launch` adds when `record` is on.
    implicit: bool,
    params: BTreeMap<String, ResolvedParam>,
}

/// The files of one run's folder that the nodes are told about.
struct RunPaths {
    run_dir: PathBuf,
    summary: PathBuf,
    bag: PathBuf,
}

/// Placeholder of the run folder in `eots launch --check --json`, which makes none.
const RUN_DIR_PLACEHOLDER: &str = "{run_dir}";
/// Placeholder of the run folder's name (`run-<date>-<time>`) inside `record.bag_dir`.
const RUN_NAME_PLACEHOLDER: &str = "{run_name}";

/// The nodes of a run in start order (consumers first, the source last) with every parameter
/// they get: the one place that decides it, for [`run`] and for `--check --json` alike.
fn resolve_nodes(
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
        let stats = || stats_path(&paths.run_dir, &name).into();
        set("use_sim_time", lockstep.into(), Launcher);
        match entry.executable.as_str() {
            "gimbal_plant" => {
                set("config_file", gimbal_config.into(), Launcher);
                set("lockstep", lockstep.into(), Launcher);
                set("duration_s", duration_s.into(), Launcher);
                set("stats_path", stats(), RunFolder);
            }
            "stabilization_controller" => {
                set("config_file", gimbal_config.into(), Launcher);
                set("stats_path", stats(), RunFolder);
            }
            "disturbance_source" => set("config_file", gimbal_config.into(), Launcher),
            "los_analyzer" => {
                set("config_file", gimbal_config.into(), Launcher);
                set("duration_s", duration_s.into(), Launcher);
                let summary = paths.summary.display().to_string();
                set("summary_path", summary.into(), RunFolder);
            }
            "recorder" => {
                if implicit && let Some(r) = record {
                    set("topics", serde_yaml_ng::to_value(&r.topics)?, Launcher);
                }
                set("path", paths.bag.display().to_string().into(), RunFolder);
                set("stats_path", stats(), RunFolder);
            }
            _ => {}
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
    use std::os::unix::process::CommandExt;
    let bin = node_bin(bin_dir, &p.entry.executable)?;
    let launcher = std::process::id() as libc::pid_t;
    let mut command = Command::new(&bin);
    // SAFETY: runs in the forked child before exec and only makes async-signal-safe calls.
    unsafe {
        command.pre_exec(move || {
            // A launcher that dies (SIGKILL, a crash) takes its nodes with it: each gets SIGTERM
            // and finishes its files, instead of running on as an orphan.
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher may have died between fork and prctl: then nobody would signal us.
            // (No allocation here: another thread may have held the allocator at the fork.)
            if libc::getppid() != launcher {
                return Err(std::io::Error::from_raw_os_error(libc::ESRCH));
            }
            Ok(())
        });
    }
    let mut child = command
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
        let output = Arc::clone(&p.output);
        std::thread::spawn(move || {
            let note_failure = |e: std::io::Error| {
                if let Ok(mut o) = output.lock() {
                    o.log_failure
                        .get_or_insert_with(|| format!("{}: {e}", path.display()));
                }
            };
            let mut file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .map_err(&note_failure)
                .ok();
            for line in BufReader::new(stream).lines().map_while(Result::ok) {
                if let Some(f) = file.as_mut()
                    && let Err(e) = writeln!(f, "{line}")
                {
                    note_failure(e);
                    file = None; // one failure is reported; the node's output still shows below
                }
                if suffix == "err" {
                    if line.contains("error")
                        && let Ok(mut o) = output.lock()
                    {
                        o.last_error = Some(line.clone());
                    }
                    let _ = writeln!(std::io::stderr(), "[{name}] {line}");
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
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= MAX_DURATION_S) {
        bail!("--duration must be in (0, {MAX_DURATION_S:e}] s (got {duration_s})");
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
    if args.check {
        return check(
            &cfg,
            &name,
            &gimbal_config,
            &bin_dir,
            duration_s,
            record.as_ref(),
            base_dir.as_deref(),
            args.json,
        );
    }
    let out_root = match (&args.out_dir, &record, &base_dir) {
        (Some(d), _, _) => d.clone(),
        (None, Some(r), Some(b)) => b.join(&r.out_dir),
        _ => PathBuf::from("bags"),
    };
    let run_name = format!("run-{}", utc_stamp());
    let run_dir = out_root.join(&run_name);
    let logs = run_dir.join("logs");
    std::fs::create_dir_all(&logs)
        .with_context(|| format!("{}: cannot create the run folder", run_dir.display()))?;
    let run_dir = run_dir.canonicalize()?;
    let summary_path = run_dir.join("summary.json");
    let bag_dir = match record.as_ref().and_then(|r| r.bag_dir.as_ref()) {
        None => run_dir.clone(),
        Some(d) => {
            let d = match &base_dir {
                Some(b) if d.is_relative() => b.join(d),
                _ => d.clone(),
            }
            .join(&run_name);
            std::fs::create_dir_all(&d)
                .with_context(|| format!("{}: cannot create the bag folder", d.display()))?;
            d.canonicalize()?
        }
    };
    let bag_path = bag_dir.join("run.mcap");
    let lockstep = cfg.time == TimeMode::Lockstep;
    let paths = RunPaths {
        run_dir: run_dir.clone(),
        summary: summary_path.clone(),
        bag: bag_path.clone(),
    };
    let mut procs = Vec::new();
    for n in resolve_nodes(&cfg, record.as_ref(), &gimbal_config, duration_s, &paths)? {
        let params_file = run_dir.join(format!("{}.params.yaml", n.name));
        let values = n.params.into_iter().map(|(k, p)| (k, p.value)).collect();
        write_params(&params_file, &n.name, &values)?;
        procs.push(Proc {
            entry: n.entry,
            name: n.name,
            params_file,
            child: None,
            restarts: 0,
            exit_code: None,
            stopping: false,
            output: Arc::default(),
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
    // SIGHUP too: a closed terminal or a dropped ssh session must stop the suite cleanly, not
    // kill the launcher and orphan its nodes.
    for sig in [
        signal_hook::consts::SIGINT,
        signal_hook::consts::SIGTERM,
        signal_hook::consts::SIGHUP,
    ] {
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
    let started_unix_s = unix_s();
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
            // What this instance noted is taken now: a restarted one writes the same file.
            incidents.extend(harvest_stats(&run_dir, p, started_unix_s));
            let code = status.code().unwrap_or(-1);
            if code == 0 && (p.entry.executable == "gimbal_plant" && lockstep) {
                break 'supervise; // the simulation is done
            }
            if code == 0 && p.entry.executable == "los_analyzer" {
                continue;
            }
            let reason = p
                .output
                .lock()
                .ok()
                .and_then(|o| o.last_error.clone())
                .map(|e| format!(": {e}"))
                .unwrap_or_default();
            incidents.push(Incident::fault(
                t_s,
                &p.name,
                format!("{}{reason}", describe_exit(status)),
            ));
            if p.entry.restart == RestartPolicy::OnFailure && p.restarts < p.entry.max_restarts {
                p.restarts += 1;
                incidents.push(Incident::note(
                    t_s,
                    &p.name,
                    format!("restarted ({} of {})", p.restarts, p.entry.max_restarts),
                ));
                spawn(&bin_dir, p, &logs, &env)?;
            } else if p.entry.executable == "recorder" {
                // The recording is lost from here on, the stabilization is not: a full disk or
                // a recorder crash must not stop the gimbal loop.
                incidents.push(Incident::fault(
                    t_s,
                    &p.name,
                    "recording stopped; the loop runs on".to_string(),
                ));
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

    let summary: Option<serde_json::Value> = read_json(&summary_path);
    // What the nodes saw of each other's faults, on the launcher's time line.
    for p in &procs {
        incidents.extend(harvest_stats(&run_dir, p, started_unix_s));
    }
    if let (Some(s), Some(analyzer)) = (
        &summary,
        procs.iter().find(|p| p.entry.executable == "los_analyzer"),
    ) {
        incidents.extend(analyzer_incidents(
            &analyzer.name,
            s,
            lockstep,
            started_unix_s,
        ));
    }
    for p in &procs {
        if let Some(failure) = p.output.lock().ok().and_then(|o| o.log_failure.clone()) {
            incidents.push(Incident::fault(
                wall_s,
                &p.name,
                format!("its log is incomplete: {failure}"),
            ));
        }
    }
    let bag_files = record
        .as_ref()
        .map(|_| bag_files(&bag_dir))
        .unwrap_or_default();
    if let Some(unfinished) = bag_files.iter().find(|f| f.ends_with(".partial")) {
        incidents.push(Incident::fault(
            wall_s,
            "recorder",
            format!(
                "{unfinished} was left unfinished: `eots bag recover {unfinished} --out FIXED.mcap` saves its complete chunks"
            ),
        ));
    }
    incidents.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let faults = incidents.iter().filter(|i| i.fault).count();
    if outcome == "completed" && faults > 0 {
        outcome = "degraded";
    }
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
        "bag": record.as_ref().filter(|_| bag_path.is_file()).map(|_| bag_path.display().to_string()),
        "bag_files": bag_files,
        "summary": summary,
        "nodes": nodes,
        "incidents": incidents,
    });
    // The report stays with the run, whatever happens next; printed first, so a run folder
    // that cannot take it (a full disk) still leaves it on stdout.
    if args.json {
        println!("{report}");
    } else {
        print_report(&report);
    }
    let report_path = run_dir.join("launch.json");
    eots_io::write_file_atomically(&report_path, format!("{report:#}\n").as_bytes()).with_context(
        || {
            format!(
                "{}: the run report could not be kept",
                report_path.display()
            )
        },
    )?;
    match outcome {
        "completed" if summary.is_some() => Ok(()),
        "completed" => bail!(
            "the run ended but the analyzer wrote no summary (see {})",
            logs.display()
        ),
        "degraded" => bail!(
            "the run completed with {faults} fault(s), first: {} (launch.json lists them)",
            incidents
                .iter()
                .find(|i| i.fault)
                .map(|i| format!("{} {}", i.node, i.what))
                .unwrap_or_default()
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

/// The bag's storage files in its folder, finished (`.mcap`) or not (`.mcap.partial`),
/// sorted by name.
fn bag_files(bag_dir: &Path) -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(bag_dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().unwrap_or_default().to_string_lossy();
            name.ends_with(".mcap") || name.ends_with(".mcap.partial")
        })
        .map(|p| p.display().to_string())
        .collect();
    files.sort();
    files
}

/// `eots launch --check`: what [`run`] would need before it spawns anything, and what each node
/// reads first (the gimbal config and its profile), without starting a node. With `--json`, the
/// nodes [`run`] would start, each with every parameter it would get and where that comes from
/// (the run folder's paths as [`RUN_DIR_PLACEHOLDER`]).
#[allow(clippy::too_many_arguments)]
fn check(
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
            "  {} at {:.2} s: {} {}",
            if i["fault"] == true { "fault" } else { "note " },
            i["t_s"].as_f64().unwrap_or(0.0),
            i["node"].as_str().unwrap_or(""),
            i["what"].as_str().unwrap_or("")
        );
    }
    for b in r["bag_files"].as_array().into_iter().flatten() {
        println!("  bag file: {}", b.as_str().unwrap_or(""));
    }
}
