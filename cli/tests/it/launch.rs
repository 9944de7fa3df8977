//! `eots launch`: the node suite as processes over DDS (inside tests/run's network namespace).

use crate::common;

use common::{assert_refused, eots_env, json, json_env};
use eots_testkit::{dds_allowed, scratch_dir};

fn node_bins_built() {
    let dir = std::path::Path::new(env!("CARGO_BIN_EXE_eots"))
        .parent()
        .unwrap()
        .to_path_buf();
    for n in common::node_executables() {
        assert!(
            dir.join(n).is_file(),
            "{n} not built in {}: build the workspace (tests/run does)",
            dir.display()
        );
    }
}

#[test]
fn lockstep_launch_equals_the_in_process_simulation_and_records_the_run() {
    if !dds_allowed("lockstep_launch_equals_the_in_process_simulation_and_records_the_run") {
        return;
    }
    node_bins_built();
    let dir = scratch_dir("launch_lockstep");
    // Each DDS test on a domain of its own: nextest runs tests at the same time.
    let run = json_env(
        &[
            "launch".as_ref(),
            "--duration".as_ref(),
            "7".as_ref(),
            "--out-dir".as_ref(),
            dir.as_os_str(),
            "--json".as_ref(),
        ],
        &[("ROS_DOMAIN_ID", "81")],
    );
    assert_eq!(run["outcome"], "completed", "{run}");
    for n in run["nodes"].as_array().unwrap() {
        assert_eq!(n["exit_code"], 0, "{n}");
    }
    assert!(run["incidents"].as_array().unwrap().is_empty(), "{run}");
    let sim = json(&["simulate", "--duration", "7", "--json"]);
    for axis in ["pan", "tilt"] {
        for key in [
            "los_rms_urad",
            "los_peak_urad",
            "los_rms_wideband_urad",
            "los_mean_urad",
        ] {
            let a = run["summary"]["axes"][axis][key].as_f64().unwrap();
            let b = sim["axes"][axis][key].as_f64().unwrap();
            assert!(
                (a - b).abs() <= 1e-9 * b.abs(),
                "{axis} {key}: DDS {a} vs in-process {b}"
            );
        }
        assert_eq!(run["summary"]["axes"][axis]["samples"], 7000);
    }
    // The bag holds every period of the loop.
    let bag = run["bag"].as_str().unwrap();
    let info = json(&["info", bag, "--json"]);
    let count = |topic: &str| {
        info["topics"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["name"] == topic)
            .map(|t| t["message_count"].as_u64().unwrap())
    };
    for topic in [
        "/gimbal/gyro",
        "/gimbal/effort_command",
        "/gimbal/los_error",
        "/gimbal/joint_states",
    ] {
        assert_eq!(count(topic), Some(7000), "{topic}");
    }
    // The drone's rate a control period per message (10 samples of the 10 kHz stream), the
    // one-sample topic recorded too but silent in lockstep.
    assert!(count("/disturbance/imu_batch").unwrap() >= 7_001);
    assert_eq!(count("/disturbance/imu"), Some(0));
    assert!(
        std::path::Path::new(bag)
            .with_file_name("metadata.yaml")
            .is_file()
    );
    // `eots simulate --out` writes what the lockstep nodes publish: the same messages, byte for
    // byte, on every gimbal topic (one set of builders, one base-angle integration).
    let sim_bag = dir.join("sim.mcap");
    json(&[
        "simulate".as_ref(),
        "--duration".as_ref(),
        "7".as_ref(),
        "--out".as_ref(),
        sim_bag.as_os_str(),
        "--json".as_ref(),
    ]);
    assert_gimbal_topics_equal(bag.as_ref(), &sim_bag, 7000);
}

