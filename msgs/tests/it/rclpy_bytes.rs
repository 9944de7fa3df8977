//! Our encodings against bytes the real ROS 2 serializer wrote: `rclpy.serialization
//! .serialize_message` of ROS 2 Jazzy (rmw_fastrtps_cpp, Fast CDR), run once on the messages
//! below and pasted as hex. To regenerate, e.g. for the JointState:
//!
//! ```python
//! from rclpy.serialization import serialize_message
//! from sensor_msgs.msg import JointState
//! from builtin_interfaces.msg import Time
//! j = JointState()
//! j.header.stamp = Time(sec=1700000000, nanosec=123456789)
//! j.header.frame_id = 'base_link'
//! j.name = ['pan_joint', 'tilt_joint']
//! j.position, j.velocity, j.effort = [0.1, -0.2], [0.01, 0.02], [0.5, -0.25]
//! print(serialize_message(j).hex())
//! ```
//!
//! Fast CDR skips alignment padding without writing it, so those bytes hold whatever the buffer
//! held (they differ from run to run); we write zeros. Each test lists the padding offsets:
//! there our bytes must be zero, everywhere else identical to ROS's.

use std::ops::Range;

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::JointState;
use eots_msgs::std_msgs::{Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use eots_msgs::{RosMessage, decode_cdr, encode_cdr};

fn from_hex(hex: &str) -> Vec<u8> {
    assert!(hex.len().is_multiple_of(2));
    (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).expect("hex"))
        .collect()
}

/// `msg` encodes to `ros` except in `padding` (offsets in the whole payload, encapsulation
/// header included), where ours is zero; and `ros`, padding garbage and all, decodes to `msg`.
fn assert_matches_ros<T: RosMessage + PartialEq + std::fmt::Debug>(
    msg: &T,
    ros_hex: &str,
    padding: &[Range<usize>],
) {
    let ros = from_hex(ros_hex);
    let ours = encode_cdr(msg);
    assert_eq!(ours.len(), ros.len(), "{} length", T::TYPE_NAME);
    let is_padding = |i: usize| padding.iter().any(|r| r.contains(&i));
    for (i, (a, b)) in ours.iter().zip(&ros).enumerate() {
        if is_padding(i) {
            assert_eq!(*a, 0, "{}: our padding byte {i}", T::TYPE_NAME);
        } else {
            assert_eq!(
                a,
                b,
                "{}: byte {i}\nours {ours:02x?}\nros  {ros:02x?}",
                T::TYPE_NAME
            );
        }
    }
    let decoded: T = decode_cdr(&ros).unwrap_or_else(|e| panic!("{}: {e}", T::TYPE_NAME));
    assert_eq!(&decoded, msg);
}

#[test]
fn joint_state_matches_rclpy() {
    let msg = JointState {
        header: Header {
            stamp: Time {
                sec: 1_700_000_000,
                nanosec: 123_456_789,
            },
            frame_id: "base_link".into(),
        },
        name: vec!["pan_joint".into(), "tilt_joint".into()],
        position: vec![0.1, -0.2],
        velocity: vec![0.01, 0.02],
        effort: vec![0.5, -0.25],
    };
    // Body (payload offset - 4): frame_id 8..22, pad to 24; names 24..59 with pads after each
    // string (42..44, 59..60); position count 60, doubles 64..80; velocity count 80, pad
    // 84..88, doubles 88..104; effort count 104, pad 108..112, doubles 112..128.
    let ros = "0001000000f1536515cd5b070a000000626173655f6c696e6b000000020000000a00000070616e5f\
               6a6f696e7400a6030b00000074696c745f6a6f696e740000020000009a9999999999b93f9a999999\
               9999c9bf0200000064076b047b14ae47e17a843f7b14ae47e17a943f020000000000000000000000\
               0000e03f000000000000d0bf";
    assert_matches_ros(&msg, ros, &[26..28, 46..48, 63..64, 88..92, 112..116]);
}

#[test]
fn float64_multi_array_command_matches_rclpy() {
    // The forward command controller's effort command: empty layout, data = [pan, tilt] N·m.
    // Body: dim count 0..4, data_offset 4..8, data count 8..12, pad 12..16, doubles 16..32.
    let ros = "0001000000000000000000000200000064735f3a000000000000d03f000000000000f8bf";
    let padding = 16..20;
    assert_matches_ros(
        &Float64MultiArray::from_data(vec![0.25, -1.5]),
        ros,
        std::slice::from_ref(&padding),
    );
}

#[test]
fn float64_multi_array_with_a_layout_matches_rclpy_byte_for_byte() {
    // A 7-character label makes every field fall on its alignment: no padding, so every byte
    // is compared.
    let msg = Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: "command".into(),
                size: 2,
                stride: 2,
            }],
            data_offset: 0,
        },
        data: vec![0.25, -1.5],
    };
    let ros = "000100000100000008000000636f6d6d616e640002000000020000000000000002000000000000000000\
               d03f000000000000f8bf";
    assert_eq!(encode_cdr(&msg), from_hex(ros));
    assert_matches_ros(&msg, ros, &[]);
}

#[test]
fn clock_matches_rclpy() {
    let msg = Clock {
        clock: Time {
            sec: 42,
            nanosec: 500_000_000,
        },
    };
    assert_matches_ros(&msg, "000100002a0000000065cd1d", &[]);
}
