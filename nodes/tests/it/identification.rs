//! Bench identification over DDS (issue 13): the `identifier` node against the lockstep
//! `gimbal_plant` on a bench (`base_at_rest`), the plant built from configs whose inertia and
//! friction the identifier does not know (it sizes its experiments from the paper config), gyro
//! noise on. Both axes of each must come out within 5 % (inertia), 10 % (breakaway, Coulomb,
//! gyro noise density) and 15 % (viscous), and the last command must be zero torque. Opens DDS:
//! runs only inside tests/run's network namespace.

use crate::common;

use std::process::Command;
use std::time::{Duration, Instant};

use eots_core::gimbal_config::{GimbalAxis, GimbalConfig};
use eots_core::tune::robust::PlantVariant;
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::contract::identification::IdentificationReport;
use eots_testkit::{scratch_dir, workspace_root};

/// The paper config with each axis' inertia and friction scaled: (J, F_s, F_c, c).
fn hidden_config(scale: [(f64, f64, f64, f64); 2], seed: u64) -> GimbalConfig {
    let text = std::fs::read_to_string(workspace_root().join("launch_configs/paper.yaml")).unwrap();
    let mut cfg = GimbalConfig::from_yaml(&text).unwrap();
    cfg.disturbance.profile = "embedded:paper".into();
    cfg.simulation.seed = seed;
    for (axis, (j, fs, fc, c)) in GimbalAxis::ALL.into_iter().zip(scale) {
        PlantVariant::mechanics(j, fs, fc, c).scale_plant(&mut cfg.axis_mut(axis).plant);
    }
    cfg.validate().unwrap();
    cfg
}

