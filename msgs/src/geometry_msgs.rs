//! `geometry_msgs`: `Point`, `Vector3`, `Quaternion`, `Pose`, `Transform`,
//! `TransformStamped`.

use serde::{Deserialize, Serialize};

use crate::ros_message;
use crate::std_msgs::Header;

/// `geometry_msgs/msg/Point`, metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`; the default is the identity (`w = 1`), as the
/// `.msg` file's default values say.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Quaternion {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in
/// `header.frame_id` (maps child coordinates to parent coordinates).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

ros_message!(
    Point,
    "geometry_msgs",
    "msg",
    "Point",
    "float64 x\nfloat64 y\nfloat64 z\n",
    []
);
ros_message!(
    Vector3,
    "geometry_msgs",
    "msg",
    "Vector3",
    "float64 x\nfloat64 y\nfloat64 z\n",
    []
);
ros_message!(
    Quaternion,
    "geometry_msgs",
    "msg",
    "Quaternion",
    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    []
);
ros_message!(
    Pose,
    "geometry_msgs",
    "msg",
    "Pose",
    "Point position\nQuaternion orientation\n",
    [Point, Quaternion]
);
ros_message!(
    Transform,
    "geometry_msgs",
    "msg",
    "Transform",
    "Vector3 translation\nQuaternion rotation\n",
    [Vector3, Quaternion]
);
ros_message!(
    TransformStamped,
    "geometry_msgs",
    "msg",
    "TransformStamped",
    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    [Header, Transform]
);
