//! Faults in a running real-time suite: the controller, then the plant, then the source are
//! killed (SIGKILL) mid-run. The plant zeroes the torque within its watchdog time (checked in
//! the bag), the analyzer marks the open loop and the LOS gap, the launcher restarts each node
//! per its policy, and the final report lists every incident. Opens DDS: only inside tests/run's
//! network namespace.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::LiveStderr;
use eots_msgs::decode_cdr;
use eots_msgs::sensor_msgs::JointState;
use eots_testkit::{dds_allowed, scratch_dir, workspace_root};

/// The plant's default watchdog, s.
const WATCHDOG_S: f64 = 0.05;

/// Children of `parent` by the first 15 characters of their executable name (`comm`).
fn children(parent: u32) -> BTreeMap<String, u32> {
    let mut out = BTreeMap::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...: comm may hold spaces, so split at the last ')'.
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let comm = stat[open + 1..close].to_string();
        let ppid = stat[close + 2..]
            .split(' ')
            .nth(1)
            .and_then(|p| p.parse::<u32>().ok());
        if ppid == Some(parent) {
            out.insert(comm, pid);
        }
    }
    out
}

/// Waits until `parent` has a running child named `comm` (as `/proc` truncates it), then
/// kills it with SIGKILL; returns the wall time of the kill, s since the epoch.
fn kill_child(parent: u32, comm: &str) -> f64 {
    let until = Instant::now() + Duration::from_secs(20);
    loop {
        if let Some(pid) = children(parent).get(comm) {
            let t = unix_s();
            let ok = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status()
                .unwrap();
            assert!(ok.success());
            return t;
        }
        assert!(Instant::now() < until, "no {comm} child of the launcher");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

/// (publish time s, payload) of every message on `topic` in the run's bag.
fn messages(bag: &Path, topic: &str) -> Vec<(f64, Vec<u8>)> {
    let bytes = std::fs::read(bag).unwrap();
    let mut out: Vec<(f64, Vec<u8>)> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| (m.publish_time as f64 * 1e-9, m.data.to_vec()))
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

#[test]
fn killed_nodes_are_survived_restarted_and_reported() {
    if !dds_allowed("killed_nodes_are_survived_restarted_and_reported") {
        return;
    }
    let dir = scratch_dir("launch_faults");
    let root = workspace_root();
    let text = std::fs::read_to_string(root.join("launch_configs/realtime_launch.yaml"))
        .unwrap()
        .replace(
            "gimbal_config: paper.yaml",
            &format!("gimbal_config: {}", root.join("launch_configs/paper.yaml").display()),
        )
        .replace(
            "  - executable: los_analyzer\n    restart: never\n",
            "  - executable: los_analyzer\n    restart: never\n    parameters:\n      settle_s: 1.0\n",
        );
    assert!(text.contains("settle_s: 1.0") && text.contains("restart: on-failure"));
    let cfg = dir.join("faults.yaml");
    std::fs::write(&cfg, text).unwrap();
    let mut launcher = Command::new(env!("CARGO_BIN_EXE_eots"))
        .args([
            "launch".as_ref(),
            cfg.as_os_str(),
            "--duration".as_ref(),
            "18".as_ref(),
        ])
        .args(["--out-dir".as_ref(), dir.as_os_str(), "--json".as_ref()])
        .env("ROS_DOMAIN_ID", "86")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let launched_unix_s = unix_s();
    let pid = launcher.id();
    let mut log = LiveStderr::of(&mut launcher);
    // Each fault once the loop is closed (the controller says when), then a second of the loop
    // running, so that every stream has history before it is cut.
    let up = Duration::from_secs(15);
    let controller = "stabilization_controller";
    log.wait_for(controller, "acted on: loop closed", 1, up);
    std::thread::sleep(Duration::from_secs(1));
    let controller_killed = kill_child(pid, "stabilization_c");
    log.wait_for(controller, "acted on: loop closed", 2, up); // the restarted controller acts
    std::thread::sleep(Duration::from_secs(1));
    let plant_killed = kill_child(pid, "gimbal_plant");
    log.wait_for(controller, "gyro back: loop closed again", 1, up); // the restarted plant's gyro is back
    std::thread::sleep(Duration::from_secs(1));
    let source_killed = kill_child(pid, "disturbance_sou");
    let stdout = {
        use std::io::Read;
        let mut out = Vec::new();
        launcher
            .stdout
            .take()
            .unwrap()
            .read_to_end(&mut out)
            .unwrap();
        out
    };
    let status = launcher.wait().unwrap();
    let stderr = log.rest();
    // The source died with seconds of the run left: a stall starting later would show.
    assert!(
        source_killed - launched_unix_s < 12.0,
        "the faults came too late to watch the run after them: {:.1} s",
        source_killed - launched_unix_s
    );
    // Every node ran to the end, but the loop was open: the run is degraded, and says so.
    assert!(!status.success(), "a run with faults exited 0:\n{stderr}");
    assert!(
        stderr.contains("the run completed with"),
        "no one-line reason:\n{stderr}"
    );
    let run: serde_json::Value = serde_json::from_slice(&stdout).unwrap();
    assert_eq!(run["outcome"], "degraded", "{run}");
    let t0 = launched_unix_s;
    eprintln!(
        "killed the controller at {:.2} s, the plant at {:.2} s, the source at {:.2} s",
        controller_killed - t0,
        plant_killed - t0,
        source_killed - t0
    );

    // The launcher restarted each once, and says so.
    let restarts: BTreeMap<String, u64> = run["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| {
            (
                n["executable"].as_str().unwrap().to_string(),
                n["restarts"].as_u64().unwrap(),
            )
        })
        .collect();
    for exe in [
        "stabilization_controller",
        "gimbal_plant",
        "disturbance_source",
    ] {
        assert_eq!(restarts[exe], 1, "{exe}: {run}");
    }
    let incidents: Vec<String> = run["incidents"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| {
            format!(
                "{:.2} s {} {}",
                i["t_s"].as_f64().unwrap(),
                i["node"].as_str().unwrap(),
                i["what"].as_str().unwrap()
            )
        })
        .collect();
    for line in &incidents {
        eprintln!("incident: {line}");
    }
    let has = |node: &str, what: &str| {
        incidents
            .iter()
            .any(|l| l.contains(node) && l.contains(what))
    };
    for node in [
        "stabilization_controller",
        "gimbal_plant",
        "disturbance_source",
    ] {
        assert!(
            has(node, "killed by signal 9"),
            "{node} kill not reported: {incidents:#?}"
        );
        assert!(
            has(node, "restarted (1 of 3)"),
            "{node} restart not reported: {incidents:#?}"
        );
    }
    // The plant's watchdog acted on the silent controller, and the (restarted) plant on the
    // silent source; the analyzer saw the open loop and the LOS stream stop.
    assert!(
        has("gimbal_plant", "watchdog: no effort command"),
        "{incidents:#?}"
    );
    assert!(
        has("gimbal_plant", "watchdog: no disturbance sample"),
        "{incidents:#?}"
    );
    assert!(
        has("los_analyzer", "loop open: no effort command"),
        "{incidents:#?}"
    );
    assert!(has("los_analyzer", "gap of"), "{incidents:#?}");
    let summary = &run["summary"];
    assert!(summary["command_gaps"].as_u64().unwrap() >= 1, "{summary}");
    assert!(summary["gaps"].as_u64().unwrap() >= 1, "{summary}");

    // In the bag: after the controller died, the applied torque (joint_states effort) is zero
    // no later than the watchdog time after the last command was sent. The plant checks at
    // each 1 ms period; transport and an unprivileged scheduler on a busy 2-core machine add
    // up to a few ms more, hence the 25 ms allowance.
    let bag = Path::new(run["bag"].as_str().unwrap());
    let commands = messages(bag, "/gimbal/effort_command");
    let last_command = commands
        .iter()
        .map(|c| c.0)
        .filter(|&t| t < controller_killed + 0.01)
        .fold(f64::NAN, f64::max);
    assert!(
        last_command > controller_killed - 0.1,
        "commands until the kill: {last_command}"
    );
    let joints = messages(bag, "/gimbal/joint_states");
    let zero_at = joints
        .iter()
        .filter_map(|(_, data)| {
            let js: JointState = decode_cdr(data).unwrap();
            let t = js.header.stamp.to_nanos() as f64 * 1e-9;
            (t > last_command && js.effort.iter().all(|e| *e == 0.0)).then_some(t)
        })
        .next()
        .expect("the torque went to zero after the controller died");
    let after_ms = (zero_at - last_command) * 1e3;
    eprintln!("torque zero {after_ms:.1} ms after the last command (watchdog {WATCHDOG_S} s)");
    assert!(
        after_ms <= WATCHDOG_S * 1e3 + 25.0,
        "torque zeroed {after_ms:.1} ms after the last command"
    );
    // The report is also kept in the run folder.
    let kept: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(run["run_dir"].as_str().unwrap()).join("launch.json"))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(kept["incidents"], run["incidents"]);
}
