//! Running the `eots` binary from tests, and the inputs it reads.

#![allow(dead_code)]

pub mod inputs;

use std::path::Path;
use std::process::{Command, Output};

/// The node executables `eots launch` starts (the suite's registry).
pub fn node_executables() -> impl Iterator<Item = &'static str> {
    eots_nodes::contract::registry::executables()
}

/// Empty files named like the node executables in `dir`: `eots launch --check` looks for them
/// and never runs them.
pub fn write_fake_nodes(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    for n in node_executables() {
        std::fs::write(dir.join(n), b"").unwrap();
    }
}

pub fn eots<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eots"))
        .args(args)
        .output()
        .expect("run the eots binary")
}

/// `eots args` with extra environment variables (e.g. a `ROS_DOMAIN_ID` of the test's own, so
/// DDS tests running at the same time cannot hear each other).
pub fn eots_env<S: AsRef<std::ffi::OsStr>>(args: &[S], env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eots"))
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("run the eots binary")
}

/// Like [`json`], with extra environment variables.
pub fn json_env<S: AsRef<std::ffi::OsStr>>(args: &[S], env: &[(&str, &str)]) -> serde_json::Value {
    let out = eots_env(args, env);
    assert!(
        out.status.success(),
        "eots failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

pub fn json<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> serde_json::Value {
    let out = eots(args);
    assert!(
        out.status.success(),
        "eots failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// Exit code 2, exactly one line on stderr, `eots: error: …` mentioning every `needle`.
pub fn assert_refused<S: AsRef<std::ffi::OsStr>>(args: &[S], needles: &[&str]) -> String {
    assert_one_error_line(&eots(args), "eots: error: ", needles)
}

/// `out` is a refusal: exit code 2, no panic, exactly one non-empty line on stderr that starts
/// with `prefix` and mentions every `needle`. Returns that line.
pub fn assert_one_error_line(out: &Output, prefix: &str, needles: &[&str]) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "exit code; stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected, got: {stderr}");
    assert!(lines[0].starts_with(prefix), "{stderr}");
    assert!(lines[0].len() > prefix.len(), "empty message: {stderr}");
    for n in needles {
        assert!(lines[0].contains(n), "'{n}' missing from: {stderr}");
    }
    stderr
}

pub fn name(p: &Path) -> String {
    p.file_name().unwrap().to_string_lossy().to_string()
}

/// A EuRoC-layout CSV of `seconds` at `rate_hz` with a broadband-ish signal; `edit` may alter
/// (t_ns, gyro) rows before writing.
pub fn write_csv(
    path: &Path,
    rate_hz: f64,
    seconds: f64,
    mut edit: impl FnMut(usize, &mut i64, &mut [f64; 3]),
) {
    let n = (rate_hz * seconds) as usize;
    let mut text = String::from(
        "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1]\n",
    );
    for i in 0..n {
        let t = i as f64 / rate_hz;
        let mut t_ns = 1_000_000_000 + (t * 1e9).round() as i64;
        let mut g = [
            0.1 * (t * 0.7).sin() + 0.02 * (t * 71.0).sin(),
            0.05 * (t * 1.3).cos() + 0.01 * (t * 230.0).sin(),
            0.03 + 0.04 * (t * 0.31).sin(),
        ];
        edit(i, &mut t_ns, &mut g);
        text.push_str(&format!("{t_ns},{},{},{}\n", g[0], g[1], g[2]));
    }
    std::fs::write(path, text).unwrap();
}

/// The stderr of a running `eots launch`, read as it comes: a test waits for what the nodes
/// say (readiness) instead of sleeping a guessed time, and keeps every line for its asserts.
pub struct LiveStderr {
    lines: std::sync::mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl LiveStderr {
    /// Takes over `child`'s piped stderr.
    pub fn of(child: &mut std::process::Child) -> Self {
        use std::io::BufRead;
        let stderr = child.stderr.take().expect("stderr piped");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stderr)
                .lines()
                .map_while(Result::ok)
            {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        LiveStderr {
            lines: rx,
            seen: Vec::new(),
        }
    }

    /// Waits until the `n`-th line (counting from 1, over the whole run) that comes from node
    /// `node` (the launcher prefixes `[node]`) and contains `needle`; panics after `timeout`
    /// with everything seen.
    pub fn wait_for(&mut self, node: &str, needle: &str, n: usize, timeout: std::time::Duration) {
        let prefix = format!("[{node}]");
        let matches = |l: &String| l.starts_with(&prefix) && l.contains(needle);
        let until = std::time::Instant::now() + timeout;
        while self.seen.iter().filter(|l| matches(l)).count() < n {
            let left = until.saturating_duration_since(std::time::Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => self.seen.push(line),
                Err(_) => panic!(
                    "no line {n} of {prefix} saying {needle:?} within {timeout:?}:\n{}",
                    self.seen.join("\n")
                ),
            }
        }
    }

    /// Every line, once the process has ended.
    pub fn rest(mut self) -> String {
        self.seen.extend(self.lines.iter());
        self.seen.join("\n")
    }
}
