//! Bad gyro samples never reach the controller's output: NaN, Inf, a value beyond the gyro's
//! range, a stamp going backwards and one jumping an hour ahead, mixed into a good 1 kHz stream,
//! are refused; every good sample gets exactly one finite effort within the torque limit.
//! Opens DDS: runs only inside tests/run's network namespace.

use crate::common;

use std::process::Command;
use std::time::{Duration, Instant};

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::{Float64MultiArray, Header};
use eots_nodes::contract::topics;

fn gyro(t_ns: i64, pan_rad_s: f64) -> Imu {
    Imu::angular_rate_only(
        Header {
            stamp: Time::from_nanos(t_ns).unwrap(),
            frame_id: "gimbal_payload".into(),
        },
        [0.0, 0.5 * pan_rad_s, pan_rad_s],
    )
}

#[test]
fn refused_gyro_samples_never_reach_the_effort_output() {
    if !eots_testkit::dds_allowed("refused_gyro_samples_never_reach_the_effort_output") {
        return;
    }
    let mut node = common::test_node("guard_check", "87");
    let t = common::topic(
        &node,
        "/gimbal/gyro",
        "sensor_msgs",
        "Imu",
        &topics::loop_stream(true),
    );
    let publisher = node.create_publisher::<Imu>(&t, None).unwrap();
    let effort: ros2_client::Subscription<Float64MultiArray> = common::loop_reader(
        &mut node,
        "/gimbal/effort_command",
        "std_msgs",
        "Float64MultiArray",
    );
    common::spin(&mut node);
    // The rate loops alone: the gyro is all this test publishes (the pointing loop would wait
    // for the encoders and the INS).
    let dir = eots_testkit::scratch_dir("controller_guard");
    let config = dir.join("rate_loops.yaml");
    std::fs::write(
        &config,
        eots_testkit::without_pointing_loop(&eots_testkit::paper_config_text()),
    )
    .unwrap();
    let controller = Command::new(env!("CARGO_BIN_EXE_stabilization_controller"))
        .args(["--ros-args", "-p"])
        .arg(format!("config_file:={}", config.display()))
        .args(["-p", "stale_timeout_s:=5.0", "-p", "max_gyro_age_s:=0.0"])
        .env("ROS_DOMAIN_ID", "87")
        .spawn()
        .unwrap();
    let mut controller = common::KillOnDrop(controller);
    common::wait_for_subscriber(&node, &publisher, "the gyro");
    // Readiness from the controller's side: warm-up samples (1 kHz, zero rate) until it answers
    // one, then until its answers stop coming; the counted run then starts right after the last
    // warm-up sample, so the stamps go on without a jump.
    let mut t = 1_000_000_000_000i64;
    let until = Instant::now() + Duration::from_secs(30);
    loop {
        publisher.publish(gyro(t, 0.0)).unwrap();
        t += 1_000_000;
        std::thread::sleep(Duration::from_millis(1));
        if let Ok(Some(_)) = effort.take() {
            break;
        }
        assert!(Instant::now() < until, "the controller never answered");
    }
    let mut quiet_since = Instant::now();
    while quiet_since.elapsed() < Duration::from_millis(200) {
        match effort.take() {
            Ok(Some(_)) => quiet_since = Instant::now(),
            _ => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    let t0 = t;
    let mut good = 0u64;
    let mut bad = 0u64;
    for k in 0..400i64 {
        let t = t0 + k * 1_000_000;
        let rate = 0.01 * ((k as f64) * 0.05).sin() + 0.002;
        publisher.publish(gyro(t, rate)).unwrap();
        good += 1;
        // Every 40th period, one bad sample of each kind in turn.
        if k % 40 == 20 {
            let bad_sample = match (k / 40) % 5 {
                0 => gyro(t + 500_000, f64::NAN),
                1 => gyro(t + 500_000, f64::INFINITY),
                2 => gyro(t + 500_000, 100.0), // beyond the 34.9 rad/s full scale
                3 => gyro(t - 10_000_000, rate), // 10 ms back
                _ => gyro(t + 3_600_000_000_000, rate), // an hour ahead
            };
            publisher.publish(bad_sample).unwrap();
            bad += 1;
        }
        std::thread::sleep(Duration::from_micros(800));
    }
    let mut efforts: Vec<Vec<f64>> = Vec::new();
    let until = Instant::now() + Duration::from_secs(10);
    while (efforts.len() as u64) < good && Instant::now() < until {
        match effort.take() {
            Ok(Some((e, _))) => efforts.push(e.data),
            _ => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    // None beyond one per good sample may follow: listen as long as the warm-up's went quiet.
    let quiet_since = Instant::now();
    while quiet_since.elapsed() < Duration::from_millis(200) {
        match effort.take() {
            Ok(Some((e, _))) => efforts.push(e.data),
            _ => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    let _ = Command::new("kill")
        .args(["-INT", &controller.0.id().to_string()])
        .status();
    let _ = controller.0.wait();
    assert_eq!(bad, 10);
    assert_eq!(
        efforts.len() as u64,
        good,
        "one effort per good sample, none for the {bad} bad"
    );
    // The paper config limits both axes to 0.5 N·m.
    for (k, e) in efforts.iter().enumerate() {
        assert_eq!(e.len(), 2);
        assert!(
            e.iter().all(|x| x.is_finite() && x.abs() <= 0.5),
            "effort {k}: {e:?}"
        );
    }
}
