//! `eots launch [LAUNCH.yaml]`: start the node suite, each node its own process with its
//! parameters, supervise it (exit codes, restart policy, clean shutdown on Ctrl-C), record the
//! run and print the LOS summary.
//!
//! A run gets its own folder (`<out_dir>/run-<UTC date>-<time>/`) holding the generated
//! parameter files, each node's log, the analyzer's `summary.json` and the recorder's bag.

mod check;
mod config;
mod plan;
mod process;
mod report;
mod supervise;

use self::config::{DEFAULT_LAUNCH, LaunchConfig, MAX_DURATION_S, TimeMode};
use self::plan::{RunPaths, resolve_nodes, utc_stamp, write_params};
use self::process::{Proc, spawn, unix_s};
use self::report::{Incident, analyzer_incidents, bag_files, harvest_stats, print_report};
use self::supervise::{Supervision, shut_down, supervise};

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use eots_nodes::contract::reports::{self, AnalyzerSummary};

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
    let bin_dir = crate::args::node_dir(args.node_dir.as_deref())?;
    let record = cfg.record.clone().filter(|r| r.enabled && !args.no_record);
    if args.check {
        return check::check(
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
    let ctx = Supervision {
        bin_dir: &bin_dir,
        logs: &logs,
        env: &env,
        run_dir: &run_dir,
        lockstep,
        duration_s,
        started,
        started_unix_s,
        interrupted: &interrupted,
    };
    let mut outcome = supervise(&mut procs, &ctx, &mut incidents)?;
    shut_down(
        &mut procs,
        outcome,
        lockstep,
        Duration::from_secs_f64(cfg.shutdown_timeout_s),
    );
    let wall_s = started.elapsed().as_secs_f64();

    let summary: Option<AnalyzerSummary> = reports::read(&summary_path);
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
