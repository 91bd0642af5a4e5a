//! `tf2_msgs` (vendored from ros2/geometry2): what `/tf` and `/tf_static` carry.

use serde::{Deserialize, Serialize};

use crate::geometry_msgs::TransformStamped;

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    pub transforms: Vec<TransformStamped>,
}
ros_message!(
    TFMessage,
    "tf2_msgs",
    TF2_MSGS__TFMESSAGE,
    [("transforms", "geometry_msgs/TransformStamped[]")]
);
