//! `eots bode` and `eots simulate` on the paper configuration (paper §2.3-2.4).

use crate::common;

use common::{assert_refused, json};
use eots_testkit::{scratch_dir, workspace_root};

#[test]
fn bode_reports_table3_orders_types_and_margins() {
    let out = json(&["bode", "--json"]);
    let expected = [
        ("p", 0, 2, 1),
        ("pi", 0, 2, 2),
        ("pi_lpf", 1, 3, 3),
        ("pi_lead", 1, 3, 2),
        ("pi_lpf_lead", 2, 4, 3),
    ];
    for axis in ["pan", "tilt"] {
        for (key, n, d, ty) in expected {
            let c = &out["axes"][axis]["controllers"][key];
            assert_eq!(c["num"].as_array().unwrap().len() - 1, n, "{axis} {key}");
            assert_eq!(c["den"].as_array().unwrap().len() - 1, d, "{axis} {key}");
            assert_eq!(c["type"], ty, "{axis} {key}");
            assert!(c["crossover_hz"].as_f64().unwrap() > 1.0);
        }
        let chosen = &out["axes"][axis]["controllers"]["pi_lpf_lead"];
        // The path that acts in flight: θ/ω_base = c · θ/T_d (same denominator).
        let base = &chosen["base_rate_to_los"];
        assert_eq!(base["den"], chosen["den"]);
        let (n0, b0) = (
            chosen["num"][0].as_f64().unwrap(),
            base["num"][0].as_f64().unwrap(),
        );
        assert!(
            (b0 / n0 - 0.0017).abs() < 1e-12,
            "viscous coefficient of Table 4"
        );
        assert!(chosen["gain_margin_db"].as_f64().unwrap() >= 6.0, "{axis}");
        assert!(
            chosen["phase_margin_deg"].as_f64().unwrap() >= 40.0,
            "{axis}"
        );
    }
    let only = json(&["bode", "--axis", "tilt", "--json"]);
    assert!(only["axes"]["pan"].is_null() && only["axes"]["tilt"].is_object());
}

#[test]
fn paper_config_meets_table5_with_margins_and_torque_limit() {
    let out = json(&["simulate", "--json"]);
    assert_eq!(out["controller"], "pi_lpf_lead");
    let config =
        std::fs::read_to_string(workspace_root().join("launch_configs/paper.yaml")).unwrap();
    let cfg = eots_core::gimbal_config::GimbalConfig::from_yaml(&config).unwrap();
    for (axis, table5_urad, table2_rms) in [("pan", 46.0, 0.0559), ("tilt", 107.0, 0.126)] {
        let a = &out["axes"][axis];
        let los = a["los_rms_urad"].as_f64().unwrap();
        assert!(los <= table5_urad, "{axis}: {los} µrad");
        assert!(a["gain_margin_db"].as_f64().unwrap() >= 6.0);
        assert!(a["phase_margin_deg"].as_f64().unwrap() >= 40.0);
        let limit = match axis {
            "pan" => cfg.pan.actuator.torque_limit_nm,
            _ => cfg.tilt.actuator.torque_limit_nm,
        };
        assert!(a["torque_peak_nm"].as_f64().unwrap() < limit);
        let d = a["disturbance_rms_rad_s"].as_f64().unwrap();
        assert!(
            (d / table2_rms - 1.0).abs() < 0.02,
            "{axis}: disturbance {d}"
        );
    }
}

#[test]
fn the_shapes_rank_as_the_paper_finds() {
    let los = |c: &str| {
        let out = json(&[
            "simulate",
            "--controller",
            c,
            "--no-pointing-loop",
            "--duration",
            "20",
            "--json",
        ]);
        out["axes"]["tilt"]["los_rms_urad"].as_f64().unwrap()
    };
    let (p, pi_lpf_lead) = (los("p"), los("pi_lpf_lead"));
    // The rate loops alone, as the paper: type 1 (P) lets the LOS wander (several times the jitter, even above 1 Hz); the selected
    // PI(LPF) LEAD holds it best.
    assert!(p > 5.0 * pi_lpf_lead, "{p} vs {pi_lpf_lead}");
    for c in ["pi", "pi_lpf", "pi_lead"] {
        assert!(los(c) > pi_lpf_lead, "{c}");
    }
}

