//! Message definitions: the `.msg` texts and the "complete definition" that MCAP's `ros2msg`
//! schema encoding stores.
//!
//! rosbag2 builds the complete definition by concatenating the top-level `.msg` file with the
//! `.msg` file of every type it refers to, recursively, each after a two-line delimiter (80 `=`,
//! then `MSG: pkg/Type`). The order is rosbag2's, not alphabetical by accident: depth first,
//! each file's dependencies in sorted order, each type once. We reproduce that exactly so our
//! schemas are byte-identical to those `ros2 bag record` writes (see `LocalMessageDefinitionSource`
//! in rosbag2_cpp).

use std::collections::{BTreeSet, HashSet};

/// The delimiter line rosbag2 puts before every dependent definition.
pub const DELIMITER: &str =
    "================================================================================\n";

/// `.msg` texts we know, by the name a field would use (`pkg/Type`, without `/msg/`).
const KNOWN: &[(&str, &str)] = &[
    (
        "builtin_interfaces/Time",
        include_str!("../definitions/builtin_interfaces/msg/Time.msg"),
    ),
    (
        "std_msgs/Header",
        include_str!("../definitions/std_msgs/msg/Header.msg"),
    ),
    (
        "geometry_msgs/Quaternion",
        include_str!("../definitions/geometry_msgs/msg/Quaternion.msg"),
    ),
    (
        "geometry_msgs/Vector3",
        include_str!("../definitions/geometry_msgs/msg/Vector3.msg"),
    ),
    (
        "geometry_msgs/Vector3Stamped",
        include_str!("../definitions/geometry_msgs/msg/Vector3Stamped.msg"),
    ),
    (
        "sensor_msgs/Imu",
        include_str!("../definitions/sensor_msgs/msg/Imu.msg"),
    ),
    (
        "std_msgs/Float64MultiArray",
        include_str!("../definitions/std_msgs/msg/Float64MultiArray.msg"),
    ),
    (
        "std_msgs/MultiArrayLayout",
        include_str!("../definitions/std_msgs/msg/MultiArrayLayout.msg"),
    ),
    (
        "std_msgs/MultiArrayDimension",
        include_str!("../definitions/std_msgs/msg/MultiArrayDimension.msg"),
    ),
    (
        "sensor_msgs/JointState",
        include_str!("../definitions/sensor_msgs/msg/JointState.msg"),
    ),
    (
        "rosgraph_msgs/Clock",
        include_str!("../definitions/rosgraph_msgs/msg/Clock.msg"),
    ),
    (
        "px4_msgs/VehicleAngularVelocity",
        include_str!("../definitions/px4_msgs/msg/VehicleAngularVelocity.msg"),
    ),
    (
        "px4_msgs/VehicleAttitude",
        include_str!("../definitions/px4_msgs/msg/VehicleAttitude.msg"),
    ),
    // Our own package: the files colcon builds, not copies.
    (
        "eots_msgs/IdentificationSample",
        include_str!("../msg/IdentificationSample.msg"),
    ),
    ("eots_msgs/ImuBatch", include_str!("../msg/ImuBatch.msg")),
    ("eots_msgs/LosError", include_str!("../msg/LosError.msg")),
    (
        "eots_msgs/LosStatistics",
        include_str!("../msg/LosStatistics.msg"),
    ),
    ("eots_msgs/PsdFrame", include_str!("../msg/PsdFrame.msg")),
];

/// Field types that need no definition of their own (rosbag2's list).
const PRIMITIVE_TYPES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string",
];

/// `sensor_msgs/msg/Imu` or `sensor_msgs/Imu` → (`sensor_msgs`, `Imu`).
fn split_type_name(type_name: &str) -> Option<(&str, &str)> {
    let mut parts = type_name.split('/');
    let package = parts.next()?;
    let second = parts.next()?;
    match (parts.next(), parts.next()) {
        (None, _) => Some((package, second)),
        (Some(name), None) if second == "msg" => Some((package, name)),
        _ => None,
    }
}

/// The `.msg` text of a type we know, by `pkg/msg/Type` or `pkg/Type`.
pub fn msg_definition(type_name: &str) -> Option<&'static str> {
    let (package, name) = split_type_name(type_name)?;
    KNOWN
        .iter()
        .find(|(known, _)| split_type_name(known) == Some((package, name)))
        .map(|(_, text)| *text)
}

/// Types a `.msg` text refers to, as rosbag2 finds them: the first word of each line that is not
/// a comment, minus any `[N]` suffix, when it is not a primitive; a bare `Type` is taken to be in
/// the same package. Sorted, as rosbag2 keeps them in a `std::set`.
fn dependencies(text: &str, package: &str) -> BTreeSet<String> {
    let mut deps = BTreeSet::new();
    for line in text.lines() {
        let line = line.trim_start();
        let word_len = line
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '/'))
            .unwrap_or(line.len());
        let (word, rest) = line.split_at(word_len);
        // `float64[9] x` → the word is `float64`; rosbag2 skips `[...]` before the space.
        let rest = match rest.strip_prefix('[') {
            Some(after) => after.split_once(']').map_or("", |(_, tail)| tail),
            None => rest,
        };
        let followed_by_space = rest.is_empty() || rest.starts_with(char::is_whitespace);
        if word.is_empty() || !followed_by_space || PRIMITIVE_TYPES.contains(&word) {
            continue;
        }
        if word.contains('/') {
            deps.insert(word.to_string());
        } else {
            deps.insert(format!("{package}/{word}"));
        }
    }
    deps
}

/// The complete `ros2msg` definition of `type_name` (`pkg/msg/Type`) in rosbag2's layout, or
/// `None` when the type or one of its dependencies is not one this crate knows.
pub fn ros2msg_schema(type_name: &str) -> Option<String> {
    fn append(
        type_name: &str,
        out: &mut String,
        seen: &mut HashSet<String>,
        depth: u32,
    ) -> Option<()> {
        // rosbag2 gives up at a fixed depth too; our types are 3 deep.
        if depth == 0 {
            return None;
        }
        let text = msg_definition(type_name)?;
        let (package, _) = split_type_name(type_name)?;
        out.push_str(text);
        for dep in dependencies(text, package) {
            if seen.insert(dep.clone()) {
                out.push('\n');
                out.push_str(DELIMITER);
                out.push_str("MSG: ");
                out.push_str(&dep);
                out.push('\n');
                append(&dep, out, seen, depth - 1)?;
            }
        }
        Some(())
    }
    let mut out = String::new();
    append(type_name, &mut out, &mut HashSet::new(), 50)?;
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dependencies_follow_rosbag2_rules() {
        let text = "# comment std_msgs/Header h\nstd_msgs/Header header\nfloat64[9] cov # x\n\
                    Vector3 v\n  geometry_msgs/Quaternion q\nuint8 CONST=1\n";
        let deps: Vec<_> = dependencies(text, "geometry_msgs").into_iter().collect();
        assert_eq!(
            deps,
            [
                "geometry_msgs/Quaternion",
                "geometry_msgs/Vector3",
                "std_msgs/Header"
            ]
        );
    }

    #[test]
    fn type_names_resolve_with_or_without_msg_namespace() {
        assert!(msg_definition("sensor_msgs/msg/Imu").is_some());
        assert_eq!(
            msg_definition("sensor_msgs/Imu"),
            msg_definition("sensor_msgs/msg/Imu")
        );
        assert!(msg_definition("sensor_msgs/srv/Imu").is_none());
        assert!(msg_definition("sensor_msgs/msg/BatteryState").is_none());
        assert!(ros2msg_schema("nav_msgs/msg/Odometry").is_none());
    }
}
