//! `rosgraph_msgs`: the simulation clock.

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;

/// `rosgraph_msgs/msg/Clock`: the time a simulator publishes on `/clock`, which nodes with
/// `use_sim_time` take as their ROS time.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Clock {
    pub clock: Time,
}

impl Clock {
    pub const TYPE_NAME: &'static str = "rosgraph_msgs/msg/Clock";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/rosgraph_msgs/msg/Clock.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564";
}
