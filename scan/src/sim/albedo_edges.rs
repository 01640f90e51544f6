//! Where the surface albedo changes sharply: the pixels near albedo edges, where
//! texture biases the line centre and Algorithm 1 makes its ridge errors.

use nalgebra::Point3;
use rayon::prelude::*;

use crate::scene::{luminance, Tracer};
use crate::Result;

use super::cache::barycentric_uv;
use super::Scan;

/// Relative albedo change between the surface points of two adjacent left pixels
/// that counts as an edge: `|a − b| / max(a, b)`. The procedural patterns switch
/// between a dark and a bright albedo (ratio ≥ 2, i.e. ≥ 0.5), while the smooth
/// noise pattern changes by a few per cent per pixel, so 0.2 separates the two.
pub const EDGE_RELATIVE_CHANGE: f64 = 0.2;

/// For each left pixel (row-major), true when its surface point lies within
/// `radius_m` (3D distance) of the surface point of a pixel on an albedo edge
/// (see [`EDGE_RELATIVE_CHANGE`]). Pixels that see nothing are false.
///
/// The albedo is the scene material's, sampled at each pixel centre's ray hit, so
/// the band is ground truth of the simulator, independent of any matcher.
pub fn albedo_edge_band(scan: &Scan, radius_m: f64) -> Result<Vec<bool>> {
    let rig = &scan.rig;
    let scene = &scan.scene;
    let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
    let mesh_rig = scene.mesh_object.transformed(&scene.rig_from_object());
    let tracer = Tracer::new(&mesh_rig)?;
    let object_from_rig = scene.rig_from_object().inverse();
    let uvs = scene.mesh_object.uvs.as_ref();
    let (verts, tris) = (&scene.mesh_object.vertices_m, &scene.mesh_object.triangles);
    // Surface point (rig frame) and albedo luminance at each pixel centre.
    let cells: Vec<Option<(Point3<f64>, f64)>> = (0..h)
        .into_par_iter()
        .flat_map_iter(|j| {
            let (tracer, object_from_rig) = (&tracer, &object_from_rig);
            (0..w).map(move |i| {
                let (o, d) = rig
                    .left
                    .ray_rig(nalgebra::Point2::new(i as f64, j as f64))?;
                let hit = tracer.cast(&o, &d, 100.0)?;
                let p_obj = object_from_rig.transform_point(&hit.point);
                let uv = uvs.map(|uv| barycentric_uv(verts, tris, uv, hit.triangle, &p_obj));
                Some((hit.point, luminance(scene.material.albedo_rgb(&p_obj, uv))))
            })
        })
        .collect();
    let is_step = |a: f64, b: f64| (a - b).abs() > EDGE_RELATIVE_CHANGE * a.max(b).max(1e-9);
    let mut edge = vec![false; w * h];
    for j in 0..h {
        for i in 0..w {
            let Some((_, a)) = cells[j * w + i] else {
                continue;
            };
            for (di, dj) in [(1usize, 0usize), (0, 1)] {
                let (ni, nj) = (i + di, j + dj);
                if ni >= w || nj >= h {
                    continue;
                }
                if let Some((_, b)) = cells[nj * w + ni] {
                    if is_step(a, b) {
                        edge[j * w + i] = true;
                        edge[nj * w + ni] = true;
                    }
                }
            }
        }
    }
    // Search window: the radius in pixels at the nearest depth in the image.
    let min_depth = cells
        .iter()
        .flatten()
        .map(|(p, _)| rig.left_from_rig().transform_point(p).z)
        .fold(f64::INFINITY, f64::min);
    let r_px = if min_depth.is_finite() && min_depth > 0.0 {
        (radius_m * rig.left.fx_px / min_depth).ceil() as isize + 1
    } else {
        1
    };
    let band: Vec<bool> = (0..w * h)
        .into_par_iter()
        .map(|k| {
            let Some((p, _)) = cells[k] else {
                return false;
            };
            let (i, j) = ((k % w) as isize, (k / w) as isize);
            for dj in -r_px..=r_px {
                for di in -r_px..=r_px {
                    let (ni, nj) = (i + di, j + dj);
                    if ni < 0 || nj < 0 || ni >= w as isize || nj >= h as isize {
                        continue;
                    }
                    let q = nj as usize * w + ni as usize;
                    if edge[q] {
                        if let Some((pq, _)) = cells[q] {
                            if (pq - p).norm() <= radius_m {
                                return true;
                            }
                        }
                    }
                }
            }
            false
        })
        .collect();
    Ok(band)
}