#[test]
fn simulation_is_bit_reproducible_and_seeded() {
    let dir = scratch_dir("simulate_seed");
    let run = |seed: &str, name: &str| {
        let p = dir.join(name);
        json(&[
            "simulate".as_ref(),
            "--duration".as_ref(),
            "7".as_ref(),
            "--seed".as_ref(),
            seed.as_ref(),
            "--out".as_ref(),
            p.as_os_str(),
            "--json".as_ref(),
        ]);
        std::fs::read(p).unwrap()
    };
    assert_eq!(run("4", "a.csv"), run("4", "b.csv"));
    assert_ne!(run("4", "a.csv"), run("5", "c.csv"));
    // The MCAP holds the same run on the node suite's topics, and is just as reproducible.
    assert_eq!(run("4", "a.mcap"), run("4", "b.mcap"));
    let info = json(&[
        "info".as_ref(),
        dir.join("a.mcap").as_os_str(),
        "--json".as_ref(),
    ]);
    let topics: Vec<(String, String, u64)> = info["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            (
                t["name"].as_str().unwrap().to_string(),
                t["type_name"].as_str().unwrap().to_string(),
                t["message_count"].as_u64().unwrap(),
            )
        })
        .collect();
    let expect = |name: &str, ty: &str| (name.to_string(), ty.to_string(), 7000);
    assert_eq!(
        topics,
        [
            expect("/gimbal/effort_command", "std_msgs/msg/Float64MultiArray"),
            expect("/gimbal/gyro", "sensor_msgs/msg/Imu"),
            expect("/gimbal/joint_states", "sensor_msgs/msg/JointState"),
            expect("/gimbal/los_error", "eots_msgs/msg/LosError"),
        ]
    );
}

#[test]
fn bad_configs_are_refused_naming_the_field() {
    let dir = scratch_dir("bad_config");
    let good = std::fs::read_to_string(workspace_root().join("launch_configs/paper.yaml")).unwrap();
    let cases = [
        (
            "inertia.yaml",
            good.replacen("inertia_kg_m2: 0.001670", "inertia_kg_m2: -1.0", 1),
            "pan.plant.inertia_kg_m2",
        ),
        (
            "rates.yaml",
            good.replace("plant_rate_hz: 10000.0", "plant_rate_hz: 2500.0"),
            "plant_rate_hz",
        ),
        (
            "lead.yaml",
            good.replacen("lead_pole_hz: 60.0", "lead_pole_hz: 10.0", 1),
            "pan.controller.lead_pole_hz",
        ),
        (
            "shape.yaml",
            good.replacen("shape: pi_lpf_lead", "shape: pid", 1),
            "pid",
        ),
        (
            "unknown.yaml",
            good.replace("loop_rate_hz: 1000.0", "loop_rate_hz: 1000.0\nloop_hz: 5"),
            "loop_hz",
        ),
        (
            "friction.yaml",
            good.replacen("coulomb_nm: 0.00144", "coulomb_nm: 0.01", 1),
            "pan.plant.friction.coulomb_nm",
        ),
        (
            "zenith.yaml",
            good.replace(
                "pan:\n  base_axis: yaw",
                "kinematics:\n  pan_rad: 0.0\n  tilt_rad: 1.5\npan:\n  base_axis: yaw",
            ),
            "kinematics.tilt_rad",
        ),
        (
            "outer.yaml",
            good.replace("bandwidth_hz: 5.0", "bandwidth_hz: 50.0"),
            "pointing_loop.bandwidth_hz",
        ),
        (
            "geometry.yaml",
            good.replace(
                "pan:\n  base_axis: yaw",
                "kinematics:\n  pan_rad: 0.0\n  tilt_rad: 0.0\npan:\n  base_axis: roll",
            ),
            "pan.base_axis",
        ),
        (
            "observer.yaml",
            good.replace(
                "tilt:\n  base_axis: pitch",
                "  remedies:\n    disturbance_observer:\n      inertia_kg_m2: 0.0017\n      \
                 viscous_nm_s_per_rad: 0.0017\n      q_hz: 600.0\n      delay_samples: 1\n\
                 tilt:\n  base_axis: pitch",
            ),
            "pan.remedies.disturbance_observer.q_hz",
        ),
    ];
    for (file, text, needle) in cases {
        let p = dir.join(file);
        std::fs::write(&p, text).unwrap();
        let args = [
            "simulate".to_string(),
            "--config".into(),
            p.display().to_string(),
        ];
        assert_refused(&args, &[file, needle]);
    }
    // The shipped config next to its profile loads from its folder.
    let shipped = workspace_root().join("launch_configs/paper.yaml");
    let out = json(&[
        "simulate".as_ref(),
        "--config".as_ref(),
        shipped.as_os_str(),
        "--duration".as_ref(),
        "6".as_ref(),
        "--json".as_ref(),
    ]);
    assert!(out["axes"]["pan"]["los_rms_urad"].as_f64().unwrap() > 0.0);
    assert_refused(&["simulate", "--controller", "pid"], &["pid"]);
    assert_refused(&["simulate", "--duration", "2"], &["settle_s"]);
    assert_refused(&["simulate", "--out", "run.wav"], &["run.wav"]);
}