/// The same over DDS with everything the suite can run: per axis and in 3-D (pointed 45°
/// aside, 30° down), each on a 25 Hz isolator, with the pointing loop on a drifting, noisy INS
/// corrected by a 30 Hz tracker (its frames on `tracker/los_error`, 50 ms late), and friction
/// feedforward on both axes from a quantized encoder and from the gyros (payload less drone),
/// and a disturbance observer. Every figure equals `eots simulate`'s exactly, and the gimbal
/// topics equal `simulate --out`'s byte for byte.
#[test]
fn lockstep_with_isolator_pointing_loop_tracker_and_feedforward_equals_the_simulation() {
    let name = "lockstep_with_isolator_pointing_loop_tracker_and_feedforward_equals_the_simulation";
    if !dds_allowed(name) {
        return;
    }
    node_bins_built();
    let dir = scratch_dir("launch_lockstep_held");
    let tracker = "isolator:\n  natural_hz: 25.0\n  damping: 0.1\n\
                   pointing_loop:\n  bandwidth_hz: 5.0\n  ins:\n    rate_hz: 200.0\n    \
                   attitude_noise_rad: 2.0e-5\n    drift_rad_s: 2.0e-5\n  tracker:\n    \
                   rate_hz: 30.0\n    latency_s: 0.05\n    noise_rad: 2.0e-5\n    \
                   correction_hz: 0.5\n";
    let feedforward = "  remedies:\n    friction_compensation:\n      coulomb_nm: 0.001\n      \
                       viscous_nm_s_per_rad: 0.0012\n      smoothing_rad_s: 0.002\n      \
                       encoder_resolution_rad: 6.0e-6\n    base_rate_feedforward:\n      \
                       coulomb_nm: 0.0003\n      viscous_nm_s_per_rad: 0.0003\n      \
                       smoothing_rad_s: 0.002\n    disturbance_observer:\n      \
                       inertia_kg_m2: 0.0009\n      viscous_nm_s_per_rad: 0.0017\n      \
                       q_hz: 20.0\n      delay_samples: 1\n";
    let held = |file: &str| {
        let text = eots_testkit::without_pointing_loop(&eots_testkit::config_text(file));
        let text = text
            .replace(
                "pan:\n  base_axis: yaw",
                &format!("{tracker}pan:\n  base_axis: yaw"),
            )
            .replace(
                "tilt:\n  base_axis: pitch",
                &format!("{feedforward}tilt:\n  base_axis: pitch"),
            );
        // 3 s, 1 s of it settling: the 5 Hz angle loop has settled by then.
        let text = text.replace("settle_s: 5.0", "settle_s: 1.0");
        format!("{}\n{feedforward}", text.trim_end())
    };
    let launch_text = std::fs::read_to_string(
        eots_testkit::workspace_root().join("launch_configs/paper_launch.yaml"),
    )
    .unwrap();
    for (file, domain) in [("paper.yaml", "91"), ("paper_pointed.yaml", "92")] {
        let config = dir.join(format!("held_{file}"));
        std::fs::write(&config, held(file)).unwrap();
        let launch = dir.join(format!("launch_{file}"));
        std::fs::write(
            &launch,
            launch_text.replace(
                "gimbal_config: paper.yaml",
                &format!("gimbal_config: {}", config.display()),
            ),
        )
        .unwrap();
        let run = json_env(
            &[
                "launch".as_ref(),
                launch.as_os_str(),
                "--duration".as_ref(),
                "3".as_ref(),
                "--out-dir".as_ref(),
                dir.join(format!("runs_{file}")).as_os_str(),
                "--json".as_ref(),
            ],
            &[("ROS_DOMAIN_ID", domain)],
        );
        assert_eq!(run["outcome"], "completed", "{file}: {run}");
        assert!(run["incidents"].as_array().unwrap().is_empty(), "{run}");
        assert_eq!(run["summary"]["pointing_loop"], true);
        let sim = json(&[
            "simulate".as_ref(),
            "--config".as_ref(),
            config.as_os_str(),
            "--duration".as_ref(),
            "3".as_ref(),
            "--json".as_ref(),
        ]);
        assert_eq!(sim["pointing_loop"], true);
        assert_eq!(
            sim["remedies"],
            serde_json::json!([
                "friction_compensation",
                "base_rate_feedforward",
                "disturbance_observer",
                "isolator"
            ])
        );
        for axis in ["pan", "tilt"] {
            for key in [
                "los_rms_urad",
                "los_jitter_urad",
                "los_drift_urad",
                "los_peak_urad",
                "los_rms_wideband_urad",
                "los_mean_urad",
            ] {
                let a = run["summary"]["axes"][axis][key].as_f64().unwrap();
                let b = sim["axes"][axis][key].as_f64().unwrap();
                assert_eq!(a, b, "{file} {axis} {key}: DDS {a} vs in-process {b}");
            }
        }
        let bag = run["bag"].as_str().unwrap();
        let sim_bag = dir.join(format!("sim_{file}.mcap"));
        json(&[
            "simulate".as_ref(),
            "--config".as_ref(),
            config.as_os_str(),
            "--duration".as_ref(),
            "3".as_ref(),
            "--out".as_ref(),
            sim_bag.as_os_str(),
            "--json".as_ref(),
        ]);
        assert_gimbal_topics_equal(bag.as_ref(), &sim_bag, 3000);
    }
}

