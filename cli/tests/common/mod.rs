//! Running the `eots` binary from tests, and the inputs it reads.

#![allow(dead_code)]

pub mod inputs;

use std::path::Path;
use std::process::{Command, Output};

/// The node executables `eots launch` starts.
pub const NODE_EXECUTABLES: [&str; 5] = [
    "disturbance_source",
    "gimbal_plant",
    "stabilization_controller",
    "los_analyzer",
    "recorder",
];

/// Empty files named like the node executables in `dir`: `eots launch --check` looks for them
/// and never runs them.
pub fn write_fake_nodes(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    for n in NODE_EXECUTABLES {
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
