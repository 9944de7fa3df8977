//! `eots_msgs`: this project's own ROS 2 interface package (`msgs/package.xml`,
//! `msgs/msg/*.msg`), what the LOS simulator and analyzer publish.
//!
//! The `.msg` files are the single source of truth: colcon builds them into the C++/Python types
//! other nodes use, and these structs embed the same files. All values are SI (REP 103).

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;
use crate::geometry_msgs::{Quaternion, Vector3};
use crate::sensor_msgs::Imu;
use crate::std_msgs::Header;

/// `eots_msgs/msg/IdentificationSample`: one control period of a bench identification
/// experiment (the `identifier` node): what it commanded and measured, and which experiment
/// the period belongs to.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IdentificationSample {
    pub header: Header,
    pub axis: String,
    pub phase: String,
    pub index: u32,
    pub settling: bool,
    pub target_rad_s: f64,
    pub torque_nm: f64,
    pub rate_rad_s: f64,
    pub angle_rad: f64,
}

impl IdentificationSample {
    pub const TYPE_NAME: &'static str = "eots_msgs/msg/IdentificationSample";
    pub const MSG_DEFINITION: &'static str = include_str!("../msg/IdentificationSample.msg");
    /// Computed by `tools/type_hashes.py` (ROS 2's rosidl_generator_type_description).
    pub const TYPE_HASH: &'static str =
        "RIHS01_b558fd7acba218dda24420404fdd4c498d6b76f4624aac0719deaa59a60f5864";
}

/// `eots_msgs/msg/ImuBatch`: consecutive samples of a body's angular rate (and attitude) in one
/// message: the drone's 10 kHz rate a control period at a time in lockstep. Sample `i` is the
/// `sensor_msgs/msg/Imu` [`ImuBatch::sample`] gives.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ImuBatch {
    /// `frame_id` of every sample; `stamp` the first sample's.
    pub header: Header,
    pub stamp: Vec<Time>,
    pub angular_velocity: Vec<Vector3>,
    /// Each sample's attitude, or empty: unknown.
    pub orientation: Vec<Quaternion>,
}

impl ImuBatch {
    pub const TYPE_NAME: &'static str = "eots_msgs/msg/ImuBatch";
    pub const MSG_DEFINITION: &'static str = include_str!("../msg/ImuBatch.msg");
    /// Computed by `tools/type_hashes.py` (ROS 2's rosidl_generator_type_description).
    pub const TYPE_HASH: &'static str =
        "RIHS01_c61960fc54e5a9f91d786449665309e3c474aead077edd6fdee3542ce657935e";

    pub fn len(&self) -> usize {
        self.stamp.len()
    }

    pub fn is_empty(&self) -> bool {
        self.stamp.is_empty()
    }

    /// Whether the samples carry their attitude.
    pub fn has_orientation(&self) -> bool {
        !self.orientation.is_empty()
    }

    /// Sample `i` as the `Imu` it stands for (`None` past the end, or when the arrays
    /// disagree in length).
    pub fn sample(&self, i: usize) -> Option<Imu> {
        let header = Header {
            stamp: *self.stamp.get(i)?,
            frame_id: self.header.frame_id.clone(),
        };
        let w = self.angular_velocity.get(i)?;
        let rate = [w.x, w.y, w.z];
        if !self.has_orientation() {
            return Some(Imu::angular_rate_only(header, rate));
        }
        let q = self.orientation.get(i)?;
        Some(Imu::attitude_and_rate(header, [q.x, q.y, q.z, q.w], rate))
    }

    /// Every sample in order, or `None` when the arrays disagree in length.
    pub fn samples(&self) -> Option<Vec<Imu>> {
        let n = self.len();
        let consistent = self.angular_velocity.len() == n
            && (self.orientation.is_empty() || self.orientation.len() == n);
        consistent.then(|| (0..n).filter_map(|i| self.sample(i)).collect())
    }

