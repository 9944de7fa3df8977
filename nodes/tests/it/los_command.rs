//! The pointing loop holds the LOS it is told to (issue 14, item 2): the controller started with
//! `los_azimuth_rad` holds the pan LOS there, and a direction sent on `gimbal/los_command` in the
//! middle of the run moves both axes to it (per axis: pan to its azimuth, tilt to minus its
//! elevation, from where the LOS pointed at t = 0). A lockstep run of the embedded paper config
//! (its 5 Hz pointing loop). Opens DDS: runs only inside tests/run's network namespace.

use std::process::Command;
use std::time::{Duration, Instant};

use crate::common;

use eots_msgs::eots_msgs::LosError;
use eots_msgs::geometry_msgs::{Vector3, Vector3Stamped};
use eots_nodes::contract::topics;

const DOMAIN: &str = "93";

fn node(exe: &str, params: &[&str]) -> common::KillOnDrop {
    let mut args = vec![
        "--ros-args".to_string(),
        "-p".into(),
        "use_sim_time:=true".into(),
    ];
    for p in params {
        args.push("-p".into());
        args.push(p.to_string());
    }
    common::KillOnDrop(
        Command::new(exe)
            .args(&args)
            .env("ROS_DOMAIN_ID", DOMAIN)
            .spawn()
            .unwrap(),
    )
}

#[test]
fn the_pointing_loop_holds_the_commanded_los() {
    if !eots_testkit::dds_allowed("the_pointing_loop_holds_the_commanded_los") {
        return;
    }
    let mut test = common::test_node("los_command_check", DOMAIN);
    let los: ros2_client::Subscription<LosError> = common::loop_reader(
        &mut test,
        &format!("/{}", topics::LOS_ERROR),
        "eots_msgs",
        "LosError",
    );
    let t = common::topic(
        &test,
        &format!("/{}", topics::LOS_COMMAND),
        "geometry_msgs",
        "Vector3Stamped",
        &topics::reliable(),
    );
    let command = test.create_publisher::<Vector3Stamped>(&t, None).unwrap();
    common::spin(&mut test);
    let _controller = node(
        env!("CARGO_BIN_EXE_stabilization_controller"),
        &["los_azimuth_rad:=0.003"],
    );
    common::wait_for_subscriber(&test, &command, "the LOS command");
    let _source = node(env!("CARGO_BIN_EXE_disturbance_source"), &["mode:=synth"]);
    let _plant = node(
        env!("CARGO_BIN_EXE_gimbal_plant"),
        &["lockstep:=true", "duration_s:=6.0"],
    );
    // Azimuth 2 mrad, elevation 1 mrad: pan to +2e-3, tilt (positive down) to −1e-3.
    let (az, el) = (0.002f64, 0.001f64);
    let mut sent = None;
    let mut series: Vec<(f64, [f64; 2])> = Vec::new();
    let until = Instant::now() + Duration::from_secs(60);
    while series.len() < 6000 {
        assert!(
            Instant::now() < until,
            "{} LOS samples in 60 s",
            series.len()
        );
        match los.take() {
            Ok(Some((m, _))) => {
                let t_s = m.header.stamp.to_nanos() as f64 * 1e-9;
                series.push((t_s, [m.pan_rad, m.tilt_rad]));
                if sent.is_none() && t_s >= 2.0 {
                    let v = Vector3 {
                        x: el.cos() * az.cos(),
                        y: el.cos() * az.sin(),
                        z: el.sin(),
                    };
                    command
                        .publish(Vector3Stamped {
                            header: Default::default(),
                            vector: v,
                        })
                        .unwrap();
                    sent = Some(t_s);
                }
            }
            _ => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    let mean = |from_s: f64, to_s: f64, axis: usize| {
        let w: Vec<f64> = series
            .iter()
            .filter(|(t, _)| *t >= from_s && *t < to_s)
            .map(|(_, v)| v[axis])
            .collect();
        w.iter().sum::<f64>() / w.len() as f64
    };
    let (before_pan, before_tilt) = (mean(1.0, 2.0, 0), mean(1.0, 2.0, 1));
    let (after_pan, after_tilt) = (mean(5.0, 6.0, 0), mean(5.0, 6.0, 1));
    println!(
        "parameter: pan {:.1} / tilt {:.1} µrad; after the command (sent at {:.3} s): pan {:.1} / tilt {:.1} µrad",
        before_pan * 1e6,
        before_tilt * 1e6,
        sent.unwrap(),
        after_pan * 1e6,
        after_tilt * 1e6
    );
    // Within 20 µrad of mrad-sized commands: a 1 s mean keeps some of the drift below 1 Hz
    // (8 µrad RMS on each axis, lockstep: the same bits every run, 7.4 µrad the worst here).
    assert!((before_pan - 0.003).abs() < 20e-6, "pan {before_pan}");
    assert!(before_tilt.abs() < 20e-6, "tilt {before_tilt}");
    assert!((after_pan - az).abs() < 20e-6, "pan {after_pan}");
    assert!((after_tilt + el).abs() < 20e-6, "tilt {after_tilt}");
}
