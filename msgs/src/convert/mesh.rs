//! Meshes: `shape_msgs/Mesh` and the RViz `visualization_msgs/Marker` TRIANGLE_LIST.

use nalgebra::Point3;
use scan::scene::Mesh as CoreMesh;

use crate::geometry_msgs::Vector3;
use crate::shape_msgs::{Mesh, MeshTriangle};
use crate::std_msgs::{ColorRGBA, Header};
use crate::visualization_msgs::Marker;
use crate::RosMessage;

use super::*;
use super::{ConvertError, Result};

/// A core mesh as `shape_msgs/Mesh` (texture coordinates are not carried).
pub fn mesh_to_msg(mesh: &CoreMesh) -> Mesh {
    Mesh {
        triangles: mesh
            .triangles
            .iter()
            .map(|t| MeshTriangle { vertex_indices: *t })
            .collect(),
        vertices: mesh.vertices_m.iter().map(point_to_msg).collect(),
    }
}

/// A `shape_msgs/Mesh` as a core mesh: vertices must be finite and every index
/// must name a vertex. An empty mesh is allowed (a scan that saw nothing).
pub fn mesh_from_msg(msg: &Mesh) -> Result<CoreMesh> {
    let what = Mesh::TYPE_NAME;
    let mut vertices_m = Vec::with_capacity(msg.vertices.len());
    for (i, v) in msg.vertices.iter().enumerate() {
        for (c, val) in [("x", v.x), ("y", v.y), ("z", v.z)] {
            if !val.is_finite() {
                return Err(ConvertError::new(
                    what,
                    format!("vertices[{i}].{c}"),
                    format!("is {val}, must be finite"),
                ));
            }
        }
        vertices_m.push(Point3::new(v.x, v.y, v.z));
    }
    let n = msg.vertices.len();
    let mut triangles = Vec::with_capacity(msg.triangles.len());
    for (i, t) in msg.triangles.iter().enumerate() {
        if let Some(k) = t.vertex_indices.iter().position(|&ix| ix as usize >= n) {
            return Err(ConvertError::new(
                what,
                format!("triangles[{i}].vertex_indices[{k}]"),
                format!("is {}, but there are {n} vertices", t.vertex_indices[k]),
            ));
        }
        triangles.push(t.vertex_indices);
    }
    Ok(CoreMesh {
        vertices_m,
        triangles,
        uvs: None,
    })
}

/// A core mesh as an RViz `TRIANGLE_LIST` marker (three points per triangle,
/// identity pose, unit scale). Triangles with an index out of range are skipped.
pub fn mesh_to_marker(
    mesh: &CoreMesh,
    header: Header,
    ns: impl Into<String>,
    id: i32,
    color: ColorRGBA,
) -> Marker {
    let mut points = Vec::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        let vs = t.map(|i| mesh.vertices_m.get(i as usize));
        if let [Some(a), Some(b), Some(c)] = vs {
            points.extend([point_to_msg(a), point_to_msg(b), point_to_msg(c)]);
        }
    }
    Marker {
        header,
        ns: ns.into(),
        id,
        type_: Marker::TRIANGLE_LIST,
        action: Marker::ADD,
        scale: Vector3 {
            x: 1.0,
            y: 1.0,
            z: 1.0,
        },
        color,
        points,
        ..Marker::default()
    }
}
