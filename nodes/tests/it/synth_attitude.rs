//! The synthesized disturbance carries the drone's attitude (issue 14): every `/disturbance/imu`
//! sample's `orientation` is the attitude integrated from the rates (level, facing the world's
//! x, at t = 0), a unit quaternion whose step from one sample to the next is the trapezoid of
//! the two rates: checked here with a quaternion product written out by hand. Opens DDS: runs
//! only inside tests/run's network namespace.

use std::process::Command;
use std::time::{Duration, Instant};

use crate::common;

use eots_msgs::sensor_msgs::Imu;
use eots_nodes::contract::topics;

/// `a ⊗ b`, quaternions as (x, y, z, w).
fn mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// The rotation by the rotation vector `v` as a quaternion (x, y, z, w).
fn exp(v: [f64; 3]) -> [f64; 4] {
    let angle = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if angle == 0.0 {
        return [0.0, 0.0, 0.0, 1.0];
    }
    let s = (angle / 2.0).sin() / angle;
    [v[0] * s, v[1] * s, v[2] * s, (angle / 2.0).cos()]
}

#[test]
fn the_synthesized_disturbance_carries_the_integrated_attitude() {
    if !eots_testkit::dds_allowed("the_synthesized_disturbance_carries_the_integrated_attitude") {
        return;
    }
    let mut node = common::test_node("attitude_check", "90");
    let sub: ros2_client::Subscription<Imu> = common::loop_reader(
        &mut node,
        &format!("/{}", topics::BASE_IMU),
        "sensor_msgs",
        "Imu",
    );
    common::spin(&mut node);
    let source = Command::new(env!("CARGO_BIN_EXE_disturbance_source"))
        .args([
            "--ros-args",
            "-p",
            "mode:=synth",
            "-p",
            "rate_hz:=1000.0",
            "-p",
            "duration_s:=4.0",
        ])
        .env("ROS_DOMAIN_ID", "90")
        .spawn()
        .unwrap();
    let mut source = common::KillOnDrop(source);
    let mut got: Vec<Imu> = Vec::new();
    let until = Instant::now() + Duration::from_secs(30);
    while Instant::now() < until {
        match sub.take() {
            Ok(Some((imu, _))) => got.push(imu),
            _ => {
                if matches!(source.0.try_wait(), Ok(Some(_))) {
                    break;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        }
    }
    let status = source.0.wait().unwrap();
    assert!(status.success(), "source: {status}");
    assert!(got.len() > 2000, "{} samples", got.len());
    let xyzw = |m: &Imu| {
        let q = &m.orientation;
        [q.x, q.y, q.z, q.w]
    };
    let rate = |m: &Imu| {
        let w = &m.angular_velocity;
        [w.x, w.y, w.z]
    };
    let stamp = |m: &Imu| m.header.stamp.to_nanos();
    let (mut checked, mut worst, mut largest_angle) = (0usize, 0.0f64, 0.0f64);
    for pair in got.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert_eq!(b.orientation_covariance, [0.0; 9], "the attitude is given");
        let q = xyzw(b);
        let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-12, "not a unit quaternion: {q:?}");
        largest_angle = largest_angle.max(2.0 * q[3].abs().min(1.0).acos());
        if stamp(b) - stamp(a) != 1_000_000 {
            continue; // a sample lost between them (best effort): no step to check
        }
        let (ra, rb) = (rate(a), rate(b));
        let mean = [0, 1, 2].map(|i| 0.5 * (ra[i] + rb[i]) * 1e-3);
        let want = mul(xyzw(a), exp(mean));
        // q and −q are the same attitude.
        let d = q
            .iter()
            .zip(&want)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let d_neg = q
            .iter()
            .zip(&want)
            .map(|(x, y)| (x + y).abs())
            .fold(0.0, f64::max);
        worst = worst.max(d.min(d_neg));
        checked += 1;
    }
    if let Some(first) = got.iter().find(|m| stamp(m) == 0) {
        assert_eq!(xyzw(first), [0.0, 0.0, 0.0, 1.0], "level at t = 0");
    }
    println!(
        "{} samples, {checked} steps checked: largest difference {worst:.1e}, attitude up to {:.1} mrad from level",
        got.len(),
        largest_angle * 1e3
    );
    assert!(checked > 2000, "{checked} steps checked");
    assert!(worst < 1e-12, "a step differs by {worst}");
    assert!(
        largest_angle > 1e-3,
        "the drone turned ({largest_angle} rad)"
    );
}
