//! `builtin_interfaces`: ROS time.

use serde::{Deserialize, Serialize};

const NANOS_PER_SEC: i64 = 1_000_000_000;

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds of a ROS clock (epoch or boot time,
/// whatever the publisher used).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    pub sec: i32,
    /// Valid range `[0, 1e9)`; a value outside it is kept as received, not normalized.
    pub nanosec: u32,
}

/// A nanosecond count whose seconds do not fit `Time::sec` (an `i32`: about ±68 years around
/// the epoch, so up to 2038-01-19 for Unix time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{t_ns} ns is outside the range of builtin_interfaces/Time (i32 seconds)")]
pub struct TimeRangeError {
    pub t_ns: i64,
}

impl Time {
    pub const TYPE_NAME: &'static str = "builtin_interfaces/msg/Time";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/builtin_interfaces/msg/Time.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197";

    /// Splits a signed nanosecond count into seconds and a non-negative nanosecond part, the way
    /// `rclcpp::Time` does (so -1 ns is `sec = -1, nanosec = 999_999_999`).
    pub fn from_nanos(t_ns: i64) -> Result<Time, TimeRangeError> {
        let sec =
            i32::try_from(t_ns.div_euclid(NANOS_PER_SEC)).map_err(|_| TimeRangeError { t_ns })?;
        // rem_euclid of a positive divisor lies in [0, 1e9), so it fits u32.
        let nanosec = t_ns.rem_euclid(NANOS_PER_SEC) as u32;
        Ok(Time { sec, nanosec })
    }

    /// Total nanoseconds. Cannot overflow: |sec| < 2^31 and nanosec < 2^32.
    pub fn to_nanos(self) -> i64 {
        i64::from(self.sec) * NANOS_PER_SEC + i64::from(self.nanosec)
    }

    /// True for the all-zero stamp publishers leave when they do not set a time.
    pub fn is_zero(self) -> bool {
        self.sec == 0 && self.nanosec == 0
    }
}
