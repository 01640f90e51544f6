//! Ground truth on topics: what a simulated (or recorded) scan's metrics need,
//! in standard stamped messages, so it reaches the nodes that measure on any host
//! (no shared folder).
//!
//! | what | message | notes |
//! |---|---|---|
//! | true flow B | `sensor_msgs/Image` `32FC2` | as the flow topics ([`crate::convert::flow_to_image`]) |
//! | reference surface | `visualization_msgs/Marker` `TRIANGLE_LIST` | three points per triangle, in the header's frame, metres |
//!
//! The reference mesh goes out with its vertices rounded to float32, as the
//! binary PLY of the sample folder (`mesh.ply`) stores them, so that metrics
//! from the topics and from the folder are the same numbers.

use std::collections::HashMap;

use nalgebra::Point3;
use scan::scene::Mesh as CoreMesh;

use crate::convert::{isometry_from_pose, mesh_to_marker, ConvertError};
use crate::geometry_msgs::Pose;
use crate::std_msgs::{ColorRGBA, Header};
use crate::visualization_msgs::Marker;
use crate::RosMessage;

/// The marker namespace of a reference surface.
pub const GROUND_TRUTH_NS: &str = "ground_truth";

/// `mesh` as the reference surface's marker: `TRIANGLE_LIST`, vertices rounded
/// to float32 (what `mesh.ply` holds), identity pose, unit scale.
pub fn reference_mesh_to_marker(mesh: &CoreMesh, header: Header) -> Marker {
    let rounded = CoreMesh {
        vertices_m: mesh
            .vertices_m
            .iter()
            .map(|p| p.map(|c| f64::from(c as f32)))
            .collect(),
        triangles: mesh.triangles.clone(),
        uvs: None,
    };
    mesh_to_marker(
        &rounded,
        header,
        GROUND_TRUTH_NS,
        0,
        ColorRGBA {
            r: 0.2,
            g: 0.8,
            b: 0.2,
            a: 0.5,
        },
    )
}

fn identity(p: &Pose) -> bool {
    let (o, q) = (&p.position, &p.orientation);
    [o.x, o.y, o.z, q.x, q.y, q.z] == [0.0; 6] && q.w == 1.0
}

/// A `TRIANGLE_LIST` marker as an indexed mesh in the header's frame (its pose
/// and scale applied; points equal bit for bit share a vertex, in order of
/// first use). Refuses another marker type, a point count that is not a
/// multiple of 3, no triangles, and non-finite points.
pub fn marker_to_mesh(m: &Marker) -> Result<CoreMesh, ConvertError> {
    let what = Marker::TYPE_NAME;
    if m.type_ != Marker::TRIANGLE_LIST {
        return Err(ConvertError::new(
            what,
            "type",
            format!("is {}, must be TRIANGLE_LIST ({})", m.type_, Marker::TRIANGLE_LIST),
        ));
    }
    if m.points.is_empty() || !m.points.len().is_multiple_of(3) {
        return Err(ConvertError::new(
            what,
            "points",
            format!("has {} points, must be a positive multiple of 3", m.points.len()),
        ));
    }
    let pose = (!identity(&m.pose))
        .then(|| isometry_from_pose(&m.pose))
        .transpose()?;
    let s = &m.scale;
    let scaled = [s.x, s.y, s.z] != [1.0; 3];
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    let mut vertices_m: Vec<Point3<f64>> = Vec::new();
    let mut corners = Vec::with_capacity(m.points.len());
    for (i, p) in m.points.iter().enumerate() {
        for (c, v) in [("x", p.x), ("y", p.y), ("z", p.z)] {
            if !v.is_finite() {
                return Err(ConvertError::new(
                    what,
                    format!("points[{i}].{c}"),
                    format!("is {v}, must be finite"),
                ));
            }
        }
        let mut q = Point3::new(p.x, p.y, p.z);
        if scaled {
            q = Point3::new(q.x * s.x, q.y * s.y, q.z * s.z);
        }
        if let Some(iso) = &pose {
            q = iso * q;
        }
        let key = [q.x.to_bits(), q.y.to_bits(), q.z.to_bits()];
        let k = *index.entry(key).or_insert_with(|| {
            vertices_m.push(q);
            (vertices_m.len() - 1) as u32
        });
        corners.push(k);
    }
    let triangles = corners.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    Ok(CoreMesh {
        vertices_m,
        triangles,
        uvs: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin_interfaces::Time;

    fn square() -> CoreMesh {
        CoreMesh {
            vertices_m: vec![
                Point3::new(0.0, 0.0, 0.7),
                Point3::new(0.1, 0.0, 0.7),
                Point3::new(0.1, 0.1, 0.7 + 1e-12),
                Point3::new(0.0, 0.1, 0.7),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            uvs: None,
        }
    }

    #[test]
    fn a_reference_mesh_round_trips_as_float32_with_shared_vertices() {
        let h = Header::new(Time { sec: 5, nanosec: 7 }, "scanner_left_optical");
        let m = reference_mesh_to_marker(&square(), h.clone());
        assert_eq!((m.type_, m.points.len(), &m.header), (Marker::TRIANGLE_LIST, 6, &h));
        let back = marker_to_mesh(&m).unwrap();
        assert_eq!(back.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let want: Vec<Point3<f64>> = square()
            .vertices_m
            .iter()
            .map(|p| p.map(|c| f64::from(c as f32)))
            .collect();
        assert_eq!(back.vertices_m, want);
        // 0.7 + 1e-12 is 0.7 in float32: what the PLY would hold.
        assert_eq!(back.vertices_m[2].z, f64::from(0.7f32));
    }

    #[test]
    fn a_marker_that_is_no_triangle_list_is_refused_naming_the_field() {
        let mut m = reference_mesh_to_marker(&square(), Header::default());
        m.points.pop();
        assert_eq!(marker_to_mesh(&m).unwrap_err().field(), "points");
        let mut m = reference_mesh_to_marker(&square(), Header::default());
        m.type_ = Marker::LINE_LIST;
        assert_eq!(marker_to_mesh(&m).unwrap_err().field(), "type");
        let mut m = reference_mesh_to_marker(&square(), Header::default());
        m.points[4].y = f64::NAN;
        assert_eq!(marker_to_mesh(&m).unwrap_err().field(), "points[4].y");
    }

    #[test]
    fn a_marker_pose_and_scale_are_applied() {
        let mut m = reference_mesh_to_marker(&square(), Header::default());
        m.pose.position.z = 1.0;
        m.scale.x = 2.0;
        let back = marker_to_mesh(&m).unwrap();
        assert!((back.vertices_m[1].x - 0.2).abs() < 1e-6);
        assert!((back.vertices_m[1].z - 1.7).abs() < 1e-6);
    }
}