/// Issue 15's lockstep wire changes leave the run the simulation: with `/clock` every period
/// and an Imu per disturbance sample (the wire before), and with `/clock` every 50 ms and a
/// source only 5 ms ahead of it (the plant must tell the time whenever it waits for the
/// disturbance, or the run stalls), the LOS equals `eots simulate`'s to the last bit.
#[test]
fn lockstep_equals_the_simulation_whatever_the_clock_cadence_and_the_disturbance_framing() {
    let name =
        "lockstep_equals_the_simulation_whatever_the_clock_cadence_and_the_disturbance_framing";
    if !dds_allowed(name) {
        return;
    }
    node_bins_built();
    let dir = scratch_dir("launch_lockstep_wire");
    let root = eots_testkit::workspace_root().join("launch_configs");
    let launch_text = std::fs::read_to_string(root.join("paper_launch.yaml")).unwrap();
    let sim = json(&["simulate", "--duration", "6", "--json"]);
    for (case, plant, source, domain) in [
        (
            "clock every period, an Imu per sample",
            "0.0",
            "batch_samples: 0",
            "95",
        ),
        (
            "clock every 50 ms, source 5 ms ahead",
            "0.05",
            "lookahead_s: 0.005",
            "96",
        ),
    ] {
        let text = launch_text
            .replace(
                "gimbal_config: paper.yaml",
                &format!("gimbal_config: {}", root.join("paper.yaml").display()),
            )
            .replace(
                "  - executable: gimbal_plant\n    restart: never\n",
                &format!(
                    "  - executable: gimbal_plant\n    restart: never\n    parameters:\n      clock_period_s: {plant}\n"
                ),
            )
            .replace(
                "      mode: synth\n",
                &format!("      mode: synth\n      {source}\n"),
            );
        assert!(
            text.contains("clock_period_s") && text.contains(source),
            "{case}"
        );
        let launch = dir.join(format!("launch_{domain}.yaml"));
        std::fs::write(&launch, text).unwrap();
        let run = json_env(
            &[
                "launch".as_ref(),
                launch.as_os_str(),
                "--duration".as_ref(),
                "6".as_ref(),
                "--out-dir".as_ref(),
                dir.join(format!("runs_{domain}")).as_os_str(),
                "--json".as_ref(),
            ],
            &[("ROS_DOMAIN_ID", domain)],
        );
        assert_eq!(run["outcome"], "completed", "{case}: {run}");
        for axis in ["pan", "tilt"] {
            for key in ["los_rms_urad", "los_peak_urad", "los_mean_urad"] {
                let a = run["summary"]["axes"][axis][key].as_f64().unwrap();
                let b = sim["axes"][axis][key].as_f64().unwrap();
                assert_eq!(a, b, "{case}: {axis} {key}: DDS {a} vs in-process {b}");
            }
        }
    }
}

