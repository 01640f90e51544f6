//! `visualization_msgs`: `Marker` (Jazzy layout, with textures and embedded mesh
//! files), `UVCoordinate`, `MeshFile`.

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Duration;
use crate::geometry_msgs::{Point, Pose, Vector3};
use crate::ros_message;
use crate::sensor_msgs::CompressedImage;
use crate::std_msgs::{ColorRGBA, Header};

/// `visualization_msgs/msg/UVCoordinate`: a texture coordinate in [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UVCoordinate {
    pub u: f32,
    pub v: f32,
}

/// `visualization_msgs/msg/MeshFile`: a mesh file sent inside a marker.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    pub filename: String,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/Marker` as in ROS 2 Jazzy.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    pub header: Header,
    pub ns: String,
    pub id: i32,
    /// One of the shape constants (`Marker::TRIANGLE_LIST`, …).
    #[serde(rename = "type")]
    pub type_: i32,
    /// `Marker::ADD`, `DELETE` or `DELETEALL`.
    pub action: i32,
    pub pose: Pose,
    pub scale: Vector3,
    pub color: ColorRGBA,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub points: Vec<Point>,
    pub colors: Vec<ColorRGBA>,
    pub texture_resource: String,
    pub texture: CompressedImage,
    pub uv_coordinates: Vec<UVCoordinate>,
    pub text: String,
    pub mesh_resource: String,
    pub mesh_file: MeshFile,
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    pub const ARROW: i32 = 0;
    pub const CUBE: i32 = 1;
    pub const SPHERE: i32 = 2;
    pub const CYLINDER: i32 = 3;
    pub const LINE_STRIP: i32 = 4;
    pub const LINE_LIST: i32 = 5;
    pub const CUBE_LIST: i32 = 6;
    pub const SPHERE_LIST: i32 = 7;
    pub const POINTS: i32 = 8;
    pub const TEXT_VIEW_FACING: i32 = 9;
    pub const MESH_RESOURCE: i32 = 10;
    pub const TRIANGLE_LIST: i32 = 11;
    pub const ARROW_STRIP: i32 = 12;

    pub const ADD: i32 = 0;
    pub const MODIFY: i32 = 0;
    pub const DELETE: i32 = 2;
    pub const DELETEALL: i32 = 3;
}

ros_message!(
    UVCoordinate,
    "visualization_msgs",
    "msg",
    "UVCoordinate",
    "float32 u\nfloat32 v\n",
    []
);
ros_message!(
    MeshFile,
    "visualization_msgs",
    "msg",
    "MeshFile",
    "string filename\nuint8[] data\n",
    []
);
ros_message!(
    Marker,
    "visualization_msgs",
    "msg",
    "Marker",
    "int32 ARROW=0\n\
     int32 CUBE=1\n\
     int32 SPHERE=2\n\
     int32 CYLINDER=3\n\
     int32 LINE_STRIP=4\n\
     int32 LINE_LIST=5\n\
     int32 CUBE_LIST=6\n\
     int32 SPHERE_LIST=7\n\
     int32 POINTS=8\n\
     int32 TEXT_VIEW_FACING=9\n\
     int32 MESH_RESOURCE=10\n\
     int32 TRIANGLE_LIST=11\n\
     int32 ARROW_STRIP=12\n\
     \n\
     int32 ADD=0\n\
     int32 MODIFY=0\n\
     int32 DELETE=2\n\
     int32 DELETEALL=3\n\
     \n\
     std_msgs/Header header\n\
     string ns\n\
     int32 id\n\
     int32 type\n\
     int32 action\n\
     geometry_msgs/Pose pose\n\
     geometry_msgs/Vector3 scale\n\
     std_msgs/ColorRGBA color\n\
     builtin_interfaces/Duration lifetime\n\
     bool frame_locked\n\
     \n\
     geometry_msgs/Point[] points\n\
     std_msgs/ColorRGBA[] colors\n\
     \n\
     string texture_resource\n\
     sensor_msgs/CompressedImage texture\n\
     UVCoordinate[] uv_coordinates\n\
     \n\
     string text\n\
     \n\
     string mesh_resource\n\
     MeshFile mesh_file\n\
     bool mesh_use_embedded_materials\n",
    [
        Header,
        Pose,
        Vector3,
        ColorRGBA,
        Duration,
        Point,
        CompressedImage,
        UVCoordinate,
        MeshFile
    ]
);
