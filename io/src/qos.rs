//! The QoS a publisher offered on a recorded topic, as rosbag2 (Jazzy, metadata version 9)
//! stores it: in each MCAP channel's `offered_qos_profiles` metadata and in `metadata.yaml`.
//!
//! rosbag2 writes the whole `rmw_qos_profile_t`; what a recording of ours varies is reliability,
//! durability and history. Deadline, lifespan and liveliness lease are always
//! `RMW_DURATION_INFINITE`, liveliness `automatic`, as for every rclcpp publisher that does not
//! set them.

use serde::Serialize;

/// The QoS rosbag2 Jazzy records for a default publisher (reliable, volatile, keep last 10,
/// infinite deadline/lifespan/lease), serialized as it does it: yaml-cpp's `Dump` of a list,
/// string enums (metadata version 9), no trailing newline. Equal to
/// `OfferedQos::default().to_yaml()`.
pub const OFFERED_QOS_PROFILES: &str = "- history: keep_last
  depth: 10
  reliability: reliable
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false";

/// Whether the publisher retransmits lost samples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Reliability {
    #[default]
    Reliable,
    BestEffort,
}

/// Whether late-joining subscribers get samples published before they joined.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Durability {
    #[default]
    Volatile,
    TransientLocal,
}

/// How many samples the publisher keeps for delivery.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum History {
    /// Keep the last `depth` samples.
    KeepLast { depth: u32 },
    /// Keep every sample (within resource limits); recorded with depth 0, as rclcpp's `KeepAll`.
    KeepAll,
    /// Not known: DDS discovery does not carry a publisher's history, so rosbag2 records a
    /// discovered publisher as `history: unknown`, `depth: 0`, and so do we.
    Unknown,
}

impl Default for History {
    fn default() -> Self {
        History::KeepLast { depth: 10 }
    }
}

/// The QoS profile a topic's publisher offered. The default is rclcpp's default publisher
/// profile, `rclcpp::QoS(10)`: reliable, volatile, keep last 10.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct OfferedQos {
    pub reliability: Reliability,
    pub durability: Durability,
    pub history: History,
}

impl OfferedQos {
    /// `rclcpp::SensorDataQoS()`: best effort, volatile, keep last 5.
    pub const SENSOR_DATA: OfferedQos = OfferedQos {
        reliability: Reliability::BestEffort,
        durability: Durability::Volatile,
        history: History::KeepLast { depth: 5 },
    };

    /// Reliable, volatile, keep last `depth`: `rclcpp::QoS(depth)`.
    pub const fn reliable(depth: u32) -> Self {
        OfferedQos {
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            history: History::KeepLast { depth },
        }
    }

    /// The same profile with transient-local durability (latched, like `/tf_static`).
    pub const fn transient_local(self) -> Self {
        OfferedQos {
            durability: Durability::TransientLocal,
            ..self
        }
    }

    /// The same profile with best-effort reliability.
    pub const fn best_effort(self) -> Self {
        OfferedQos {
            reliability: Reliability::BestEffort,
            ..self
        }
    }

    /// Read back the first profile of an `offered_qos_profiles` text (rosbag2's YAML list):
    /// reliability, durability, history and depth; what is missing or unknown keeps the
    /// default. Used when copying channels whose QoS we only have as text.
    pub fn from_rosbag2_yaml(text: &str) -> OfferedQos {
        let mut q = OfferedQos::default();
        let mut depth = None;
        let mut keep_all = false;
        let mut unknown = false;
        for line in text.lines() {
            let line = line.trim_start_matches(['-', ' ']);
            if line.starts_with("- ") || line.is_empty() {
                continue;
            }
            match line.split_once(':').map(|(k, v)| (k.trim(), v.trim())) {
                Some(("reliability", "best_effort")) => q.reliability = Reliability::BestEffort,
                Some(("reliability", "reliable")) => q.reliability = Reliability::Reliable,
                Some(("durability", "transient_local")) => {
                    q.durability = Durability::TransientLocal
                }
                Some(("durability", "volatile")) => q.durability = Durability::Volatile,
                Some(("history", "keep_all")) => keep_all = true,
                Some(("history", "unknown")) => unknown = true,
                Some(("depth", d)) if depth.is_none() => depth = d.parse().ok(),
                _ => {}
            }
            // Only the first profile of the list.
            if line.starts_with("avoid_ros_namespace_conventions") {
                break;
            }
        }
        q.history = if keep_all {
            History::KeepAll
        } else if unknown {
            History::Unknown
        } else {
            History::KeepLast {
                depth: depth.unwrap_or(10),
            }
        };
        q
    }