/// The lockstep `bag` holds `periods` messages on each gimbal topic, each byte for byte the one
/// `simulate --out` wrote to `sim_bag`.
fn assert_gimbal_topics_equal(bag: &std::path::Path, sim_bag: &std::path::Path, periods: usize) {
    for topic in [
        "/gimbal/gyro",
        "/gimbal/joint_states",
        "/gimbal/effort_command",
        "/gimbal/los_error",
    ] {
        let (over_dds, in_process) = (payloads(bag, topic), payloads(sim_bag, topic));
        assert_eq!(over_dds.len(), periods, "{}: {topic}", bag.display());
        assert_eq!(over_dds.len(), in_process.len(), "{topic}");
        if let Some(k) = (0..over_dds.len()).find(|&k| over_dds[k] != in_process[k]) {
            panic!("{topic}: message {k} differs between the lockstep bag and simulate --out");
        }
    }
}

/// The payloads of `topic` in `bag`, in the order written.
fn payloads(bag: &std::path::Path, topic: &str) -> Vec<Vec<u8>> {
    let bytes = std::fs::read(bag).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| m.data.to_vec())
        .collect()
}

#[test]
fn a_node_that_fails_to_start_fails_the_run_with_the_reason_in_its_log() {
    if !dds_allowed("a_node_that_fails_to_start_fails_the_run_with_the_reason_in_its_log") {
        return;
    }
    node_bins_built();
    let dir = scratch_dir("launch_failure");
    let cfg = dir.join("bad_gain.yaml");
    let paper = std::fs::read_to_string(
        eots_testkit::workspace_root().join("launch_configs/paper_launch.yaml"),
    )
    .unwrap();
    let text = paper
        .replace("gimbal_config: paper.yaml", &format!("gimbal_config: {}", eots_testkit::workspace_root().join("launch_configs/paper.yaml").display()))
        .replace("  - executable: stabilization_controller\n    restart: never\n", "  - executable: stabilization_controller\n    restart: on-failure\n    max_restarts: 1\n    parameters:\n      pan.kp_nm_s_per_rad: -1.0\n");
    std::fs::write(&cfg, text).unwrap();
    let out = eots_env(
        &[
            "launch".as_ref(),
            cfg.as_os_str(),
            "--duration".as_ref(),
            "7".as_ref(),
            "--no-record".as_ref(),
            "--out-dir".as_ref(),
            dir.as_os_str(),
        ],
        &[("ROS_DOMAIN_ID", "82")],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let last = stderr.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("eots: error: a node failed: stabilization_controller exited with code 2"),
        "{last}"
    );
    // Restarted once per its policy, then given up; the report says so.
    assert!(stdout.contains("restarted (1 of 1)"), "{stdout}");
    let log = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .find(|e| e.file_name().to_string_lossy().starts_with("run-"))
        .map(|e| e.path().join("logs/stabilization_controller.err.log"))
        .unwrap();
    let log = std::fs::read_to_string(log).unwrap();
    assert!(log.contains("pan.kp_nm_s_per_rad"), "{log}");
}

