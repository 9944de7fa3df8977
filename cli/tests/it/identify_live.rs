//! `eots identify --live` (issue 13, items 1-2, 4): the identifier node against a plant whose
//! inertia and friction it does not know, over DDS, recorded, the identified config written and
//! the bag fitted offline (`eots identify BAG`) alike; without `--config`, on the wall clock,
//! against a plant someone else started (what a real gimbal's driver is); a plant with far less
//! friction than expected trips the rate limit and the command fails in one line; and the whole
//! path from an unknown plant to verified robust gains. Opens DDS: runs only inside tests/run's
//! network namespace.

use crate::common;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use eots_core::gimbal_config::{GimbalAxis, GimbalConfig};
use eots_core::tune::robust::PlantVariant;
use eots_testkit::{scratch_dir, workspace_root};

/// The paper config, each axis' (J, F_s, F_c, c) scaled.
fn write_hidden(path: &Path, scale: [(f64, f64, f64, f64); 2]) -> GimbalConfig {
    let text = std::fs::read_to_string(workspace_root().join("launch_configs/paper.yaml")).unwrap();
    let mut cfg = GimbalConfig::from_yaml(&text).unwrap();
    cfg.disturbance.profile = "embedded:paper".into();
    for (axis, (j, fs, fc, c)) in GimbalAxis::ALL.into_iter().zip(scale) {
        PlantVariant::mechanics(j, fs, fc, c).scale_plant(&mut cfg.axis_mut(axis).plant);
    }
    std::fs::write(path, cfg.to_yaml()).unwrap();
    cfg
}

/// The identified config against the truth: inertia within 5 %, breakaway and Coulomb within
/// 10 %, viscous within 15 %, everything else the nominal (paper) config's; the `--json` report
/// gives the written values.
fn check_identified(
    axes: &[GimbalAxis],
    identified: &GimbalConfig,
    truth: &GimbalConfig,
    live: &serde_json::Value,
) {
    for &axis in axes {
        let got = identified.axis(axis).plant;
        let want = truth.axis(axis).plant;
        let err = |g: f64, w: f64| (g / w - 1.0).abs();
        assert!(
            err(got.inertia_kg_m2, want.inertia_kg_m2) < 0.05,
            "{axis:?}: {got:?} vs {want:?}"
        );
        assert!(
            err(got.friction.static_nm, want.friction.static_nm) < 0.10,
            "{axis:?}: {got:?}"
        );
        assert!(
            err(got.friction.coulomb_nm, want.friction.coulomb_nm) < 0.10,
            "{axis:?}: {got:?}"
        );
        assert!(
            err(
                got.friction.viscous_nm_s_per_rad,
                want.friction.viscous_nm_s_per_rad
            ) < 0.15,
            "{axis:?}: {got:?}"
        );
        assert_eq!(
            identified.axis(axis).controller,
            truth.axis(axis).controller
        );
        let j = &live["axes"][axis.name()];
        assert_eq!(j["inertia_kg_m2"].as_f64(), Some(got.inertia_kg_m2));
    }
}

