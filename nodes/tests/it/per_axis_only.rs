//! The loop nodes run the per-axis model: a gimbal config with the 3-D `kinematics` section is
//! refused in one line before any DDS is opened (`eots simulate` runs it), rather than run as
//! something it does not say.

use std::process::Command;

use eots_testkit::workspace_root;

#[test]
fn the_loop_nodes_refuse_a_3d_config_in_one_line() {
    let cfg = workspace_root().join("launch_configs/paper_pointed.yaml");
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
            stderr.contains("kinematics") && stderr.contains("eots simulate"),
            "{exe}: {stderr}"
        );
    }
}
