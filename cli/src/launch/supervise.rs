//! Supervision of a running suite: exits, restarts by policy, the end of the run, and the
//! shutdown order (the analyzer finishes with the last samples, the recorder stops last).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Result;

use super::config::RestartPolicy;
use super::process::{Proc, describe_exit, spawn, stop};
use super::report::{Incident, harvest_stats};

/// What supervision needs of the run.
pub(super) struct Supervision<'a> {
    pub(super) bin_dir: &'a Path,
    pub(super) logs: &'a Path,
    pub(super) env: &'a [(String, String)],
    pub(super) run_dir: &'a Path,
    pub(super) lockstep: bool,
    pub(super) duration_s: f64,
    pub(super) started: Instant,
    pub(super) started_unix_s: f64,
    pub(super) interrupted: &'a AtomicBool,
}

/// Watches the nodes until the run ends (lockstep: the plant finished; real time: the
/// duration), a signal comes, or a node fails beyond its restart policy; every exit and restart
/// is an incident. Returns the outcome: `completed`, `interrupted` or `failed`.
pub(super) fn supervise(
    procs: &mut [Proc],
    ctx: &Supervision,
    incidents: &mut Vec<Incident>,
) -> Result<&'static str> {
    let Supervision {
        bin_dir,
        logs,
        env,
        run_dir,
        lockstep,
        duration_s,
        started,
        started_unix_s,
        interrupted,
    } = *ctx;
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
            incidents.extend(harvest_stats(run_dir, p, started_unix_s));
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
                spawn(bin_dir, p, logs, env)?;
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
    Ok(outcome)
}

/// Stops every node: after a completed run the loop first and the analyzer given time to
/// finish with the last samples; the recorder always last.
pub(super) fn shut_down(procs: &mut [Proc], outcome: &str, lockstep: bool, grace: Duration) {
    if outcome == "completed" {
        // Let the analyzer finish with the last samples, then stop the rest, the recorder last.
        stop(
            procs,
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
        procs,
        &[
            "disturbance_source",
            "gimbal_plant",
            "stabilization_controller",
            "los_analyzer",
        ],
        grace,
    );
    stop(procs, &["recorder"], grace);
}
