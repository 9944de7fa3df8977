//! Topic and type names as ROS 2 accepts them.

use std::path::Path;

use crate::WriteError;

/// Longest topic name ROS 2 accepts (`RMW_TOPIC_MAX_NAME_LENGTH`: 255 less 8 for prefixes).
const MAX_TOPIC_LEN: usize = 247;

/// Refuses what `rmw_validate_full_topic_name` refuses: a fully qualified name is `/`-led,
/// made of tokens of ASCII letters, digits and `_` that do not start with a digit, separated by
/// single `/`, not ending in `/`, at most 247 bytes.
pub(crate) fn check_topic_name(path: &Path, topic: &str) -> Result<(), WriteError> {
    let reason = if topic.is_empty() {
        Some("it is empty")
    } else if !topic.starts_with('/') {
        Some("it must be absolute (start with '/')")
    } else if topic.ends_with('/') {
        Some("it must not end with '/'")
    } else if !topic
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'/')
    {
        Some("only ASCII letters, digits, '_' and '/' are allowed")
    } else if topic.contains("//") {
        Some("it must not contain '//'")
    } else if topic
        .split('/')
        .any(|token| token.starts_with(|c: char| c.is_ascii_digit()))
    {
        Some("no part of it may start with a digit")
    } else if topic.len() > MAX_TOPIC_LEN {
        Some("it is longer than 247 characters")
    } else {
        None
    };
    match reason {
        Some(reason) => Err(WriteError::InvalidTopic {
            path: path.to_path_buf(),
            topic: topic.to_string(),
            reason,
        }),
        None => Ok(()),
    }
}

/// What is wrong with a message type name for a schema record, if anything. rosbag2 also
/// records service event and action types, so the middle part is not checked.
pub(super) fn type_name_problem(type_name: &str) -> Option<&'static str> {
    let parts: Vec<&str> = type_name.split('/').collect();
    if parts.len() != 3 || parts.iter().any(|p| p.is_empty()) {
        Some("it must look like pkg/msg/Type")
    } else if !type_name
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'/')
    {
        Some("only ASCII letters, digits, '_' and '/' are allowed")
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reason(topic: &str) -> Option<&'static str> {
        match check_topic_name(Path::new("x.mcap"), topic) {
            Ok(()) => None,
            Err(WriteError::InvalidTopic { reason, .. }) => Some(reason),
            Err(other) => panic!("{other}"),
        }
    }

    #[test]
    fn topic_names_follow_rmw_rules() {
        for ok in [
            "/imu",
            "/a",
            "/_hidden",
            "/ns/imu0",
            "/gimbal/los_error",
            "/A_b/C9",
            &format!("/{}", "a".repeat(246)),
        ] {
            assert_eq!(reason(ok), None, "{ok}");
        }
        for (bad, why) in [
            ("", "empty"),
            ("imu", "absolute"),
            ("~/imu", "absolute"),
            ("/", "end with"),
            ("/imu/", "end with"),
            ("//imu", "'//'"),
            ("/ns//imu", "'//'"),
            ("/imu-raw", "letters"),
            ("/imu raw", "letters"),
            ("/imu\n", "letters"),
            ("/ns/{node}", "letters"),
            ("/gyrö", "letters"),
            ("/0imu", "digit"),
            ("/ns/9", "digit"),
        ] {
            let reason = reason(bad).unwrap_or_else(|| panic!("{bad:?} accepted"));
            assert!(reason.contains(why), "{bad:?}: {reason}");
        }
        assert!(
            reason(&format!("/{}", "a".repeat(247)))
                .unwrap()
                .contains("247")
        );
    }

    #[test]
    fn type_names_need_three_parts() {
        assert_eq!(type_name_problem("sensor_msgs/msg/Imu"), None);
        assert_eq!(
            type_name_problem("example_interfaces/srv/AddTwoInts_Event"),
            None
        );
        for bad in [
            "",
            "Imu",
            "sensor_msgs/Imu",
            "a/msg/",
            "/msg/Imu",
            "a/b/c/d",
            "a/msg/B C",
        ] {
            assert!(type_name_problem(bad).is_some(), "{bad:?}");
        }
    }

    #[test]
    fn invalid_topic_error_is_one_line() {
        let err = check_topic_name(Path::new("dir/out.mcap"), "/a\nb").unwrap_err();
        let text = err.to_string();
        assert!(!text.contains('\n'), "{text}");
        assert!(text.starts_with("dir/out.mcap: "), "{text}");
    }
}
