//! A lockstep run has no start handshake: a reader that matches a loop topic's writer after
//! its first periods (a recorder starting slowly on a busy machine) must still get every period
//! from the first, with the QoS the recorder asks for ([`topics::reader_of`] of what the suite's
//! publisher offers). Opens DDS: runs only inside tests/run's network namespace.

use std::time::{Duration, Instant};

use crate::common;

use eots_msgs::RosMessage;
use eots_msgs::sensor_msgs::Imu;
use eots_nodes::contract::axes::{GimbalState, payload_gyro};
use eots_nodes::contract::topics;
use eots_nodes::sim_time::header;
use ros2_client::Node;

/// Periods written before the reader exists.
const PERIODS: usize = 20;

fn stamp_ns(h: &eots_msgs::std_msgs::Header) -> i64 {
    h.stamp.sec as i64 * 1_000_000_000 + h.stamp.nanosec as i64
}

/// Writes `PERIODS` messages (`make(k)`) on the suite topic `name` as the lockstep publisher
/// does; the publisher is returned so that it stays alive.
fn publish_periods<M: RosMessage + 'static>(
    node: &mut Node,
    name: &str,
    make: impl Fn(usize) -> M,
) -> ros2_client::Publisher<M> {
    let (package, type_name) = split_type(M::TYPE_NAME);
    let t = common::topic(
        node,
        &format!("/{name}"),
        package,
        type_name,
        &topics::offered_qos(name, true),
    );
    let p = node.create_publisher::<M>(&t, None).unwrap();
    for k in 0..PERIODS {
        assert!(p.publish(make(k)).is_ok(), "{name}: period {k} not written");
    }
    p
}

/// Reads `name` with the recorder's QoS until `PERIODS` messages arrived (30 s at most); their
/// stamps in arrival order.
fn read_periods<M: RosMessage + 'static>(
    node: &mut Node,
    name: &str,
    stamp: impl Fn(&M) -> i64,
) -> Vec<i64> {
    let (package, type_name) = split_type(M::TYPE_NAME);
    let offered = topics::offered_qos(name, true);
    let t = common::topic(
        node,
        &format!("/{name}"),
        package,
        type_name,
        &topics::reader_of(&offered, 1000),
    );
    let sub = node.create_subscription::<M>(&t, None).unwrap();
    let until = Instant::now() + Duration::from_secs(30);
    let mut got = Vec::new();
    while got.len() < PERIODS && Instant::now() < until {
        match sub.take() {
            Ok(Some((m, _))) => got.push(stamp(&m)),
            _ => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    got
}

fn split_type(full: &str) -> (&str, &str) {
    let (package, rest) = full.split_once('/').unwrap();
    (package, rest.rsplit_once('/').unwrap().1)
}

#[test]
fn a_reader_that_matches_late_gets_every_lockstep_period_from_the_first() {
    if !eots_testkit::dds_allowed(
        "a_reader_that_matches_late_gets_every_lockstep_period_from_the_first",
    ) {
        return;
    }
    let t_ns = |k: usize| k as i64 * 1_000_000;
    let state = GimbalState {
        los_rad: [1e-6, -2e-6],
        joint_rad: [1e-6, -2e-6],
        joint_rate_rad_s: [0.0; 2],
        torque_nm: [0.0; 2],
    };
    let mut writer = common::test_node("lockstep_writer", "88");
    let _gyro = publish_periods(&mut writer, topics::GYRO, |k| {
        payload_gyro(header(t_ns(k), "gimbal_payload"), [0.0; 2])
    });
    let _joints = publish_periods(&mut writer, topics::JOINT_STATES, |k| {
        state.joint_state(header(t_ns(k), ""))
    });
    let _los = publish_periods(&mut writer, topics::LOS_ERROR, |k| {
        state.los_error(header(t_ns(k), "gimbal_payload"))
    });
    let _base = publish_periods(&mut writer, topics::BASE_IMU, |k| {
        Imu::angular_rate_only(header(t_ns(k), "base_link"), [0.0; 3])
    });
    common::spin(&mut writer);
    // Another participant, made after every period above was written.
    let mut reader = common::test_node("late_recorder", "88");
    let expected: Vec<i64> = (0..PERIODS).map(t_ns).collect();
    for (name, got) in [
        (
            topics::GYRO,
            read_periods(&mut reader, topics::GYRO, |m: &Imu| stamp_ns(&m.header)),
        ),
        (
            topics::JOINT_STATES,
            read_periods(
                &mut reader,
                topics::JOINT_STATES,
                |m: &eots_msgs::sensor_msgs::JointState| stamp_ns(&m.header),
            ),
        ),
        (
            topics::LOS_ERROR,
            read_periods(
                &mut reader,
                topics::LOS_ERROR,
                |m: &eots_msgs::eots_msgs::LosError| stamp_ns(&m.header),
            ),
        ),
        (
            topics::BASE_IMU,
            read_periods(&mut reader, topics::BASE_IMU, |m: &Imu| stamp_ns(&m.header)),
        ),
    ] {
        assert_eq!(got, expected, "{name}: the periods a late reader got");
    }
}
