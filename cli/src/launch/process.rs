//! The node processes: spawning one with its parameters and logs, and stopping them.

use nix::sys::signal::Signal::{SIGINT, SIGKILL};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

pub(super) use crate::node_process::{describe_exit, node_bin};
use crate::node_process::{die_with_this_process, signal};

/// A supervised node process.
pub(super) struct Proc {
    pub(super) entry: NodeEntry,
    pub(super) name: String,
    pub(super) params_file: PathBuf,
    pub(super) child: Option<Child>,
    pub(super) restarts: u32,
    pub(super) exit_code: Option<i32>,
    /// Stopped by us (shutdown), not failed.
    pub(super) stopping: bool,
    /// What the node's output threads saw: its last error line, and a log write that failed.
    pub(super) output: Arc<Mutex<NodeOutput>>,
}

#[derive(Debug, Default)]
pub(super) struct NodeOutput {
    /// The node's last line on stderr that says `error` (its one-line reason for exiting).
    pub(super) last_error: Option<String>,
    /// The first failed write of its log files.
    pub(super) log_failure: Option<String>,
}

pub(super) fn unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

pub(super) fn spawn(
    bin_dir: &Path,
    p: &mut Proc,
    logs: &Path,
    env: &[(String, String)],
) -> Result<()> {
    let bin = node_bin(bin_dir, &p.entry.executable)?;
    let mut command = Command::new(&bin);
    die_with_this_process(&mut command);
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

use super::config::NodeEntry;

/// Ask the named nodes to stop (SIGINT), wait up to `timeout`, then kill what is left.
pub(super) fn stop(procs: &mut [Proc], names: &[&str], timeout: Duration) {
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