#[test]
fn identify_round_trip_through_the_experiment_file() {
    let dir = scratch_dir("identify");
    for axis in ["pan", "tilt"] {
        let exp = dir.join(format!("{axis}.csv"));
        let truth = json(&[
            "identify".as_ref(),
            "--generate".as_ref(),
            exp.as_os_str(),
            "--axis".as_ref(),
            axis.as_ref(),
            "--json".as_ref(),
        ]);
        let id = json(&["identify".as_ref(), exp.as_os_str(), "--json".as_ref()]);
        for key in [
            "inertia_kg_m2",
            "static_friction_nm",
            "viscous_nm_s_per_rad",
        ] {
            let (got, want) = (
                id[key].as_f64().unwrap(),
                truth["true"][key].as_f64().unwrap(),
            );
            assert!(
                (got / want - 1.0).abs() < 0.05,
                "{axis} {key}: {got} vs {want}"
            );
        }
    }
    let bad = dir.join("bad.csv");
    std::fs::write(
        &bad,
        "# torque_constant_nm_per_a: 0.1\nrecord,test,t_s,current_a,rate_rad_s\n0,sine,0,1,x\n",
    )
    .unwrap();
    assert_refused(
        &["identify".to_string(), bad.display().to_string()],
        &["bad.csv", "line 3", "rate_rad_s"],
    );
    let no_kt = dir.join("nokt.csv");
    std::fs::write(
        &no_kt,
        "record,test,t_s,current_a,rate_rad_s\n0,sine,0,1,0\n",
    )
    .unwrap();
    assert_refused(
        &["identify".to_string(), no_kt.display().to_string()],
        &["nokt.csv", "torque_constant"],
    );
}

#[test]
fn tune_keeps_the_limits_and_does_not_make_things_worse() {
    let dir = scratch_dir("tune");
    let out = dir.join("tuned.yaml");
    let r = json(&[
        "tune".as_ref(),
        "--evaluation-s".as_ref(),
        "5".as_ref(),
        "--max-evaluations".as_ref(),
        "40".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--json".as_ref(),
    ]);
    for axis in ["pan", "tilt"] {
        let (b, a) = (&r["axes"][axis]["before"], &r["axes"][axis]["after"]);
        assert!(a["margins"]["gain_margin_db"].as_f64().unwrap() >= 6.0);
        assert!(a["margins"]["phase_margin_deg"].as_f64().unwrap() >= 40.0);
        assert!(a["torque_peak_nm"].as_f64().unwrap() < 0.5);
        // Not worse than where it started, on the full run (the search scores 5 s runs), and
        // the search did search.
        let (before_urad, after_urad) = (
            b["los_rms_urad"].as_f64().unwrap(),
            a["los_rms_urad"].as_f64().unwrap(),
        );
        assert!(
            after_urad <= before_urad,
            "{axis}: tuned {after_urad} µrad, untuned {before_urad} µrad"
        );
        assert!(r["axes"][axis]["simulated"].as_u64().unwrap() > 1, "{r}");
    }
    // The written config is valid and simulates.
    let tuned =
        eots_core::gimbal_config::GimbalConfig::from_yaml(&std::fs::read_to_string(&out).unwrap())
            .unwrap();
    assert_eq!(
        tuned.pan.controller.shape,
        eots_core::controller::ControllerShape::PiLpfLead
    );
}

