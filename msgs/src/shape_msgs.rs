//! `shape_msgs`: `Mesh`, `MeshTriangle`.

use serde::{Deserialize, Serialize};

use crate::geometry_msgs::Point;
use crate::ros_message;

/// `shape_msgs/msg/MeshTriangle`: three indices into `Mesh.vertices`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MeshTriangle {
    pub vertex_indices: [u32; 3],
}

/// `shape_msgs/msg/Mesh`: an indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    pub triangles: Vec<MeshTriangle>,
    pub vertices: Vec<Point>,
}

ros_message!(
    MeshTriangle,
    "shape_msgs",
    "msg",
    "MeshTriangle",
    "uint32[3] vertex_indices\n",
    []
);
ros_message!(
    Mesh,
    "shape_msgs",
    "msg",
    "Mesh",
    "MeshTriangle[] triangles\ngeometry_msgs/Point[] vertices\n",
    [MeshTriangle, Point]
);
