//! `eots identify --live` and `eots identify EXPERIMENT.mcap`: the bench experiment through the
//! node suite (issue 13). `--live` starts the `identifier` node and a `recorder` (and, with
//! `--config`, a lockstep `gimbal_plant` of that config on a bench as the "unknown" gimbal),
//! waits for the identifier, stops the rest, and writes the nominal config with the identified
//! inertia, friction and gyro noise density. A bag of such a run (`identification/samples`) is fitted offline the
//! same way.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use eots_core::gimbal_config::{GimbalAxis, GimbalConfig};
use eots_core::identify::sequencer::{BenchPlan, ExperimentSettings, Sample, Sequencer};
use eots_core::identify::{AxisFit, fit_bench_experiment};
use eots_msgs::eots_msgs::IdentificationSample;
use eots_nodes::contract::identification::{IdentificationReport, from_message};
use eots_nodes::contract::topics;
use nix::sys::signal::Signal;
use serde_json::json;

use crate::args::profile_for_written_config;
use crate::gimbal_cmd::load_config;
use crate::identify_cmd::{IdentifyArgs, IdentifyAxis};
use crate::node_process::{die_with_this_process, node_bin, signal};

/// Topics the experiment's bag keeps.
const RECORDED: [&str; 4] = [
    topics::IDENTIFICATION_SAMPLES,
    topics::GYRO,
    topics::JOINT_STATES,
    topics::EFFORT,
];

/// Whether `path` is a bag (MCAP, rosbag2 sqlite3, a bag folder) rather than an experiment CSV.
pub fn is_bag(path: &Path) -> bool {
    path.is_dir() || path.extension().is_some_and(|e| e == "mcap" || e == "db3")
}

/// A child process stopped (SIGINT, then SIGKILL) when dropped.
struct NodeProc {
    name: &'static str,
    child: Child,
    log: PathBuf,
}

impl NodeProc {
    fn stop(&mut self, grace: Duration) -> Option<std::process::ExitStatus> {
        if let Ok(Some(status)) = self.child.try_wait() {
            return Some(status);
        }
        signal(&self.child, Signal::SIGINT);
        let until = Instant::now() + grace;
        while Instant::now() < until {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        self.child.wait().ok()
    }

    /// The last line of its log, for an error message.
    fn last_words(&self) -> String {
        let line = std::fs::read_to_string(&self.log)
            .ok()
            .and_then(|t| {
                t.lines()
                    .rev()
                    .find(|l| !l.trim().is_empty())
                    .map(str::to_string)
            })
            .unwrap_or_else(|| "(nothing logged)".into());
        format!("{}: {line} (log {})", self.name, self.log.display())
    }
}

impl Drop for NodeProc {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(5));
    }
}

fn spawn(
    dir: &Path,
    name: &'static str,
    params: &[(&str, String)],
    logs: &Path,
) -> Result<NodeProc> {
    let exe = node_bin(dir, name)?;
    let log = logs.join(format!("{name}.log"));
    let file =
        std::fs::File::create(&log).with_context(|| format!("{}: cannot create", log.display()))?;
    let mut cmd = Command::new(&exe);
    die_with_this_process(&mut cmd);
    cmd.arg("--ros-args");
    // An empty value is the node's default (a `-p name:=` without one is refused).
    for (k, v) in params.iter().filter(|(_, v)| !v.is_empty()) {
        cmd.arg("-p").arg(format!("{k}:={v}"));
    }
    let child = cmd
        .stdin(Stdio::null())
        .stdout(file.try_clone()?)
        .stderr(file)
        .spawn()
        .with_context(|| format!("{}: cannot start", exe.display()))?;
    Ok(NodeProc { name, child, log })
}

/// The experiments the flags ask for.
fn bench_plan(args: &IdentifyArgs) -> BenchPlan {
    BenchPlan {
        rest_s: args.rest_s,
        hold_max_rate_rad_s: args.hold_max_rate_rad_s,
        hold_s: args.hold_s,
        max_rate_rad_s: args.max_rate_rad_s,
        max_angle_rad: args.max_angle_rad,
        max_torque_nm: args.max_torque_nm.unwrap_or(0.0),
        ..BenchPlan::DEFAULT
    }
}

/// Plant periods enough for every experiment of `axes` at its longest, s; a plan the sequencer
/// refuses is refused here, before any node starts.
fn longest_experiment_s(
    nominal: &GimbalConfig,
    axes: &[GimbalAxis],
    plan: &BenchPlan,
) -> Result<f64> {
    let mut total = 0.0;
    for &axis in axes {
        let s = ExperimentSettings::planned(nominal.axis(axis), nominal.loop_rate_hz, plan);
        let seq = Sequencer::new(s).map_err(|e| anyhow::anyhow!("{}: {e}", axis.name()))?;
        total += seq.longest_periods() as f64 / nominal.loop_rate_hz;
    }
    Ok(total)
}

