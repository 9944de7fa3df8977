//! Topic names (relative, so `__ns:=` moves the whole suite), message types and QoS of the suite.
//! The README's topic table is this file; [`SUITE`] is what every publisher, the recorder and
//! `eots simulate --out` use ([`bag_qos`]: a profile as a bag records it).

use eots_msgs::eots_msgs::{IdentificationSample, ImuBatch, LosError, LosStatistics, PsdFrame};
use eots_msgs::geometry_msgs::Vector3Stamped;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::Float64MultiArray;
use ros2_client::QosProfile;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};

/// Drone body angular rate (`sensor_msgs/msg/Imu`, frame `base_link`, x roll, y pitch, z yaw).
pub const BASE_IMU: &str = "disturbance/imu";
/// The same samples a batch at a time (`eots_msgs/msg/ImuBatch`): what the synthesizing source
/// publishes in lockstep, one control period per message (10 samples of the 10 kHz stream), so
/// the loop pays one DDS message per period for the drone's rate, not ten.
pub const BASE_IMU_BATCH: &str = "disturbance/imu_batch";
/// Payload gyro of the gimbal (`sensor_msgs/msg/Imu`, frame `gimbal_payload`: z pan, y tilt).
pub const GYRO: &str = "gimbal/gyro";
/// Pan and tilt joints (`sensor_msgs/msg/JointState`: position, velocity relative to the base,
/// effort applied).
pub const JOINT_STATES: &str = "gimbal/joint_states";
/// Motor torque command (`std_msgs/msg/Float64MultiArray`, [pan, tilt] N·m), the convention of
/// ros2_control's effort forward command controller (remap to `/<controller>/commands`).
pub const EFFORT: &str = "gimbal/effort_command";
/// Optional inertial rate command of the payload (`std_msgs/msg/Float64MultiArray`,
/// [pan, tilt] rad/s).
pub const RATE_COMMAND: &str = "gimbal/rate_command";
/// True LOS error from the simulator (`eots_msgs/msg/LosError`).
pub const LOS_ERROR: &str = "gimbal/los_error";
/// A video tracker's LOS error (`geometry_msgs/msg/Vector3Stamped`, rad, stamped at the
/// frame's exposure: z pan (to the left), y tilt (down)); the simulated plant publishes it when
/// the config's pointing loop has a `tracker`, the pointing loop reads it.
pub const TRACKER_ERROR: &str = "tracker/los_error";
/// The LOS the pointing loop holds (`geometry_msgs/msg/Vector3Stamped`: a direction in the
/// world frame, any length), as the `los_azimuth_rad` / `los_elevation_rad` parameters set it.
pub const LOS_COMMAND: &str = "gimbal/los_command";
/// Running LOS statistics per axis (`eots_msgs/msg/LosStatistics`).
pub const LOS_STATISTICS: &str = "los/statistics";
/// Running PSD of the LOS error per axis (`eots_msgs/msg/PsdFrame`).
pub const LOS_PSD: &str = "los/psd";
/// Every period of a bench identification experiment (`eots_msgs/msg/IdentificationSample`),
/// published by the identifier: what `eots identify EXPERIMENT.mcap` fits.
pub const IDENTIFICATION_SAMPLES: &str = "identification/samples";
/// Simulation time (`rosgraph_msgs/msg/Clock`), published by the plant in lockstep mode.
pub const CLOCK: &str = "/clock";
/// PX4's body rate over the uXRCE-DDS bridge (`px4_msgs/msg/VehicleAngularVelocity`).
pub const PX4_ANGULAR_VELOCITY: &str = "/fmu/out/vehicle_angular_velocity";
/// PX4's attitude on the uXRCE-DDS bridge (`px4_msgs/msg/VehicleAttitude`), best effort.
pub const PX4_ATTITUDE: &str = "/fmu/out/vehicle_attitude";

