//! `std_msgs`: the standard header, and the multi-array ros2_control's forward command
//! controllers take as their command.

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

/// `std_msgs/msg/Float64MultiArray`: the command of ros2_control's forward command controller.
/// For the gimbal's effort controller, `data = [pan, tilt]` in N·m and the layout is left
/// empty: the controller reads only `data`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    pub layout: MultiArrayLayout,
    pub data: Vec<f64>,
}

impl Float64MultiArray {
    pub const TYPE_NAME: &'static str = "std_msgs/msg/Float64MultiArray";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/std_msgs/msg/Float64MultiArray.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f";

    /// A flat array with an empty layout (no dimensions, offset 0): what a forward command
    /// controller expects, one value per joint in its configured joint order.
    pub fn from_data(data: Vec<f64>) -> Float64MultiArray {
        Float64MultiArray {
            layout: MultiArrayLayout::default(),
            data,
        }
    }
}

/// `std_msgs/msg/MultiArrayLayout`: how a multi-array's flat `data` maps onto dimensions.
/// Empty (`dim` empty, `data_offset` 0) means "a plain vector".
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Outermost dimension first.
    pub dim: Vec<MultiArrayDimension>,
    /// Elements to skip at the front of `data`.
    pub data_offset: u32,
}

impl MultiArrayLayout {
    pub const TYPE_NAME: &'static str = "std_msgs/msg/MultiArrayLayout";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/std_msgs/msg/MultiArrayLayout.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_4c66e6f78e740ac103a94cf63259f968e48c617e7699e829b63c21a5cb50dac6";
}

/// `std_msgs/msg/MultiArrayDimension`: one dimension of a multi-array layout.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    pub label: String,
    /// Elements along this dimension.
    pub size: u32,
    /// `size` times the next inner dimension's stride (the innermost: `size`), as in the
    /// `.msg` file's image example.
    pub stride: u32,
}

impl MultiArrayDimension {
    pub const TYPE_NAME: &'static str = "std_msgs/msg/MultiArrayDimension";
    pub const MSG_DEFINITION: &'static str =
        include_str!("../definitions/std_msgs/msg/MultiArrayDimension.msg");
    pub const TYPE_HASH: &'static str =
        "RIHS01_5e773a60a4c7fc8a54985f307c7837aa2994252a126c301957a24e31282c9cbe";
}
