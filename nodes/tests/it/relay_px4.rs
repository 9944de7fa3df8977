//! The relay source takes PX4's `VehicleAngularVelocity` and `VehicleAttitude` (FRD body, NED
//! earth, best effort, as the uXRCE-DDS bridge publishes them) and republishes them as
//! `sensor_msgs/Imu` in REP 103's FLU body and ENU world. Opens DDS: runs only inside
//! tests/run's private network namespace.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common;

use eots_msgs::px4_msgs::{VehicleAngularVelocity, VehicleAttitude};
use eots_msgs::sensor_msgs::Imu;
use eots_nodes::contract::topics;

#[test]
fn px4_body_rates_are_relayed_as_flu_imu() {
    if !eots_testkit::dds_allowed("px4_body_rates_are_relayed_as_flu_imu") {
        return;
    }
    let domain = "77";
    let mut node = common::test_node("px4_sim", domain);
    let mut source = Command::new(env!("CARGO_BIN_EXE_disturbance_source"))
        .args(["--ros-args", "-p", "mode:=relay", "-p", "input_type:=px4"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let px4_topic = common::topic(
        &node,
        topics::PX4_ANGULAR_VELOCITY,
        "px4_msgs",
        "VehicleAngularVelocity",
        &topics::sensor_data(),
    );
    let publisher = node
        .create_publisher::<VehicleAngularVelocity>(&px4_topic, None)
        .unwrap();
    let attitude_topic = common::topic(
        &node,
        topics::PX4_ATTITUDE,
        "px4_msgs",
        "VehicleAttitude",
        &topics::sensor_data(),
    );
    let attitude = node
        .create_publisher::<VehicleAttitude>(&attitude_topic, None)
        .unwrap();
    // Level, the nose 30° east of north: FRD to NED is 30° about down.
    let (s, c) = (15f32.to_radians().sin(), 15f32.to_radians().cos());
    let subscription: ros2_client::Subscription<Imu> = common::loop_reader(
        &mut node,
        &format!("/{}", topics::BASE_IMU),
        "sensor_msgs",
        "Imu",
    );
    let started = Instant::now();
    let (mut got, mut rate_only) = (None, 0usize);
    let mut t = 0u64;
    while started.elapsed() < Duration::from_secs(20) && got.is_none() {
        t += 1;
        let _ = attitude.publish(VehicleAttitude {
            timestamp: t,
            timestamp_sample: t,
            q: [c, 0.0, 0.0, s],
            ..Default::default()
        });
        let _ = publisher.publish(VehicleAngularVelocity {
            timestamp: t,
            timestamp_sample: t,
            xyz: [0.1, 0.2, 0.3],
            xyz_derivative: [0.0; 3],
        });
        std::thread::sleep(Duration::from_millis(10));
        while let Ok(Some((imu, _))) = subscription.take() {
            // The rates may come through before the first attitude does.
            if imu.orientation_covariance[0] == -1.0 {
                rate_only += 1;
            } else {
                got = Some(imu);
            }
        }
    }
    let _ = Command::new("kill")
        .args(["-INT", &source.id().to_string()])
        .status();
    let status = source.wait().unwrap();
    let imu = got.unwrap_or_else(|| {
        panic!("no Imu with the attitude relayed within 20 s ({rate_only} without)")
    });
    let w = imu.angular_velocity;
    // FRD → FLU: x stays, y and z change sign (f32 → f64 exactly).
    assert_eq!(
        (w.x, w.y, w.z),
        (0.1f32 as f64, -(0.2f32 as f64), -(0.3f32 as f64))
    );
    assert_eq!(imu.header.frame_id, "base_link");
    // FLU body in the ENU world: the nose 60° left of east, level, a turn about up.
    let o = imu.orientation;
    let half = 30f64.to_radians();
    assert!(
        (o.w - half.cos()).abs() < 1e-6
            && (o.z - half.sin()).abs() < 1e-6
            && o.x.abs() < 1e-6
            && o.y.abs() < 1e-6,
        "{o:?}"
    );
    assert!(status.success(), "relay exit {status:?}");
}