/// A topic of the suite: its type and the QoS its publisher offers.
#[derive(Debug, Clone, Copy)]
pub struct SuiteTopic {
    pub name: &'static str,
    pub type_name: &'static str,
    /// The publisher's QoS, by time base (`true`: sim time / lockstep).
    pub offered: fn(bool) -> QosProfile,
}

/// Every topic the suite publishes: the one table the publishers and the recorder read, so a
/// bag says what was offered even for a topic whose publisher it never saw.
pub const SUITE: [SuiteTopic; 12] = [
    SuiteTopic {
        name: BASE_IMU,
        type_name: Imu::TYPE_NAME,
        offered: loop_stream,
    },
    SuiteTopic {
        name: BASE_IMU_BATCH,
        type_name: ImuBatch::TYPE_NAME,
        offered: loop_stream,
    },
    SuiteTopic {
        name: GYRO,
        type_name: Imu::TYPE_NAME,
        offered: loop_stream,
    },
    SuiteTopic {
        name: JOINT_STATES,
        type_name: JointState::TYPE_NAME,
        offered: state_stream,
    },
    SuiteTopic {
        name: EFFORT,
        type_name: Float64MultiArray::TYPE_NAME,
        offered: loop_stream,
    },
    SuiteTopic {
        name: LOS_ERROR,
        type_name: LosError::TYPE_NAME,
        offered: loop_stream,
    },
    SuiteTopic {
        name: TRACKER_ERROR,
        type_name: Vector3Stamped::TYPE_NAME,
        offered: loop_stream,
    },
    SuiteTopic {
        name: LOS_COMMAND,
        type_name: Vector3Stamped::TYPE_NAME,
        offered: |_| reliable(),
    },
    SuiteTopic {
        name: LOS_STATISTICS,
        type_name: LosStatistics::TYPE_NAME,
        offered: |_| reliable(),
    },
    SuiteTopic {
        name: LOS_PSD,
        type_name: PsdFrame::TYPE_NAME,
        offered: |_| reliable(),
    },
    SuiteTopic {
        name: IDENTIFICATION_SAMPLES,
        type_name: IdentificationSample::TYPE_NAME,
        offered: loop_stream,
    },
    SuiteTopic {
        name: CLOCK,
        type_name: Clock::TYPE_NAME,
        offered: |_| reliable(),
    },
];

/// The loop's own streams: what the recorder records when no topics are given.
pub const LOOP_TOPICS: [&str; 6] = [
    BASE_IMU,
    BASE_IMU_BATCH,
    GYRO,
    JOINT_STATES,
    EFFORT,
    LOS_ERROR,
];

/// The suite's topic `name` (as [`SUITE`] spells it), if it is one.
pub fn suite_topic(name: &str) -> Option<&'static SuiteTopic> {
    SUITE.iter().find(|t| t.name == name)
}

/// A QoS profile as rosbag2 records it in `offered_qos_profiles`.
pub fn bag_qos(q: &QosProfile) -> eots_io::OfferedQos {
    use eots_io::{Durability as D, History as H, Reliability as R};
    eots_io::OfferedQos {
        reliability: match q.reliability {
            Reliability::BestEffort => R::BestEffort,
            Reliability::Reliable { .. } => R::Reliable,
        },
        durability: match q.durability {
            Durability::Volatile => D::Volatile,
            Durability::TransientLocal => D::TransientLocal,
        },
        history: match q.history {
            History::KeepLast { depth } => H::KeepLast {
                depth: depth.min(u32::MAX as usize) as u32,
            },
            History::KeepAll => H::KeepAll,
        },
    }
}

impl SuiteTopic {
    /// What a bag records as this topic's offered QoS (`on_sim_time`: lockstep).
    pub fn bag_qos(&self, on_sim_time: bool) -> eots_io::OfferedQos {
        bag_qos(&(self.offered)(on_sim_time))
    }

    /// The topic as a bag names it: absolute, in the root namespace.
    pub fn absolute_name(&self) -> String {
        if self.name.starts_with('/') {
            self.name.to_string()
        } else {
            format!("/{}", self.name)
        }
    }
}

