//! The loop nodes run the per-axis rate loops: a gimbal config with the 3-D `kinematics`, a
//! `pointing_loop` or `remedies` is refused in one line before any DDS is opened (`eots
//! simulate` runs them), rather than run as something it does not say.

use std::process::Command;

use eots_testkit::workspace_root;

#[test]
fn the_loop_nodes_refuse_what_they_do_not_run_in_one_line() {
    let root = workspace_root();
    let pointed = root.join("launch_configs/paper_pointed.yaml");
    // The paper config (its profile path made absolute for the copies) with a pointing loop,
    // and with friction compensation on the tilt axis (the file's last section).
    let dir = eots_testkit::scratch_dir("per_axis_only");
    let paper = eots_testkit::paper_config_text();
    let held = dir.join("paper_held.yaml");
    std::fs::write(
        &held,
        paper.replace(
            "pan:\n  base_axis: yaw",
            "pointing_loop:\n  bandwidth_hz: 5.0\n  ins:\n    rate_hz: 200.0\n    \
             attitude_noise_rad: 0.0\n    drift_rad_s: 0.0\npan:\n  base_axis: yaw",
        ),
    )
    .unwrap();
    let compensated = dir.join("paper_compensated.yaml");
    std::fs::write(
        &compensated,
        format!(
            "{}\n  remedies:\n    friction_compensation:\n      coulomb_nm: 0.001\n      \
             viscous_nm_s_per_rad: 0.0017\n      smoothing_rad_s: 0.002\n      \
             encoder_resolution_rad: 0.0\n",
            paper.trim_end()
        ),
    )
    .unwrap();
    let cases = [
        (&pointed, "kinematics"),
        (&held, "pointing_loop"),
        (&compensated, "remedies"),
    ];
    for (cfg, what) in cases {
        for exe in [
            env!("CARGO_BIN_EXE_gimbal_plant"),
            env!("CARGO_BIN_EXE_stabilization_controller"),
        ] {
            let out = Command::new(exe)
                .args(["--ros-args", "-p"])
                .arg(format!("config_file:={}", cfg.display()))
                // A domain nobody uses: were the check ever moved after the start, the node would
                // find no peer here.
                .env("ROS_DOMAIN_ID", "98")
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{exe}: {stderr}");
            assert_eq!(stderr.lines().count(), 1, "{exe}: {stderr}");
            assert!(
                stderr.contains(what) && stderr.contains("eots simulate"),
                "{exe}: {stderr}"
            );
        }
    }
}