/// One hidden plant identified over DDS on `domain`: the report and what was seen on the effort
/// topic, checked; returns the lines to print.
fn identify_hidden_plant(
    n: usize,
    scale: [(f64, f64, f64, f64); 2],
    domain: &str,
    effort: ros2_client::Subscription<Float64MultiArray>,
) -> Vec<String> {
    let dir = scratch_dir("identification_over_dds");
    let truth = hidden_config(scale, 11 + n as u64);
    let cfg_path = dir.join(format!("hidden_{n}.yaml"));
    std::fs::write(&cfg_path, truth.to_yaml()).unwrap();
    let result = dir.join(format!("result_{n}.json"));
    let _ = std::fs::remove_file(&result);
    let plant = Command::new(env!("CARGO_BIN_EXE_gimbal_plant"))
        .args([
            "--ros-args",
            "-p",
            "lockstep:=true",
            "-p",
            "base_at_rest:=true",
        ])
        .args(["-p", "duration_s:=400", "-p", "use_sim_time:=true", "-p"])
        .arg(format!("config_file:={}", cfg_path.display()))
        .env("ROS_DOMAIN_ID", domain)
        .spawn()
        .unwrap();
    let plant = common::KillOnDrop(plant);
    let started = Instant::now();
    let mut identifier = Command::new(env!("CARGO_BIN_EXE_identifier"))
        .args(["--ros-args", "-p", "use_sim_time:=true", "-p"])
        .arg(format!("result_path:={}", result.display()))
        .env("ROS_DOMAIN_ID", domain)
        .spawn()
        .unwrap();
    // Every command as it goes out, and after the identifier ends until 1 s passes without
    // one: the last must be zero torque.
    let (mut last, mut count) = (None, 0usize);
    let take = |last: &mut Option<Vec<f64>>, count: &mut usize| {
        let mut got = false;
        while let Ok(Some((m, _))) = effort.take() {
            *count += 1;
            *last = Some(m.data);
            got = true;
        }
        got
    };
    let status = loop {
        take(&mut last, &mut count);
        if let Some(status) = identifier.try_wait().unwrap() {
            break status;
        }
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "case {n}: the identifier hangs"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    let wall_s = started.elapsed().as_secs_f64();
    let mut quiet_since = Instant::now();
    while quiet_since.elapsed() < Duration::from_secs(1)
        && started.elapsed().as_secs_f64() < wall_s + 30.0
    {
        if take(&mut last, &mut count) {
            quiet_since = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        status.success(),
        "case {n}: the identifier failed ({status})"
    );
    drop(plant);

    let report: IdentificationReport =
        serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    assert_eq!(report.aborted, None);
    let mut lines = Vec::new();
    for axis in GimbalAxis::ALL {
        let fit = &report.axes[axis.name()];
        let p = truth.axis(axis).plant;
        let err = |got: f64, want: f64| got / want - 1.0;
        let errors = [
            ("inertia", err(fit.inertia_kg_m2, p.inertia_kg_m2), 0.05),
            ("breakaway", err(fit.static_nm, p.friction.static_nm), 0.10),
            ("Coulomb", err(fit.coulomb_nm, p.friction.coulomb_nm), 0.10),
            (
                "viscous",
                err(fit.viscous_nm_s_per_rad, p.friction.viscous_nm_s_per_rad),
                0.15,
            ),
            (
                "gyro noise",
                err(
                    fit.gyro_noise_density_rad_s_sqrt_hz,
                    truth.axis(axis).gyro.noise_density_rad_s_sqrt_hz,
                ),
                0.10,
            ),
        ];
        lines.push(format!(
            "case {n} {}: {} ({:.1} s of experiment, {wall_s:.1} s wall for both axes)",
            axis.name(),
            errors
                .map(|(w, e, _)| format!("{w} {:+.2} %", 100.0 * e))
                .join(", "),
            fit.fit.durations_s.total_s
        ));
        for (what, e, bound) in errors {
            assert!(
                e.abs() < bound,
                "case {n} {}: {what} off by {:.1} %: {fit:#?}\ntruth {p:?}",
                axis.name(),
                100.0 * e
            );
        }
    }
    assert!(count > 40_000, "case {n}: {count} commands seen");
    assert_eq!(last, Some(vec![0.0, 0.0]), "case {n}: the last command");
    lines
}

#[test]
fn the_identifier_finds_hidden_plants_over_dds() {
    if !eots_testkit::dds_allowed("the_identifier_finds_hidden_plants_over_dds") {
        return;
    }
    let cases = [
        [(1.4, 1.3, 0.7, 1.6), (0.7, 0.8, 0.5, 2.5)],
        [(0.7, 0.8, 0.5, 2.5), (1.8, 1.6, 1.2, 0.8)],
        [(1.8, 1.6, 1.2, 0.8), (1.4, 1.3, 0.7, 1.6)],
    ];
    // The three plants at once, each on a domain of its own: a lockstep pair waits on DDS
    // round trips more than on the CPU, so three pairs share the 2 cores well. The test's
    // readers are made here, one after another (`test_node` sets ROS_DOMAIN_ID for the process).
    let runs: Vec<_> = cases
        .into_iter()
        .enumerate()
        .map(|(n, scale)| {
            let domain = (60 + n).to_string();
            let mut node = common::test_node("identification_check", &domain);
            let effort: ros2_client::Subscription<Float64MultiArray> = common::loop_reader(
                &mut node,
                "/gimbal/effort_command",
                "std_msgs",
                "Float64MultiArray",
            );
            common::spin(&mut node);
            std::thread::spawn(move || {
                let lines = identify_hidden_plant(n, scale, &domain, effort);
                drop(node);
                lines
            })
        })
        .collect();
    let mut failed = None;
    for run in runs {
        match run.join() {
            Ok(lines) => lines.iter().for_each(|l| println!("{l}")),
            Err(panic) => failed = failed.or(Some(panic)),
        }
    }
    if let Some(panic) = failed {
        std::panic::resume_unwind(panic);
    }
}

/// No plant on the topics: an error within `answer_timeout_s`, not a hang.
#[test]
fn the_identifier_without_a_plant_fails_within_its_timeout() {
    if !eots_testkit::dds_allowed("the_identifier_without_a_plant_fails_within_its_timeout") {
        return;
    }
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_identifier"))
        .args(["--ros-args", "-p", "answer_timeout_s:=1.0"])
        .env("ROS_DOMAIN_ID", "64")
        .output()
        .unwrap();
    let took = started.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("no gyro sample"), "{stderr}");
    assert!(took < Duration::from_secs(20), "took {took:?}");
}