    /// This profile as the `offered_qos_profiles` channel metadata rosbag2 Jazzy writes: a
    /// one-item YAML list, exactly as yaml-cpp dumps it, without trailing newline.
    pub fn to_yaml(&self) -> String {
        let p = self.profile();
        let time = |t: RmwTime| format!("\n    sec: {}\n    nsec: {}", t.sec, t.nsec);
        format!(
            "- history: {}\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline:{}\n  \
             lifespan:{}\n  liveliness: {}\n  liveliness_lease_duration:{}\n  \
             avoid_ros_namespace_conventions: {}",
            p.history,
            p.depth,
            p.reliability,
            p.durability,
            time(p.deadline),
            time(p.lifespan),
            p.liveliness,
            time(p.liveliness_lease_duration),
            p.avoid_ros_namespace_conventions,
        )
    }

    /// The full profile, in rosbag2's field order, for `metadata.yaml`.
    pub(crate) fn profile(&self) -> QosProfile {
        let (history, depth) = match self.history {
            History::KeepLast { depth } => ("keep_last", depth),
            History::KeepAll => ("keep_all", 0),
            History::Unknown => ("unknown", 0),
        };
        QosProfile {
            history,
            depth,
            reliability: match self.reliability {
                Reliability::Reliable => "reliable",
                Reliability::BestEffort => "best_effort",
            },
            durability: match self.durability {
                Durability::Volatile => "volatile",
                Durability::TransientLocal => "transient_local",
            },
            deadline: INFINITE,
            lifespan: INFINITE,
            liveliness: "automatic",
            liveliness_lease_duration: INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}

/// One entry of `offered_qos_profiles` with the field names and order of rosbag2's
/// `convert<Rosbag2QoS>::encode` (version 9: enums as strings).
#[derive(Debug, Clone, Copy, Serialize)]
pub(crate) struct QosProfile {
    history: &'static str,
    depth: u32,
    reliability: &'static str,
    durability: &'static str,
    deadline: RmwTime,
    lifespan: RmwTime,
    liveliness: &'static str,
    liveliness_lease_duration: RmwTime,
    avoid_ros_namespace_conventions: bool,
}

#[derive(Debug, Clone, Copy, Serialize)]
struct RmwTime {
    sec: u64,
    nsec: u64,
}

/// `RMW_DURATION_INFINITE`.
const INFINITE: RmwTime = RmwTime {
    sec: 9_223_372_036,
    nsec: 854_775_807,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_profile_is_the_constant_byte_for_byte() {
        assert_eq!(OfferedQos::default().to_yaml(), OFFERED_QOS_PROFILES);
        assert_eq!(OfferedQos::reliable(10).to_yaml(), OFFERED_QOS_PROFILES);
    }

    #[test]
    fn yaml_text_and_serde_shape_agree() {
        for qos in [
            OfferedQos::SENSOR_DATA,
            OfferedQos::reliable(1).transient_local(),
            OfferedQos {
                history: History::KeepAll,
                ..OfferedQos::default().best_effort()
            },
        ] {
            let from_text: serde_yaml_ng::Value = serde_yaml_ng::from_str(&qos.to_yaml()).unwrap();
            let from_serde = serde_yaml_ng::to_value(vec![qos.profile()]).unwrap();
            assert_eq!(from_text, from_serde, "{qos:?}");
        }
        let text = OfferedQos::SENSOR_DATA.to_yaml();
        assert!(text.starts_with("- history: keep_last\n  depth: 5\n  reliability: best_effort\n  durability: volatile\n"), "{text}");
        let latched = OfferedQos::reliable(1).transient_local().to_yaml();
        assert!(
            latched.contains("\n  durability: transient_local\n"),
            "{latched}"
        );
        let all = OfferedQos {
            history: History::KeepAll,
            ..OfferedQos::default()
        };
        assert!(
            all.to_yaml()
                .starts_with("- history: keep_all\n  depth: 0\n")
        );
    }

    #[test]
    fn a_discovered_publisher_is_recorded_with_unknown_history_and_read_back() {
        let discovered = OfferedQos {
            history: History::Unknown,
            ..OfferedQos::reliable(1).transient_local()
        };
        let text = discovered.to_yaml();
        assert!(
            text.starts_with("- history: unknown\n  depth: 0\n  reliability: reliable\n  durability: transient_local\n"),
            "{text}"
        );
        assert_eq!(OfferedQos::from_rosbag2_yaml(&text), discovered);
    }
}
