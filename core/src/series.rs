//! Timestamped body angular rate, the common currency between log readers and the numerics.

/// Body axes of the drone, in the order x, y, z of `sensor_msgs/Imu.angular_velocity`
/// (REP 103 body frame: x forward → roll, y left → pitch, z up → yaw).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum BodyAxis {
    Roll,
    Pitch,
    Yaw,
}

impl BodyAxis {
    pub const ALL: [BodyAxis; 3] = [BodyAxis::Roll, BodyAxis::Pitch, BodyAxis::Yaw];

    pub fn name(self) -> &'static str {
        match self {
            BodyAxis::Roll => "roll",
            BodyAxis::Pitch => "pitch",
            BodyAxis::Yaw => "yaw",
        }
    }

    /// Index into `[x, y, z]`.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Angular rate samples as read from a log, possibly irregular, not yet validated.
///
/// Timestamps are kept as the source's integer nanoseconds so that readers of different
/// containers holding the same flight can be compared bit for bit.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RateSeries {
    /// Sample times, nanoseconds (source clock; epoch or boot time, whatever the log used).
    pub t_ns: Vec<i64>,
    /// Angular rate about x (roll), y (pitch), z (yaw), rad/s.
    pub rate_rad_s: [Vec<f64>; 3],
}

impl RateSeries {
    pub fn with_capacity(n: usize) -> Self {
        RateSeries {
            t_ns: Vec::with_capacity(n),
            rate_rad_s: [
                Vec::with_capacity(n),
                Vec::with_capacity(n),
                Vec::with_capacity(n),
            ],
        }
    }

    pub fn push(&mut self, t_ns: i64, xyz_rad_s: [f64; 3]) {
        self.t_ns.push(t_ns);
        for (axis, v) in self.rate_rad_s.iter_mut().zip(xyz_rad_s) {
            axis.push(v);
        }
    }

    pub fn len(&self) -> usize {
        self.t_ns.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_ns.is_empty()
    }
}