#[test]
fn bad_launch_configs_are_refused_naming_the_problem() {
    let dir = scratch_dir("launch_bad");
    let paper = std::fs::read_to_string(
        eots_testkit::workspace_root().join("launch_configs/paper_launch.yaml"),
    )
    .unwrap();
    for (name, text, needle) in [
        (
            "format.yaml",
            paper.replace("eots-launch/1", "eots-launch/9"),
            "eots-launch/1",
        ),
        (
            "exe.yaml",
            paper.replace("executable: los_analyzer", "executable: rm"),
            "unknown executable",
        ),
        (
            "missing.yaml",
            paper.replace("  - executable: los_analyzer\n    restart: never\n", ""),
            "los_analyzer is missing",
        ),
        (
            "duration.yaml",
            paper.replace("duration_s: 20.0", "duration_s: -1"),
            "duration_s",
        ),
        (
            "field.yaml",
            paper.replace("time: lockstep", "time: lockstep\nspeed: 3"),
            "speed",
        ),
        (
            "gimbal.yaml",
            paper.replace("gimbal_config: paper.yaml", "gimbal_config: nowhere.yaml"),
            "nowhere.yaml",
        ),
        ("yaml.yaml", "nodes: [".to_string(), "yaml.yaml"),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        assert_refused(
            &[
                "launch".as_ref(),
                p.as_os_str(),
                "--out-dir".as_ref(),
                dir.as_os_str(),
            ],
            &[needle],
        );
    }
    assert_refused(&["launch", "--duration", "0"], &["--duration"]);
    assert_refused(
        &["launch", "/nonexistent/launch.yaml"],
        &["/nonexistent/launch.yaml"],
    );
}

#[test]
fn ctrl_c_stops_a_real_time_run_cleanly_and_keeps_the_recording() {
    if !dds_allowed("ctrl_c_stops_a_real_time_run_cleanly_and_keeps_the_recording") {
        return;
    }
    node_bins_built();
    let dir = scratch_dir("launch_ctrl_c");
    // The real-time config, with a short settling time so that the summary exists however
    // slowly a busy machine starts the nodes.
    let root = eots_testkit::workspace_root();
    let text = std::fs::read_to_string(root.join("launch_configs/realtime_launch.yaml"))
        .unwrap()
        .replace("gimbal_config: paper.yaml", &format!("gimbal_config: {}", root.join("launch_configs/paper.yaml").display()))
        .replace("  - executable: los_analyzer\n    restart: never\n", "  - executable: los_analyzer\n    restart: never\n    parameters:\n      settle_s: 1.0\n");
    assert!(text.contains("settle_s: 1.0"));
    let cfg = dir.join("realtime.yaml");
    std::fs::write(&cfg, text).unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_eots"))
        .args([
            "launch".as_ref(),
            cfg.as_os_str(),
            "--duration".as_ref(),
            "120".as_ref(),
            "--out-dir".as_ref(),
            dir.as_os_str(),
            "--json".as_ref(),
        ])
        .env("ROS_DOMAIN_ID", "83")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Once the loop is closed, 4 s of it (3 s past the analyzer's settling time), then Ctrl-C.
    let mut log = common::LiveStderr::of(&mut child);
    log.wait_for(
        "stabilization_controller",
        "acted on: loop closed",
        1,
        std::time::Duration::from_secs(30),
    );
    std::thread::sleep(std::time::Duration::from_secs(4));
    let sent = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let stderr = log.rest();
    assert!(out.status.success(), "{stderr}");
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(run["outcome"], "interrupted");
    assert!(run["wall_s"].as_f64().unwrap() < 30.0, "{run}");
    for n in run["nodes"].as_array().unwrap() {
        assert_eq!(
            n["exit_code"], 0,
            "{n}: every node stopped on SIGINT, none killed"
        );
    }
    // Several seconds of real-time data at 1 kHz (after start-up and discovery): the analyzer's
    // summary covers what came after the settling time, and the recorder finished its file.
    let pan = &run["summary"]["axes"]["pan"];
    assert!(pan["samples"].as_u64().unwrap() > 2_000, "{run}");
    assert!(pan["los_rms_urad"].as_f64().unwrap() > 0.0);
    let info = json(&["info", run["bag"].as_str().unwrap(), "--json"]);
    let topics = info["topics"].as_array().unwrap();
    assert_eq!(topics.len(), 5, "{info}");
    for t in topics.iter().filter(|t| t["name"] != "/los/statistics") {
        assert!(t["message_count"].as_u64().unwrap() > 1_000, "{t}");
    }
}
