//! `std_msgs`: the standard header.

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;

/// `std_msgs/msg/Header`: when and in which frame a stamped message was measured.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    pub const TYPE_NAME: &'static str = "std_msgs/msg/Header";
    pub const MSG_DEFINITION: &'static str = include_str!("../definitions/std_msgs/msg/Header.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01";
}