    /// Appends `imu` if it fits the batch (the same frame, and the attitude given or not as
    /// the batch's samples have it; the first sample sets both); false otherwise.
    pub fn push(&mut self, imu: &Imu) -> bool {
        let known = imu.orientation_covariance[0] != -1.0;
        if self.is_empty() {
            self.header = imu.header.clone();
        } else if imu.header.frame_id != self.header.frame_id || known != self.has_orientation() {
            return false;
        }
        self.stamp.push(imu.header.stamp);
        self.angular_velocity.push(imu.angular_velocity);
        if known {
            self.orientation.push(imu.orientation);
        }
        true
    }
}

/// `eots_msgs/msg/LosError`: the simulator's true line-of-sight error, the inertial angle of the
/// payload about each gimbal axis. Only a simulation knows it; a real gimbal must estimate it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LosError {
    pub header: Header,
    pub pan_rad: f64,
    pub tilt_rad: f64,
}

impl LosError {
    pub const TYPE_NAME: &'static str = "eots_msgs/msg/LosError";
    pub const MSG_DEFINITION: &'static str = include_str!("../msg/LosError.msg");
    /// Computed by `tools/type_hashes.py` (ROS 2's rosidl_generator_type_description).
    pub const TYPE_HASH: &'static str =
        "RIHS01_4474a50163fe17639d12f038fa27cc48f7da6fcb3e03cc9575476f9794eafcd6";
}

/// `eots_msgs/msg/LosStatistics`: LOS jitter statistics of one axis over a sliding window, plus
/// counts since start that tell whether the input stream can be trusted.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LosStatistics {
    pub header: Header,
    /// `"pan"` or `"tilt"`.
    pub axis: String,
    pub window_s: f64,
    pub sample_count: u64,
    /// RMS about the window's mean: the jitter, without the slow pointing offset.
    pub los_rms_rad: f64,
    pub los_peak_rad: f64,
    pub los_mean_rad: f64,
    pub los_rms_since_start_rad: f64,
    /// Gaps detected in the input stream since start.
    pub gap_count: u64,
    /// Samples refused since start (NaN, time going backwards).
    pub rejected_count: u64,
}

impl LosStatistics {
    pub const TYPE_NAME: &'static str = "eots_msgs/msg/LosStatistics";
    pub const MSG_DEFINITION: &'static str = include_str!("../msg/LosStatistics.msg");
    /// Computed by `tools/type_hashes.py` (ROS 2's rosidl_generator_type_description).
    pub const TYPE_HASH: &'static str =
        "RIHS01_d50eef44b4f1458976c6ef33fd9569252c0f580663ce491796311aa8547cb79c";
}

/// `eots_msgs/msg/PsdFrame`: one-sided Welch PSD of one axis's LOS error, bin `k` at
/// `k * frequency_resolution_hz`. Unbounded arrays, so `Vec` (CDR writes a length prefix).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PsdFrame {
    pub header: Header,
    /// `"pan"` or `"tilt"`.
    pub axis: String,
    pub sample_rate_hz: f64,
    /// `sample_rate_hz / segment_length`.
    pub frequency_resolution_hz: f64,
    pub segment_length: u32,
    pub segments_averaged: u32,
    /// `segment_length / 2 + 1` bin frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// Density at each of `frequency_hz`, rad²/Hz.
    pub psd_rad2_per_hz: Vec<f64>,
}

impl PsdFrame {
    pub const TYPE_NAME: &'static str = "eots_msgs/msg/PsdFrame";
    pub const MSG_DEFINITION: &'static str = include_str!("../msg/PsdFrame.msg");
    /// Computed by `tools/type_hashes.py` (ROS 2's rosidl_generator_type_description).
    pub const TYPE_HASH: &'static str =
        "RIHS01_55249082630e3e01f83eb7dab10679ffddf046d988faeb0c076e90c26c4153e5";
}
