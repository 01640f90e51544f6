//! Grid meshing of an organised point cloud: two triangles per 2×2 cell of valid
//! points, dropping triangles that span a depth discontinuity.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::PointCloud;
use crate::scene::Mesh;

/// Meshing parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshParams {
    /// Longest allowed triangle edge, as a multiple of the pixel footprint `z / f`
    /// (1–100). 8 keeps surfaces up to ~80° from the view direction.
    pub max_edge_factor: f64,
}

impl Default for MeshParams {
    fn default() -> Self {
        MeshParams {
            max_edge_factor: 8.0,
        }
    }
}

/// Per-pixel values of `cloud`'s grid (each point's σ, say) as the per-vertex
/// values of its [`grid_mesh`], whose vertices are the cloud's finite points,
/// row by row.
///
/// ```
/// use scan::recon::{vertex_values, PointCloud};
/// let nan = [f32::NAN; 3];
/// let cloud = PointCloud { width: 3, height: 1, points_m: vec![[0.0, 0.0, 1.0], nan, [0.1, 0.0, 1.0]] };
/// assert_eq!(vertex_values(&cloud, &[7, 8, 9]), vec![7, 9]);
/// ```
pub fn vertex_values<T: Copy>(cloud: &PointCloud, per_pixel: &[T]) -> Vec<T> {
    cloud
        .points_m
        .iter()
        .zip(per_pixel)
        .filter(|(p, _)| is_vertex(p))
        .map(|(_, v)| *v)
        .collect()
}

/// Whether a cloud point becomes a mesh vertex.
fn is_vertex(p: &[f32; 3]) -> bool {
    p.iter().all(|c| c.is_finite())
}

/// Builds a mesh from `cloud`; `focal_px` is the left camera's focal length.
pub fn grid_mesh(cloud: &PointCloud, focal_px: f64, params: &MeshParams) -> Mesh {
    let (w, h) = (cloud.width, cloud.height);
    let mut index = vec![u32::MAX; w * h];
    let mut mesh = Mesh::default();
    for (i, p) in cloud.points_m.iter().enumerate() {
        if is_vertex(p) {
            index[i] = mesh.vertices_m.len() as u32;
            mesh.vertices_m.push(Point3::new(
                f64::from(p[0]),
                f64::from(p[1]),
                f64::from(p[2]),
            ));
        }
    }
    let ok = |a: u32, b: u32, c: u32| -> bool {
        if a == u32::MAX || b == u32::MAX || c == u32::MAX {
            return false;
        }
        let [pa, pb, pc] = [a, b, c].map(|k| mesh.vertices_m[k as usize]);
        let z = (pa.z + pb.z + pc.z) / 3.0;
        let max_len = params.max_edge_factor * z / focal_px;
        let m2 = max_len * max_len;
        (pa - pb).norm_squared() <= m2
            && (pb - pc).norm_squared() <= m2
            && (pc - pa).norm_squared() <= m2
    };
    let mut tris = Vec::new();
    for y in 0..h.saturating_sub(1) {
        for x in 0..w.saturating_sub(1) {
            let (a, b, c, d) = (
                index[y * w + x],
                index[y * w + x + 1],
                index[(y + 1) * w + x + 1],
                index[(y + 1) * w + x],
            );
            // Camera looks along +z with y down: (a, d, c) and (a, c, b) face the camera.
            // Split along a–c where both halves are valid, else along b–d, else
            // keep the one valid half (never two overlapping triangles).
            let (t1, t2) = (ok(a, d, c), ok(a, c, b));
            if t1 && t2 {
                tris.extend([[a, d, c], [a, c, b]]);
                continue;
            }
            let (t3, t4) = (ok(a, d, b), ok(d, c, b));
            if t3 && t4 {
                tris.extend([[a, d, b], [d, c, b]]);
            } else if let Some(t) = [
                (t1, [a, d, c]),
                (t2, [a, c, b]),
                (t3, [a, d, b]),
                (t4, [d, c, b]),
            ]
            .into_iter()
            .find_map(|(valid, t)| valid.then_some(t))
            {
                tris.push(t);
            }
        }
    }
    mesh.triangles = tris;
    mesh
}
