//! `geometry_msgs` (vendored from ros2/common_interfaces).

use serde::{Deserialize, Serialize};

use crate::fixed_array;

/// A 3-vector (always anchored at the origin).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_message!(
    Vector3,
    "geometry_msgs",
    GEOMETRY_MSGS__VECTOR3,
    [("x", "float64"), ("y", "float64"), ("z", "float64")]
);

/// A position in free space.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_message!(
    Point,
    "geometry_msgs",
    GEOMETRY_MSGS__POINT,
    [("x", "float64"), ("y", "float64"), ("z", "float64")]
);

/// An orientation. `Default` is the identity (w = 1), as the .msg defaults say.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}
ros_message!(
    Quaternion,
    "geometry_msgs",
    GEOMETRY_MSGS__QUATERNION,
    [
        ("x", "float64"),
        ("y", "float64"),
        ("z", "float64"),
        ("w", "float64")
    ]
);

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}
ros_message!(
    Pose,
    "geometry_msgs",
    GEOMETRY_MSGS__POSE,
    [
        ("position", "geometry_msgs/Point"),
        ("orientation", "geometry_msgs/Quaternion")
    ]
);

/// Linear and angular velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}
ros_message!(
    Twist,
    "geometry_msgs",
    GEOMETRY_MSGS__TWIST,
    [
        ("linear", "geometry_msgs/Vector3"),
        ("angular", "geometry_msgs/Vector3")
    ]
);

/// A pose with its row-major 6x6 covariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}
ros_message!(
    PoseWithCovariance,
    "geometry_msgs",
    GEOMETRY_MSGS__POSEWITHCOVARIANCE,
    [
        ("pose", "geometry_msgs/Pose"),
        ("covariance", "float64[36]")
    ]
);

impl Default for PoseWithCovariance {
    fn default() -> Self {
        Self {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

/// A twist with its row-major 6x6 covariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}
ros_message!(
    TwistWithCovariance,
    "geometry_msgs",
    GEOMETRY_MSGS__TWISTWITHCOVARIANCE,
    [
        ("twist", "geometry_msgs/Twist"),
        ("covariance", "float64[36]")
    ]
);

impl Default for TwistWithCovariance {
    fn default() -> Self {
        Self {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}

/// The transform between two coordinate frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}
ros_message!(
    Transform,
    "geometry_msgs",
    GEOMETRY_MSGS__TRANSFORM,
    [
        ("translation", "geometry_msgs/Vector3"),
        ("rotation", "geometry_msgs/Quaternion")
    ]
);

/// A transform from `header.frame_id` to `child_frame_id` at `header.stamp` (tf2).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: crate::std_msgs::Header,
    pub child_frame_id: String,
    pub transform: Transform,
}
ros_message!(
    TransformStamped,
    "geometry_msgs",
    GEOMETRY_MSGS__TRANSFORMSTAMPED,
    [
        ("header", "std_msgs/Header"),
        ("child_frame_id", "string"),
        ("transform", "geometry_msgs/Transform")
    ]
);
