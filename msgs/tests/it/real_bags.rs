//! Messages written by other people's software decode and re-encode byte for byte.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::geometry_msgs::{Quaternion, Vector3};
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;
use eots_msgs::{RosMessage, decode_cdr, encode_cdr};
use eots_testkit::shared_file;

/// Every message of `topic` in an MCAP file, raw.
fn messages(path: &Path, topic: &str) -> Vec<Vec<u8>> {
    let file = BufReader::new(File::open(path).expect("open mcap"));
    mcap::io::MessageReader::new(file)
        .map(|m| m.expect("valid mcap"))
        .filter(|m| m.channel.topic == topic)
        .map(|m| m.data.into_owned())
        .collect()
}

/// Schema name and text of `topic`'s channel, from the summary section.
fn schema_of(path: &Path, topic: &str) -> Option<(String, String)> {
    let bytes = std::fs::read(path).expect("read mcap");
    let summary = mcap::Summary::read(&bytes).expect("valid summary")?;
    let channel = summary.channels.values().find(|c| c.topic == topic)?;
    let schema = channel.schema.as_ref()?;
    Some((
        schema.name.clone(),
        String::from_utf8_lossy(&schema.data).into_owned(),
    ))
}

/// Decodes every message as `T` and asserts re-encoding gives back the same bytes.
fn assert_reencodes_identically<T: RosMessage>(raw: &[Vec<u8>]) -> Vec<T> {
    assert!(!raw.is_empty(), "no {} messages", T::TYPE_NAME);
    raw.iter()
        .enumerate()
        .map(|(i, bytes)| {
            let msg: T = decode_cdr(bytes)
                .unwrap_or_else(|e| panic!("{} #{i} does not decode: {e}", T::TYPE_NAME));
            assert_eq!(
                &encode_cdr(&msg),
                bytes,
                "{} #{i} re-encodes differently",
                T::TYPE_NAME
            );
            msg
        })
        .collect()
}

#[test]
fn rosbags_testbag_messages_reencode_byte_identically() {
    let Some(path) = shared_file(
        "rosbags_testbag_messages_reencode_byte_identically",
        "rosbags-testbag/test_bag_mcap/test_bag_mcap.mcap",
    ) else {
        return;
    };
    let imus: Vec<Imu> = assert_reencodes_identically(&messages(&path, "/test/sensor_msgs/imu"));
    assert!(
        imus.iter()
            .any(|m| m.angular_velocity != Vector3::default())
    );
    assert_reencodes_identically::<Header>(&messages(&path, "/test/std_msgs/header"));
    assert_reencodes_identically::<Vector3>(&messages(&path, "/test/geometry_msgs/vector3"));
    assert_reencodes_identically::<Quaternion>(&messages(&path, "/test/geometry_msgs/quaternion"));

    let (name, _) = schema_of(&path, "/test/sensor_msgs/imu").expect("schema");
    assert_eq!(name, Imu::TYPE_NAME);
}

#[test]
fn euroc_mcap_imu_messages_reencode_byte_identically() {
    let Some(path) = shared_file(
        "euroc_mcap_imu_messages_reencode_byte_identically",
        "euroc-v1-01-easy-rosbag2-mcap/euroc-v1-01-easy-rosbag2-mcap.mcap",
    ) else {
        return;
    };
    let imus: Vec<Imu> = assert_reencodes_identically(&messages(&path, "/imu"));
    assert_eq!(imus.len(), 29_120);
    assert_eq!(imus[0].header.frame_id, "imu0");
    assert_eq!(imus[0].header.stamp.to_nanos(), 1_403_715_273_262_142_976);
    assert_eq!(imus[0].orientation_covariance[0], -1.0);
}

/// Our Time.msg and the delimiter layout against what rosbag2 (libmcap 1.1) itself wrote for
/// `rcl_interfaces/msg/Log`, whose last dependency is `builtin_interfaces/Time`.
#[test]
fn schema_layout_matches_a_rosbag2_written_file() {
    let Some(path) = shared_file(
        "schema_layout_matches_a_rosbag2_written_file",
        "rosbag2-mcap/rosbag2_cpp_test_rosbag2_cpp_bags_topics_and_services.mcap",
    ) else {
        return;
    };
    let (name, text) = schema_of(&path, "/rosout").expect("rosout schema");
    assert_eq!(name, "rcl_interfaces/msg/Log");
    let tail = format!(
        "uint32 line\n\n{}MSG: builtin_interfaces/Time\n{}",
        eots_msgs::definition::DELIMITER,
        Time::MSG_DEFINITION
    );
    assert!(text.ends_with(&tail), "rosbag2 wrote:\n{text}");
}

/// rosbags wrote the Imu type hash into the EuRoC bag's metadata.yaml; ours must be the same.
#[test]
fn imu_type_hash_matches_rosbag2_metadata() {
    let Some(path) = shared_file(
        "imu_type_hash_matches_rosbag2_metadata",
        "euroc-v1-01-easy-rosbag2-mcap/metadata.yaml",
    ) else {
        return;
    };
    let yaml = std::fs::read_to_string(path).expect("read metadata.yaml");
    assert!(yaml.contains(Imu::TYPE_HASH), "{yaml}");
}
