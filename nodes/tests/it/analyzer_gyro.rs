//! The analyzer on a real gimbal has no LOS truth: it integrates the payload gyro through a
//! high-pass. A gyro reporting a 5 Hz sine of rate must give the RMS of the matching angle.
//! Opens DDS: runs only inside tests/run's network namespace.

use crate::common;

use std::process::Command;
use std::time::Duration;

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;
use eots_nodes::contract::topics;

#[test]
fn gyro_mode_integrates_the_payload_rate_into_the_los_angle() {
    if !eots_testkit::dds_allowed("gyro_mode_integrates_the_payload_rate_into_the_los_angle") {
        return;
    }
    let mut node = common::test_node("fake_gimbal", "79");
    let dir = eots_testkit::scratch_dir("nodes_analyzer_gyro");
    let summary = dir.join("summary.json");
    let mut analyzer = Command::new(env!("CARGO_BIN_EXE_los_analyzer"))
        .args([
            "--ros-args",
            "-p",
            "source:=gyro",
            "-p",
            "duration_s:=4.0",
            "-p",
            "settle_s:=1.0",
            "-p",
            "jitter_highpass_hz:=1.0",
            "-p",
        ])
        .arg(format!("summary_path:={}", summary.display()))
        .spawn()
        .unwrap();
    let topic = common::topic(
        &node,
        &format!("/{}", topics::GYRO),
        "sensor_msgs",
        "Imu",
        &topics::loop_stream(false),
    );
    let gyro = node.create_publisher::<Imu>(&topic, None).unwrap();
    // Angle amplitudes 100 µrad (pan) and 40 µrad (tilt) at 5 Hz: rate = A·ω·cos(ωt).
    let (f, a_pan, a_tilt) = (5.0, 100e-6, 40e-6);
    let w = std::f64::consts::TAU * f;
    common::spin(&mut node); // the graph: who matched our publisher
    common::wait_for_subscriber(&node, &gyro, "the gyro");
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        let header = Header {
            stamp: Time::from_nanos(1_000_000_000 + k * 1_000_000).unwrap(),
            frame_id: "gimbal_payload".into(),
        };
        let c = (w * t).cos();
        gyro.publish(Imu::angular_rate_only(
            header,
            [0.0, a_tilt * w * c, a_pan * w * c],
        ))
        .unwrap();
        if k % 200 == 0 {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    let status = analyzer.wait().unwrap();
    assert!(status.success());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["source"], "gyro");
    for (axis, a) in [("pan", a_pan), ("tilt", a_tilt)] {
        let rms = s["axes"][axis]["los_rms_urad"].as_f64().unwrap();
        let expect = a / 2f64.sqrt() * 1e6;
        assert!(
            (rms - expect).abs() < 0.02 * expect,
            "{axis}: {rms} µrad, expected {expect}"
        );
    }
}