/// Without `--config` the command starts no plant: it identifies whatever answers on the
/// topics, on the wall clock, as it would a real gimbal's driver. Here that is a real-time
/// `gimbal_plant` on a bench of a hidden config, started by the test; tilt only (about 25 s),
/// with a plan for short travel.
#[test]
fn live_identification_of_a_plant_already_on_the_topics_in_real_time() {
    if !eots_testkit::dds_allowed(
        "live_identification_of_a_plant_already_on_the_topics_in_real_time",
    ) {
        return;
    }
    let dir = scratch_dir("identify_live_real_time");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let truth_path = dir.join("gimbal_on_the_bench.yaml");
    let truth = write_hidden(&truth_path, [(1.2, 1.1, 0.9, 1.2), (1.3, 0.8, 0.7, 1.4)]);
    let domain = "74";
    let plant_exe = Path::new(env!("CARGO_BIN_EXE_eots")).with_file_name("gimbal_plant");
    let plant = Command::new(plant_exe)
        .args([
            "--ros-args",
            "-p",
            "base_at_rest:=true",
            "-p",
            "duration_s:=120",
        ])
        .arg("-p")
        .arg(format!("config_file:={}", truth_path.display()))
        .env("ROS_DOMAIN_ID", domain)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let _plant = KillOnDrop(plant);
    let out = dir.join("identified.yaml");
    let started = std::time::Instant::now();
    let live = common::json_env(
        &[
            "identify".as_ref(),
            "--live".as_ref(),
            "--axis".as_ref(),
            "tilt".as_ref(),
            // A tilt axis of ±40° travel: slower holds keep within it.
            "--max-angle-rad".as_ref(),
            "0.7".as_ref(),
            "--hold-max-rate-rad-s".as_ref(),
            "1.5".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
            "--json".as_ref(),
        ],
        &[("ROS_DOMAIN_ID", domain)],
    );
    let fastest_hold = live["axes"]["tilt"]["fit"]["holds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h["target_rad_s"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert_eq!(fastest_hold, 1.5, "the plan reached the node");
    let took = started.elapsed();
    let experiment_s = live["axes"]["tilt"]["fit"]["durations_s"]["total_s"]
        .as_f64()
        .unwrap();
    // The wall clock, not lockstep: the command takes at least the experiment's length.
    assert!(
        took >= Duration::from_secs_f64(experiment_s),
        "{took:?} for {experiment_s} s of experiment"
    );
    assert!(live["axes"].get("pan").is_none(), "{live}");
    let identified = GimbalConfig::from_yaml(&std::fs::read_to_string(&out).unwrap()).unwrap();
    check_identified(&[GimbalAxis::Tilt], &identified, &truth, &live);
    // Pan was not identified: it keeps the nominal (paper) values.
    let paper = GimbalConfig::from_yaml(
        &std::fs::read_to_string(workspace_root().join("launch_configs/paper.yaml")).unwrap(),
    )
    .unwrap();
    assert_eq!(
        identified.axis(GimbalAxis::Pan).plant,
        paper.axis(GimbalAxis::Pan).plant
    );
    assert!(
        identified.description.contains("the plant on the topics"),
        "{}",
        identified.description
    );
    // The experiment ends with zero torque, in the bag as on the topic.
    let samples = eots_io::read_topic::<eots_msgs::eots_msgs::IdentificationSample>(
        Path::new(live["bag"].as_str().unwrap()),
        "identification/samples",
        eots_msgs::eots_msgs::IdentificationSample::TYPE_NAME,
    )
    .unwrap();
    assert!(samples.len() > 20_000, "{} samples", samples.len());
    assert_eq!(samples.last().unwrap().1.torque_nm, 0.0);
}

/// A child process killed when dropped: a failing test leaves no plant running.
struct KillOnDrop(std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn live_identification_that_aborts_fails_in_one_line() {
    if !eots_testkit::dds_allowed("live_identification_that_aborts_fails_in_one_line") {
        return;
    }
    let dir = scratch_dir("identify_live_abort");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let truth_path = dir.join("slick.yaml");
    // A light payload on slick bearings: sines sized for the paper gimbal drive it past 3 rad/s.
    write_hidden(
        &truth_path,
        [(0.15, 0.05, 0.05, 0.05), (1.0, 1.0, 1.0, 1.0)],
    );
    let out = dir.join("identified.yaml");
    let r = common::eots_env(
        &[
            "identify".as_ref(),
            "--live".as_ref(),
            "--config".as_ref(),
            truth_path.as_os_str(),
            "--axis".as_ref(),
            "pan".as_ref(),
            "--max-rate-rad-s".as_ref(),
            "3".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        &[("ROS_DOMAIN_ID", "72")],
    );
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("aborted") && stderr.contains("rate"),
        "{stderr}"
    );
    assert!(!out.exists(), "no config from an aborted experiment");
    // The experiment up to the abort is in the bag, and its last command is zero torque.
    let bag = dir.join("identified_experiment");
    let samples = eots_io::read_topic::<eots_msgs::eots_msgs::IdentificationSample>(
        &bag,
        "identification/samples",
        eots_msgs::eots_msgs::IdentificationSample::TYPE_NAME,
    )
    .unwrap();
    assert!(samples.len() > 1000, "{} samples", samples.len());
    assert_eq!(samples.last().unwrap().1.torque_nm, 0.0);
}

/// Issue 13, item 4, the path a user walks with new hardware: an unknown plant → `identify
/// --live` → `tune --robust` on the identified config → a lockstep run over DDS on the *true*
/// plant with the robust gains. The identified values are the true ones within the issue's
/// bounds, and the bag alone fits to the same values. The LOS jitter on the true plant is within
/// 10 % of what `tune --robust` predicted for its nominal (identified) plant, and the margins
/// hold there.
#[test]
fn unknown_plant_to_verified_robust_gains() {
    if !eots_testkit::dds_allowed("unknown_plant_to_verified_robust_gains") {
        return;
    }
    let dir = scratch_dir("identify_tune_verify");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let truth_path = dir.join("unknown_gimbal.yaml");
    let mut truth = write_hidden(&truth_path, [(1.3, 1.2, 0.6, 1.5), (0.8, 0.9, 0.7, 1.4)]);
    let identified = dir.join("identified.yaml");
    let env = [("ROS_DOMAIN_ID", "73")];
    let live = common::json_env(
        &[
            "identify".as_ref(),
            "--live".as_ref(),
            "--config".as_ref(),
            truth_path.as_os_str(),
            "--out".as_ref(),
            identified.as_os_str(),
            "--json".as_ref(),
        ],
        &env,
    );
    let identified_cfg =
        GimbalConfig::from_yaml(&std::fs::read_to_string(&identified).unwrap()).unwrap();
    check_identified(&GimbalAxis::ALL, &identified_cfg, &truth, &live);
    // The bag alone gives the same fit, bit for bit.
    let bag = live["bag"].as_str().unwrap();
    let offline = common::json_env(&["identify", bag, "--json"], &env);
    assert_eq!(offline["axes"], live["axes"]);
    let robust_path = dir.join("robust.yaml");
    let robust = common::json(&[
        "tune".as_ref(),
        "--robust".as_ref(),
        "--config".as_ref(),
        identified.as_os_str(),
        // 10 s per candidate (the default is 20): the check below runs the true plant as long;
        // at most 120 candidates per axis (the default is 300: the pan search with the pointing
        // loop uses them all), as this test runs in the serial group.
        "--evaluation-s".as_ref(),
        "10".as_ref(),
        "--max-evaluations".as_ref(),
        "120".as_ref(),
        "--out".as_ref(),
        robust_path.as_os_str(),
        "--json".as_ref(),
    ]);
    let gains = GimbalConfig::from_yaml(&std::fs::read_to_string(&robust_path).unwrap()).unwrap();
    // The true plant with the robust gains, run as long as tune scored each candidate.
    for axis in GimbalAxis::ALL {
        truth.axis_mut(axis).controller = gains.axis(axis).controller;
    }
    let evaluation_s = robust["limits"]["evaluation_s"].as_f64().unwrap();
    let duration_s = evaluation_s + truth.simulation.settle_s;
    truth.simulation.duration_s = duration_s;
    std::fs::write(dir.join("verify.yaml"), truth.to_yaml()).unwrap();
    let launch = dir.join("verify_launch.yaml");
    std::fs::write(
        &launch,
        "format: eots-launch/1\ndescription: the true plant with the robust gains\n\
         gimbal_config: verify.yaml\ntime: lockstep\nduration_s: 25.0\n\
         discovery_range: localhost\nnodes:\n  - executable: los_analyzer\n    restart: never\n\
         \x20 - executable: stabilization_controller\n    restart: never\n\
         \x20 - executable: gimbal_plant\n    restart: never\n\
         \x20 - executable: disturbance_source\n    restart: never\n    parameters:\n      mode: synth\n",
    )
    .unwrap();
    let run = common::json_env(
        &[
            "launch".as_ref(),
            launch.as_os_str(),
            "--duration".as_ref(),
            format!("{duration_s}").as_ref(),
            "--out-dir".as_ref(),
            dir.join("runs").as_os_str(),
            "--no-record".as_ref(),
            "--json".as_ref(),
        ],
        &env,
    );
    assert_eq!(run["outcome"], "completed", "{run}");
    for axis in GimbalAxis::ALL {
        let a = axis.name();
        let measured = run["summary"]["axes"][a]["los_rms_urad"].as_f64().unwrap();
        let predicted = robust["nominal"][a]["los_rms_urad"].as_f64().unwrap();
        let m = truth.loop_model(axis).margins(&truth.axis(axis).controller);
        println!(
            "{a}: lockstep on the true plant {measured:.2} µrad, tune --robust predicted {predicted:.2} µrad ({:+.1} %); true-plant margins {:.2} dB / {:.1}°",
            100.0 * (measured / predicted - 1.0),
            m.gain_margin_db,
            m.phase_margin_deg
        );
        assert!(
            (measured / predicted - 1.0).abs() < 0.10,
            "{a}: {measured} µrad on the true plant, {predicted} predicted"
        );
        assert!(
            m.gain_margin_db >= 6.0 && m.phase_margin_deg >= 40.0,
            "{a}: {m:?}"
        );
    }
}