pub fn run_live(args: &IdentifyArgs) -> Result<()> {
    let Some(out) = &args.out else {
        bail!("--live needs --out IDENTIFIED.yaml");
    };
    let nominal = load_config(args.nominal.as_deref())?;
    let axes = args.axis.unwrap_or(IdentifyAxis::Both);
    let which = axes.axes();
    let dir = crate::args::node_dir(args.node_dir.as_deref())?;
    let stem = out
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("identified");
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)
        .with_context(|| format!("{}: cannot create", parent.display()))?;
    let parent = parent.canonicalize()?;
    let bag_dir = parent.join(format!("{stem}_experiment"));
    if bag_dir.exists() {
        bail!(
            "{}: already exists; move it away or choose another --out",
            bag_dir.display()
        );
    }
    let logs = parent.join(format!("{stem}_logs"));
    std::fs::create_dir_all(&logs).with_context(|| format!("{}: cannot create", logs.display()))?;
    let result = logs.join("identifier.json");
    let _ = std::fs::remove_file(&result);
    let lockstep = args.config.is_some();
    let sim = lockstep.to_string();
    let plan = bench_plan(args);
    let longest_s = longest_experiment_s(&nominal.config, &which, &plan)?;

    // The plant first (lockstep holds its first period until a command arrives), the recorder
    // before the identifier so that the bag has the experiment from its first period.
    let mut plant = None;
    if let Some(truth) = &args.config {
        let truth = truth
            .canonicalize()
            .with_context(|| format!("{}: gimbal config", truth.display()))?;
        load_config(Some(&truth))?;
        plant = Some(spawn(
            &dir,
            "gimbal_plant",
            &[
                ("lockstep", "true".into()),
                ("base_at_rest", "true".into()),
                ("use_sim_time", "true".into()),
                ("duration_s", format!("{:.3}", longest_s + 60.0)),
                ("config_file", truth.display().to_string()),
            ],
            &logs,
        )?);
    }
    let topics_list = format!("[{}]", RECORDED.join(", "));
    let mut recorder = spawn(
        &dir,
        "recorder",
        &[
            ("use_sim_time", sim.clone()),
            (
                "path",
                bag_dir.join("experiment.mcap").display().to_string(),
            ),
            ("topics", topics_list),
        ],
        &logs,
    )?;
    let nominal_path = match &args.nominal {
        Some(p) => p.canonicalize()?.display().to_string(),
        None => String::new(),
    };
    let axes_param = match axes {
        IdentifyAxis::Pan => "pan",
        IdentifyAxis::Tilt => "tilt",
        IdentifyAxis::Both => "both",
    };
    let mut identifier = spawn(
        &dir,
        "identifier",
        &[
            ("use_sim_time", sim),
            ("config_file", nominal_path),
            ("axes", axes_param.into()),
            ("rest_s", format!("{}", plan.rest_s)),
            ("ramps", format!("{}", plan.ramps)),
            (
                "sine_rate_amplitude_rad_s",
                format!("{}", plan.sine_rate_amplitude_rad_s),
            ),
            (
                "hold_max_rate_rad_s",
                format!("{}", plan.hold_max_rate_rad_s),
            ),
            ("hold_s", format!("{}", plan.hold_s)),
            ("max_rate_rad_s", format!("{}", plan.max_rate_rad_s)),
            ("max_angle_rad", format!("{}", plan.max_angle_rad)),
            ("max_torque_nm", format!("{}", plan.max_torque_nm)),
            ("result_path", result.display().to_string()),
        ],
        &logs,
    )?;
    // Lockstep runs faster than real time; on the wall clock the experiment takes its length.
    let timeout = Duration::from_secs_f64(if lockstep {
        120.0 + longest_s
    } else {
        60.0 + longest_s
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = identifier.child.try_wait()? {
            break status;
        }
        if let Some(p) = plant.as_mut()
            && let Ok(Some(s)) = p.child.try_wait()
        {
            bail!(
                "the gimbal_plant exited ({s}) during the experiment: {}",
                p.last_words()
            );
        }
        if started.elapsed() > timeout {
            identifier.stop(Duration::from_secs(5));
            bail!(
                "the identifier did not finish within {timeout:?}: {}",
                identifier.last_words()
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let wall_s = started.elapsed().as_secs_f64();
    let recorded = recorder.stop(Duration::from_secs(20));
    if let Some(p) = plant.as_mut() {
        p.stop(Duration::from_secs(10));
    }
    let report: Option<IdentificationReport> = std::fs::read_to_string(&result)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    // An abort, or a stop by a signal: either way the experiment is unfinished.
    if let Some(a) = report.as_ref().and_then(|r| r.aborted.as_ref()) {
        bail!(
            "identification of {} aborted (zero torque commanded): {}; experiment kept in {}",
            a.axis,
            a.reason,
            bag_dir.display()
        );
    }
    if !status.success() {
        bail!(
            "the identifier failed ({status}): {}",
            identifier.last_words()
        );
    }
    let Some(report) = report else {
        bail!("{}: the identifier wrote no result", result.display());
    };
    if !recorded.is_some_and(|s| s.success()) {
        bail!(
            "the recorder did not finish the experiment's bag: {}",
            recorder.last_words()
        );
    }
    let fits: BTreeMap<String, AxisFit> = report.axes;
    let mut identified = identified_config(&nominal.config, &fits)?;
    // The profile path is relative to the nominal config: keep it pointing where that one did.
    identified.disturbance.profile =
        profile_for_written_config(&identified.disturbance.profile, args.nominal.as_deref());
    identified.description = format!(
        "{} with the inertia, friction and gyro noise of {} identified by `eots identify --live` ({}; experiment in {})",
        nominal.name,
        fits.keys().cloned().collect::<Vec<_>>().join(" and "),
        match &args.config {
            Some(c) => format!("simulated plant of {}", c.display()),
            None => "the plant on the topics".to_string(),
        },
        bag_dir.display()
    );
    eots_io::write_file_atomically(out, identified.to_yaml().as_bytes())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    print_fits(args.json, &fits, &bag_dir, Some(out), Some(wall_s));
    Ok(())
}

/// `nominal` with each fitted axis' inertia, friction and gyro noise density replaced.
fn identified_config(
    nominal: &GimbalConfig,
    fits: &BTreeMap<String, AxisFit>,
) -> Result<GimbalConfig> {
    let mut cfg = nominal.clone();
    for axis in GimbalAxis::ALL {
        if let Some(f) = fits.get(axis.name()) {
            let p = &mut cfg.axis_mut(axis).plant;
            p.inertia_kg_m2 = f.inertia_kg_m2;
            p.friction.static_nm = f.static_nm;
            p.friction.coulomb_nm = f.coulomb_nm;
            p.friction.viscous_nm_s_per_rad = f.viscous_nm_s_per_rad;
            // The gyro's noise sets the loop's noise floor, so tuning needs the real one. Its
            // bias is not written: a second at rest estimates today's power-up bias (standard
            // error in the fit), which the next power-up does not keep.
            cfg.axis_mut(axis).gyro.noise_density_rad_s_sqrt_hz =
                f.gyro_noise_density_rad_s_sqrt_hz;
        }
    }
    cfg.validate()
        .map_err(|e| anyhow::anyhow!("the identified values make no valid config: {e}"))?;
    Ok(cfg)
}

/// The fits of a bench experiment's bag, per axis; the loop rate from the samples' stamps.
pub fn fit_bag(path: &Path) -> Result<BTreeMap<String, AxisFit>> {
    let messages = eots_io::read_topic::<IdentificationSample>(
        path,
        topics::IDENTIFICATION_SAMPLES,
        IdentificationSample::TYPE_NAME,
    )
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut by_axis: BTreeMap<&'static str, (Vec<i64>, Vec<Sample>)> = BTreeMap::new();
    for (k, (_, m)) in messages.iter().enumerate() {
        let (axis, s) = from_message(m)
            .map_err(|e| anyhow::anyhow!("{}: identification sample {k}: {e}", path.display()))?;
        let entry = by_axis.entry(axis.name()).or_default();
        entry.0.push(m.header.stamp.to_nanos());
        entry.1.push(s);
    }
    let mut fits = BTreeMap::new();
    for (axis, (stamps, samples)) in by_axis {
        let mut dt: Vec<i64> = stamps
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0)
            .collect();
        if dt.is_empty() {
            bail!("{}: {axis}: fewer than two samples", path.display());
        }
        dt.sort_unstable();
        let rate_hz = 1e9 / dt[dt.len() / 2] as f64;
        let fit = fit_bench_experiment(&samples, rate_hz)
            .with_context(|| format!("{}: {axis}", path.display()))?;
        fits.insert(axis.to_string(), fit);
    }
    Ok(fits)
}

pub fn run_bag(path: &Path, args: &IdentifyArgs) -> Result<()> {
    let fits = fit_bag(path)?;
    print_fits(args.json, &fits, path, None, None);
    Ok(())
}

fn print_fits(
    as_json: bool,
    fits: &BTreeMap<String, AxisFit>,
    bag: &Path,
    config: Option<&Path>,
    wall_s: Option<f64>,
) {
    if as_json {
        let mut v = json!({ "axes": fits, "bag": bag.display().to_string() });
        if let Some(c) = config {
            v["config"] = json!(c.display().to_string());
        }
        if let Some(w) = wall_s {
            v["wall_s"] = json!(w);
        }
        println!("{v}");
        return;
    }
    println!("bench identification, experiment {}:", bag.display());
    println!(
        "  {:<5} {:>14} {:>12} {:>12} {:>20} {:>24} {:>9}",
        "axis",
        "inertia_kg_m2",
        "static_nm",
        "coulomb_nm",
        "viscous_nm_s_per_rad",
        "gyro_noise_rad_s_sqrt_hz",
        "time_s"
    );
    for (axis, f) in fits {
        println!(
            "  {:<5} {:>14.6e} {:>12.6e} {:>12.6e} {:>20.6e} {:>24.6e} {:>9.1}",
            axis,
            f.inertia_kg_m2,
            f.static_nm,
            f.coulomb_nm,
            f.viscous_nm_s_per_rad,
            f.gyro_noise_density_rad_s_sqrt_hz,
            f.fit.durations_s.total_s
        );
    }
    if let Some(c) = config {
        println!("identified config written to {}", c.display());
    }
}
