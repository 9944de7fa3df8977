//! The run's report: incidents gathered from the nodes' stats files and exits, the bag's files,
//! the table people read.

use std::path::{Path, PathBuf};

use super::plan::stats_path;
use super::process::{Proc, unix_s};
use eots_nodes::contract::registry::{self, StatsFile};
use eots_nodes::contract::reports::{
    self, AnalyzerSummary, Outage, PlantStats, RecorderStats, Stream, StreamGap,
};
use serde::Serialize;

/// Something the summary must tell.
#[derive(Debug, Serialize)]
pub(super) struct Incident {
    pub(super) t_s: f64,
    pub(super) node: String,
    pub(super) what: String,
    /// A fault (the loop opened, a node died, samples or recording were lost) makes the run
    /// `degraded` and the exit non-zero; a note (a restart, short hiccups) does not.
    pub(super) fault: bool,
}

/// A disturbance outage this long is a fault of the run; a shorter one a note.
pub(super) const DISTURBANCE_OUTAGE_FAULT_S: f64 = 0.5;

impl Incident {
    pub(super) fn new(fault: bool, t_s: f64, node: &str, what: String) -> Self {
        Incident {
            t_s,
            node: node.to_string(),
            what,
            fault,
        }
    }

    pub(super) fn fault(t_s: f64, node: &str, what: String) -> Self {
        Self::new(true, t_s, node, what)
    }

    pub(super) fn note(t_s: f64, node: &str, what: String) -> Self {
        Self::new(false, t_s, node, what)
    }
}

/// The incidents in the stats JSON of node `p` (plant, recorder, controller), if it wrote one;
/// the file is then kept as `NAME.stats.N.json`, N counting the node's instances from 0.
pub(super) fn harvest_stats(run_dir: &Path, p: &Proc, t0_unix_s: f64) -> Vec<Incident> {
    let writes = registry::node(&p.entry.executable).and_then(|n| n.writes);
    if !matches!(
        writes,
        Some(StatsFile::Plant | StatsFile::Recorder | StatsFile::Controller)
    ) {
        return Vec::new();
    }
    let path = PathBuf::from(stats_path(run_dir, &p.name));
    if !path.exists() {
        return Vec::new();
    }
    let kept = run_dir.join(format!("{}.stats.{}.json", p.name, p.restarts));
    let mut out = match writes {
        Some(StatsFile::Plant) => reports::read::<PlantStats>(&path)
            .map(|s| outage_incidents(&p.name, s.outages(), t0_unix_s))
            .unwrap_or_default(),
        Some(StatsFile::Recorder) => reports::read::<RecorderStats>(&path)
            .map(|s| recorder_incidents(&p.name, &s))
            .unwrap_or_default(),
        _ => Vec::new(),
    };
    if let Err(e) = std::fs::rename(&path, &kept) {
        out.push(Incident::fault(
            unix_s() - t0_unix_s,
            &p.name,
            format!("cannot keep its stats as {}: {e}", kept.display()),
        ));
    }
    out
}

/// The input outages a plant's watchdog acted on.
pub(super) fn outage_incidents(node: &str, outages: &[Outage], t0_unix_s: f64) -> Vec<Incident> {
    outages
        .iter()
        .map(|o| {
            let lasted = match o.lasted_s {
                Some(s) => format!("back after {s:.2} s"),
                None => "not back before the end".to_string(),
            };
            // No command is the loop open: a fault however short. No disturbance sample is the
            // simulated base standing still: a hiccup of a source at normal priority is a note, a
            // source gone for longer a fault.
            let commands = o.stream == Stream::EffortCommand;
            let fault = commands || o.lasted_s.is_none_or(|s| s >= DISTURBANCE_OUTAGE_FAULT_S);
            Incident::new(
                fault,
                o.at_unix_s - t0_unix_s,
                node,
                format!(
                    "watchdog: no {} for {:.1} ms, {} ({lasted})",
                    o.stream.describe(),
                    o.silent_ms,
                    if commands {
                        "torque set to zero"
                    } else {
                        "base rate taken as zero"
                    }
                ),
            )
        })
        .collect()
}

/// Samples a recorder never received (DDS sequence gaps).
pub(super) fn recorder_incidents(node: &str, stats: &RecorderStats) -> Vec<Incident> {
    stats
        .topics
        .iter()
        .filter(|t| t.dds_sequence_gaps > 0)
        .map(|t| {
            Incident::fault(
                stats.wall_s,
                node,
                format!(
                    "{} samples of {} never arrived (DDS sequence gaps)",
                    t.dds_sequence_gaps, t.name
                ),
            )
        })
        .collect()
}

/// The gaps the analyzer listed: its input stream stopping, or the effort commands (the loop
/// open). Real-time stamps are wall clock; lockstep stamps are simulated seconds.
pub(super) fn analyzer_incidents(
    node: &str,
    summary: &AnalyzerSummary,
    lockstep: bool,
    t0_unix_s: f64,
) -> Vec<Incident> {
    // A real-time stream hiccups by a few periods on a busy machine: those are counted in
    // one line; a gap as long as the plant's watchdog is an incident of its own.
    let is_short = |g: &&StreamGap| !lockstep && g.length_ms < INCIDENT_GAP_MS;
    let short = summary.gap_list.iter().filter(is_short).count();
    let mut out: Vec<Incident> = summary
        .gap_list
        .iter()
        .filter(|g| !is_short(g))
        .map(|g| {
            let (resumed, ms) = (g.resumed_at_s, g.length_ms);
            let what = match g.stream {
                Stream::EffortCommand => format!("loop open: no effort command for {ms:.1} ms"),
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
            summary.duration_s,
            node,
            format!("{short} short gaps (under {INCIDENT_GAP_MS} ms) in its streams over the run"),
        ));
    }
    out
}

/// Shortest real-time gap listed as an incident of its own, ms: the plant's default watchdog.
pub(super) const INCIDENT_GAP_MS: f64 = 50.0;

/// An analyzer gap this long is a fault of the run, a shorter one a note.
pub(super) const ANALYZER_GAP_FAULT_MS: f64 = 500.0;

/// The bag's storage files in its folder, finished (`.mcap`) or not (`.mcap.partial`),
/// sorted by name.
pub(super) fn bag_files(bag_dir: &Path) -> Vec<String> {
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

pub(super) fn print_report(r: &serde_json::Value) {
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