/// The QoS the suite's publisher of `name` offers (`on_sim_time`: lockstep); [`reliable`] for a
/// name that is not in [`SUITE`].
pub fn offered_qos(name: &str, on_sim_time: bool) -> QosProfile {
    suite_topic(name).map_or_else(reliable, |t| (t.offered)(on_sim_time))
}

/// How many samples a 1 kHz stream's writer keeps: 10 s of the loop. It is how far a live
/// reliable reader may fall behind, or how long a lost datagram may wait for its repair, before
/// the reader is left behind (it then sees a sequence gap, which the recorder counts): a
/// recorder at normal priority next to a SCHED_FIFO loop on 2 cores lags by hundreds of ms at
/// times, and a lockstep run goes faster than real time past passive readers. Memory: a few MB.
pub const HISTORY_DEPTH: usize = 10_000;

/// Streams the loop runs on (disturbance, gyro, effort, LOS error). Chosen for a control loop:
/// - **reliable**, so lockstep and the LOS figures lose nothing a live reader can still take, and
///   so rclpy's default (reliable) subscribers match; a reliable writer also serves best-effort
///   readers such as rclpy's `qos_profile_sensor_data`;
/// - **keep last**, never keep all: a writer replaces its oldest sample rather than wait for a
///   reader to acknowledge it, so no subscriber, however slow or dead (SIGKILLed, its lease not
///   yet expired), can block the loop (vendor/rustdds/PATCHES.md);
/// - **durability by time base**: lockstep is transient local, because its nodes start without a
///   handshake and every node must see every period from the first; real time is volatile,
///   because a sample is worth something to a loop only at the moment it is taken, and a node
///   that (re)starts must not be handed seconds of history to act on.
///
/// `max_blocking_time` now bounds only a local socket backlog.
pub fn loop_stream(on_sim_time: bool) -> QosProfile {
    let (durability, depth) = loop_stream_durability(on_sim_time);
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(std::time::Duration::from_millis(
            if on_sim_time { 1000 } else { 2 },
        )))
        .durability(durability)
        .history(History::KeepLast { depth })
}

fn loop_stream_durability(on_sim_time: bool) -> (Durability, usize) {
    if on_sim_time {
        (Durability::TransientLocal, HISTORY_DEPTH)
    } else {
        (Durability::Volatile, HISTORY_DEPTH)
    }
}

/// The plant's other 1 kHz output (`joint_states`): reliable, as deep as the loop streams, so a
/// recorder loses none of it, and durable by the same time base: a lockstep bag holds every
/// period from the first, however late its recorder matched the plant (a volatile writer sends
/// a late reader a GAP for what it wrote before the match).
pub fn state_stream(on_sim_time: bool) -> QosProfile {
    let (durability, depth) = loop_stream_durability(on_sim_time);
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(durability)
        .history(History::KeepLast { depth })
}

/// Everything else we publish: reliable, volatile, keep last 100 (rclpy's default subscriber
/// matches it).
pub fn reliable() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 100 })
}

/// ROS's sensor-data profile (best effort, volatile, keep last 5): what PX4's bridge offers, so
/// a relay subscribing `/fmu/out/...` must ask no more.
pub fn sensor_data() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

/// A reader that accepts what a reliable writer offers and keeps a deep queue.
pub fn reliable_reader(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// A reader that takes everything a publisher offering `offered` keeps, as rosbag2's recorder
/// subscribes: reliable, and durable where the publisher is (a transient-local writer hands its
/// history only to a transient-local reader; a transient-local reader would not match a
/// volatile writer).
pub fn reader_of(offered: &QosProfile, depth: usize) -> QosProfile {
    reliable_reader(depth).durability(offered.durability)
}

/// The reader side of [`loop_stream`]: the same durability (a transient-local reader would not
/// match a volatile writer), and a queue deep enough for a lockstep backlog.
pub fn loop_stream_reader(on_sim_time: bool) -> QosProfile {
    let (durability, _) = loop_stream_durability(on_sim_time);
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(durability)
        .history(History::KeepLast { depth: 100_000 })
}