/// `tune --robust` (issue 13): the paper gains do not hold the margins on the set (an extra
/// sample of delay takes their gain margin under 2 dB), the robust gains hold GM ≥ 6 dB and
/// PM ≥ 40° on every variant, and the JSON names the worst variant.
#[test]
fn robust_tuning_holds_the_margins_on_every_variant() {
    let dir = scratch_dir("tune_robust");
    let out = dir.join("robust.yaml");
    fn args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
        let mut a = vec![
            "tune",
            "--robust",
            "--variants",
            "12",
            "--seed",
            "3",
            "--evaluation-s",
            "3",
            "--json",
        ];
        a.extend_from_slice(extra);
        a
    }
    let before = json(&args(&["--evaluate"]));
    let out_s = out.display().to_string();
    let after = json(&args(&["--max-evaluations", "40", "--out", &out_s]));
    assert_eq!(after["variants"].as_array().unwrap().len(), 12);
    for axis in ["pan", "tilt"] {
        let b = &before["worst_case"][axis];
        assert_eq!(
            b["margins_held"], false,
            "{axis}: the paper gains hold on every variant? {b}"
        );
        let w = &after["worst_case"][axis];
        assert_eq!(w["margins_held"], true, "{axis}: {w}");
        assert!(w["gain_margin_db"].as_f64().unwrap() >= 6.0, "{w}");
        assert!(w["phase_margin_deg"].as_f64().unwrap() >= 40.0, "{w}");
        let v = w["variant"].as_u64().unwrap() as usize;
        assert!(v < 12, "{w}");
        assert!(
            w["los_rms_urad"].as_f64().unwrap()
                >= after["nominal"][axis]["los_rms_urad"].as_f64().unwrap(),
            "the worst case is no better than the nominal: {after}"
        );
        assert_eq!(after["gains"][axis]["shape"], "pi_lpf_lead");
    }
    // The written config carries the robust gains.
    let tuned =
        eots_core::gimbal_config::GimbalConfig::from_yaml(&std::fs::read_to_string(&out).unwrap())
            .unwrap();
    assert_eq!(
        tuned.tilt.controller.kp_nm_s_per_rad,
        after["gains"]["tilt"]["kp_nm_s_per_rad"].as_f64().unwrap()
    );
    // Same seed, same set and gains; bad arguments are one-line errors.
    assert_eq!(json(&args(&["--evaluate"]))["variants"], before["variants"]);
    let r = common::eots(&["tune", "--robust", "--percentile", "120"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--percentile"));
}

#[test]
fn a_real_flight_log_drives_the_gimbal() {
    let Some(csv) = eots_testkit::shared_file("simulate_flight_log", "euroc-v1-01-easy/imu0.csv")
    else {
        return;
    };
    let out = json(&[
        "simulate".as_ref(),
        "--log".as_ref(),
        csv.as_os_str(),
        "--from".as_ref(),
        "5".as_ref(),
        "--to".as_ref(),
        "140".as_ref(),
        "--json".as_ref(),
    ]);
    // The run is as long as the window (less one sample); pan takes yaw, tilt takes pitch.
    assert!((out["duration_s"].as_f64().unwrap() - 135.0).abs() < 0.01);
    assert!(out["disturbance"].as_str().unwrap().contains("imu0.csv"));
    for (axis, body_rms) in [("pan", 0.174), ("tilt", 0.119)] {
        let a = &out["axes"][axis];
        let d = a["disturbance_rms_rad_s"].as_f64().unwrap();
        assert!((d / body_rms - 1.0).abs() < 0.05, "{axis}: {d}");
        let los = a["los_rms_urad"].as_f64().unwrap();
        assert!(los > 1.0 && los < 1000.0, "{axis}: {los}");
    }
    assert_refused(
        &[
            "simulate".to_string(),
            "--log".into(),
            csv.display().to_string(),
            "--from".into(),
            "140".into(),
            "--to".into(),
            "144".into(),
        ],
        &["imu0.csv", "settle_s"],
    );
}

fn path(p: &std::path::Path) -> String {
    p.display().to_string()
}

/// `kinematics` in the config: both axes in 3-D on the drone's roll, pitch and yaw. Pointed 45°
/// aside and 30° down, the roll swings the LOS sideways: the pan jitter and torque grow several
/// times over the per-axis model's, the tilt's stays near it; at zero angles without roll the
/// 3-D run is the per-axis one (core's gimbal_sim tests).
#[test]
fn a_gimbal_pointed_aside_and_down_feels_the_roll() {
    let root = workspace_root();
    let flat = json(&[
        "simulate",
        "--config",
        &path(&root.join("launch_configs/paper.yaml")),
        "--json",
    ]);
    let pointed = json(&[
        "simulate",
        "--config",
        &path(&root.join("launch_configs/paper_pointed.yaml")),
        "--json",
    ]);
    assert_eq!(flat["kinematics"], serde_json::Value::Null);
    assert_eq!(pointed["kinematics"]["model"], "3d");
    assert_eq!(pointed["kinematics"]["tilt_rad"], 30f64.to_radians());
    let get = |v: &serde_json::Value, a: &str, k: &str| v["axes"][a][k].as_f64().unwrap();
    for k in ["los_rms_urad", "torque_rms_nm"] {
        println!(
            "{k}: pan {:.4} → {:.4}, tilt {:.4} → {:.4}",
            get(&flat, "pan", k),
            get(&pointed, "pan", k),
            get(&flat, "tilt", k),
            get(&pointed, "tilt", k)
        );
    }
    assert!(get(&pointed, "pan", "los_rms_urad") > 2.0 * get(&flat, "pan", "los_rms_urad"));
    assert!(get(&pointed, "pan", "torque_rms_nm") > 5.0 * get(&flat, "pan", "torque_rms_nm"));
    let tilt = get(&pointed, "tilt", "los_rms_urad") / get(&flat, "tilt", "los_rms_urad");
    assert!((0.8..1.25).contains(&tilt), "tilt ratio {tilt}");
    // The tilt bearing now feels cos 45° pitch − sin 45° roll: another disturbance RMS.
    assert_ne!(
        get(&pointed, "tilt", "disturbance_rms_rad_s"),
        get(&flat, "tilt", "disturbance_rms_rad_s")
    );

    // A recording of the run shows the encoders: the joints about 45° and 30°, turning against
    // the drone's attitude (tens of mrad).
    let dir = scratch_dir("launch_pointed");
    let bag = dir.join("pointed.mcap");
    json(&[
        "simulate",
        "--config",
        &path(&root.join("launch_configs/paper_pointed.yaml")),
        "--duration",
        "10",
        "--out",
        &path(&bag),
        "--json",
    ]);
    let joints = eots_io::read_topic::<eots_msgs::sensor_msgs::JointState>(
        &bag,
        "/gimbal/joint_states",
        eots_msgs::sensor_msgs::JointState::TYPE_NAME,
    )
    .unwrap();
    assert!(joints.len() > 9000, "{} joint states", joints.len());
    for (i, at) in [std::f64::consts::FRAC_PI_4, 30f64.to_radians()]
        .into_iter()
        .enumerate()
    {
        let p: Vec<f64> = joints.iter().map(|(_, j)| j.position[i]).collect();
        let mean = p.iter().sum::<f64>() / p.len() as f64;
        let worst = p.iter().map(|x| (x - at).abs()).fold(0.0, f64::max);
        println!("joint {i}: mean {mean:.4} rad (pointed at {at:.4}), at most {worst:.4} away");
        assert!(
            (mean - at).abs() < 0.05 && worst < 0.15,
            "joint {i}: {mean}, {worst}"
        );
    }
}

/// A `pointing_loop` section closes an angle loop around the rate loops (encoders on the INS):
/// `simulate --json` says so, its `los_rms_urad` is then the whole pointing error (no
/// high-pass), with `los_jitter_urad` and `los_drift_urad` beside it, and the gyro's wander the
/// rate loop alone shows is gone.
#[test]
fn the_pointing_loop_reports_the_whole_pointing_error() {
    // paper.yaml ships with the loop on (5 Hz, INS noise 20 µrad); `--no-pointing-loop` runs
    // the rate loops alone.
    let free = json(&["simulate", "--no-pointing-loop", "--json"]);
    let held = json(&["simulate", "--json"]);
    assert_eq!(free["pointing_loop"], false);
    assert_eq!(held["pointing_loop"], true);
    assert_eq!(held["remedies"], serde_json::json!([]));
    for a in ["pan", "tilt"] {
        let f = &free["axes"][a];
        let h = &held["axes"][a];
        let g = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
        println!(
            "{a}: rate loops alone: jitter {:.1}, wideband {:.1} µrad; pointing loop: whole {:.1} (jitter {:.1}, drift {:.1}) µrad",
            g(f, "los_rms_urad"),
            g(f, "los_rms_wideband_urad"),
            g(h, "los_rms_urad"),
            g(h, "los_jitter_urad"),
            g(h, "los_drift_urad")
        );
        // Without the angle loop los_rms_urad is the jitter; with it, the whole error.
        assert_eq!(g(f, "los_rms_urad"), g(f, "los_jitter_urad"));
        let split = g(h, "los_jitter_urad").hypot(g(h, "los_drift_urad"));
        assert!((split / g(h, "los_rms_urad") - 1.0).abs() < 0.1, "{h}");
        assert!(
            g(h, "los_rms_urad") < 0.3 * g(f, "los_rms_wideband_urad"),
            "{h}"
        );
    }
    // The paper's Table 5 bounds the whole error (no high-pass) of the shipped config.
    let table5 = [("pan", 46.0), ("tilt", 107.0)];
    for (a, bound) in table5 {
        let whole = held["axes"][a]["los_rms_urad"].as_f64().unwrap();
        assert!(whole <= bound, "{a}: {whole} µrad whole, Table 5 {bound}");
    }
}

/// Friction compensation (`<axis>.remedies.friction_compensation`) on the tilt axis only:
/// `simulate --json` lists it at the top and on that axis, and with the model 30 % under the
/// true friction it still lowers the tilt jitter the paper gimbal's Coulomb friction causes.
#[test]
fn friction_compensation_is_reported_and_lowers_the_jitter() {
    let root = workspace_root();
    let paper = root.join("launch_configs/paper.yaml");
    let text = eots_testkit::paper_config_text();
    let cfg = scratch_dir("friction_compensation_cli").join("paper_fc.yaml");
    std::fs::write(
        &cfg,
        format!(
            "{}\n  remedies:\n    friction_compensation:\n      coulomb_nm: 0.001\n      \
             viscous_nm_s_per_rad: 0.0012\n      smoothing_rad_s: 0.002\n      \
             encoder_resolution_rad: 6.0e-6\n",
            text.trim_end()
        ),
    )
    .unwrap();
    let free = json(&["simulate", "--config", &path(&paper), "--json"]);
    let fc = json(&["simulate", "--config", &path(&cfg), "--json"]);
    assert_eq!(free["remedies"], serde_json::json!([]));
    assert_eq!(fc["remedies"], serde_json::json!(["friction_compensation"]));
    assert_eq!(
        fc["axes"]["tilt"]["remedies"],
        serde_json::json!(["friction_compensation"])
    );
    assert_eq!(fc["axes"]["pan"]["remedies"], serde_json::json!([]));
    assert_eq!(
        fc["axes"]["pan"]["los_rms_urad"],
        free["axes"]["pan"]["los_rms_urad"]
    );
    let tilt = |v: &serde_json::Value| v["axes"]["tilt"]["los_rms_urad"].as_f64().unwrap();
    println!("tilt jitter {:.2} → {:.2} µrad", tilt(&free), tilt(&fc));
    assert!(tilt(&fc) < 0.9 * tilt(&free));
}

/// Issue 14's target for the remedies, on the shipped `paper_remedies.yaml` (4 kHz loop, ×3
/// gains, friction feedforward): with an ideal gyro and the rate loops alone, the jitter above
/// 1 Hz is at most 4.2 µrad pan and 12 µrad tilt (half of the 1 kHz loop's 8.4 / 24.3) with
/// the friction model 30 % under and 30 % over the truth, and the margins hold (GM ≥ 6 dB,
/// PM ≥ 40°). docs/remedies.md has the 10-seed comparison.
#[test]
fn the_remedies_halve_the_friction_jitter_with_the_model_30_percent_off() {
    let dir = scratch_dir("remedies_target");
    let shipped = eots_testkit::config_text("paper_remedies.yaml");
    let ideal = shipped
        .replace(
            "noise_density_rad_s_sqrt_hz: 1.4e-4",
            "noise_density_rad_s_sqrt_hz: 0.0",
        )
        .replace("bandwidth_hz: 400.0", "bandwidth_hz: null");
    let model =
        "friction_compensation:\n      coulomb_nm: 0.00144\n      viscous_nm_s_per_rad: 0.0017\n";
    assert_eq!(
        ideal.matches(model).count(),
        2,
        "both axes' feedforward model"
    );
    for scale in [0.7, 1.3] {
        let path = dir.join(format!("model_{scale}.yaml"));
        std::fs::write(
            &path,
            ideal.replace(
                model,
                &format!(
                    "friction_compensation:\n      coulomb_nm: {}\n      viscous_nm_s_per_rad: {}\n",
                    scale * 0.00144,
                    scale * 0.0017
                ),
            ),
        )
        .unwrap();
        let r = json(&[
            "simulate",
            "--config",
            &path.display().to_string(),
            "--no-pointing-loop",
            "--duration",
            "30",
            "--json",
        ]);
        assert_eq!(r["remedies"], serde_json::json!(["friction_compensation"]));
        for (axis, bound) in [("pan", 4.2), ("tilt", 12.0)] {
            let a = &r["axes"][axis];
            let jitter = a["los_jitter_urad"].as_f64().unwrap();
            println!(
                "model x{scale}: {axis} {jitter:.2} µrad, GM {:.1} dB, PM {:.0}°",
                a["gain_margin_db"].as_f64().unwrap(),
                a["phase_margin_deg"].as_f64().unwrap()
            );
            assert!(jitter <= bound, "model x{scale}, {axis}: {jitter} µrad");
            assert!(a["gain_margin_db"].as_f64().unwrap() >= 6.0, "{a}");
            assert!(a["phase_margin_deg"].as_f64().unwrap() >= 40.0, "{a}");
        }
    }
}

/// `eots budget --json` keeps the contract, its bands add up to the figure, its total is
/// `simulate`'s figure, and it plots; a bad sweep is one line.
#[test]
fn the_budget_keeps_its_contract_and_names_the_dominant_source() {
    let dir = scratch_dir("budget");
    let png = dir.join("budget.png");
    let b = json(&[
        "budget",
        "--duration",
        "12",
        "--sweep-points",
        "3",
        "--sweep-span",
        "1.5",
        "--json",
        "--plot",
        png.to_str().unwrap(),
    ]);
    let sim = json(&["simulate", "--duration", "12", "--json"]);
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000, "a plot");
    assert_eq!(b["pointing_loop"], true);
    for a in ["pan", "tilt"] {
        let axis = &b["axes"][a];
        let total = axis["total_urad"].as_f64().unwrap();
        assert_eq!(
            total,
            sim["axes"][a]["los_rms_urad"].as_f64().unwrap(),
            "{a}"
        );
        let sources = axis["sources"].as_array().unwrap();
        let names: Vec<&str> = sources
            .iter()
            .map(|s| s["name"].as_str().unwrap())
            .collect();
        assert_eq!(
            names,
            [
                "gyro_noise",
                "viscous_coupling",
                "coulomb_friction",
                "ins_tracker_noise",
                "delay"
            ],
            "{a}"
        );
        let shares: f64 = sources.iter().map(|s| s["share"].as_f64().unwrap()).sum();
        assert!((shares - axis["closure"].as_f64().unwrap()).abs() < 1e-12);
        assert!((shares - 1.0).abs() <= 0.1, "{a}: {shares}");
        for s in sources {
            let urad = s["urad"].as_f64().unwrap();
            let share = s["share"].as_f64().unwrap();
            assert!(
                (urad * urad.abs() / (total * total) - share).abs() < 1e-9,
                "{s}"
            );
        }
        let bands = axis["bands"].as_array().unwrap();
        let sum2: f64 = bands
            .iter()
            .map(|x| x["urad"].as_f64().unwrap().powi(2))
            .sum();
        assert!((sum2.sqrt() / total - 1.0).abs() < 1e-9, "{a}");
        assert_eq!(bands[0]["low_hz"], 0.0);
        assert_eq!(bands.last().unwrap()["high_hz"], 500.0, "up to Nyquist");
        let dominant = axis["dominant_source"].as_str().unwrap();
        assert!(names.contains(&dominant));
        let band = axis["dominant_band"].as_array().unwrap();
        assert_eq!(band.len(), 2);
        let sweep = &axis["noise_limited_optimum"];
        assert_eq!(sweep["points"].as_array().unwrap().len(), 3, "{sweep}");
        assert!(sweep["optimum"]["crossover_hz"].as_f64().unwrap() > 0.0);
    }
    assert_refused(&["budget", "--sweep-span", "0.5"], &["--sweep-span"]);
}
