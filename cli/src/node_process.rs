//! What every command that starts node processes shares (`eots launch`, `eots identify
//! --live`): finding a node executable, tying a node's life to ours, signalling it, reading how
//! it ended.

use std::path::{Path, PathBuf};
use std::process::{Child, Command};

use anyhow::{Result, bail};
use nix::sys::signal::Signal;
use nix::unistd::Pid;

/// The node executable `exe` in `dir`, or a one-line error saying how to get it.
pub fn node_bin(dir: &Path, exe: &str) -> Result<PathBuf> {
    let p = dir.join(exe);
    if !p.is_file() {
        bail!(
            "{}: node executable not found (build the suite: cargo build --release, or give \
             --node-dir)",
            p.display()
        );
    }
    Ok(p)
}

/// The node started by `command` gets SIGTERM when this process dies (SIGKILL, a crash), and
/// stops and finishes its files instead of running on as an orphan: a gimbal driven by an
/// orphaned identifier or controller would keep moving.
pub fn die_with_this_process(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    let parent = Pid::from_raw(std::process::id() as i32);
    // SAFETY: runs in the forked child before exec and only makes async-signal-safe calls
    // (prctl, getppid), allocating nothing: another thread may have held the allocator at the
    // fork.
    unsafe {
        command.pre_exec(move || {
            nix::sys::prctl::set_pdeathsig(Signal::SIGTERM)?;
            // We may have died between fork and prctl: then nobody would signal the node.
            if nix::unistd::getppid() != parent {
                return Err(nix::errno::Errno::ESRCH.into());
            }
            Ok(())
        });
    }
}

pub fn signal(child: &Child, sig: Signal) {
    // A pid we spawned and have not reaped yet, so it is still ours.
    let _ = nix::sys::signal::kill(Pid::from_raw(child.id() as i32), sig);
}

/// An exit as a person reads it: the code, or the signal that ended the process.
pub fn describe_exit(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exited with code {code}"),
        (None, Some(sig)) => format!("killed by signal {sig}"),
        (None, None) => "ended".to_string(),
    }
}
