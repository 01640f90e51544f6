//! Synthetic parts and scans with answers known by construction, for tests,
//! examples and benchmarks: a box, a stepped block (CAD-like, coarse
//! triangles), and an orthographic "scan" of a mesh by ray casting a grid.

use nalgebra::{Point3, Vector3};
use scan::scene::{Mesh, Tracer};

/// An axis-aligned box from the origin to `size_m`, 12 triangles, outward normals.
///
/// ```
/// let m = inspect::synthetic::box_mesh([0.06, 0.04, 0.02]);
/// assert_eq!(m.triangles.len(), 12);
/// assert!((m.area_m2() - 2.0 * (0.06 * 0.04 + 0.06 * 0.02 + 0.04 * 0.02)).abs() < 1e-12);
/// ```
pub fn box_mesh(size_m: [f64; 3]) -> Mesh {
    let [x, y, z] = size_m;
    let v = [
        [0.0, 0.0, 0.0],
        [x, 0.0, 0.0],
        [x, y, 0.0],
        [0.0, y, 0.0],
        [0.0, 0.0, z],
        [x, 0.0, z],
        [x, y, z],
        [0.0, y, z],
    ];
    let quads = [
        [0, 3, 2, 1], // bottom, -z
        [4, 5, 6, 7], // top, +z
        [0, 1, 5, 4], // -y
        [2, 3, 7, 6], // +y
        [1, 2, 6, 5], // +x
        [3, 0, 4, 7], // -x
    ];
    let mut m = Mesh {
        vertices_m: v.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
        ..Default::default()
    };
    for q in quads {
        m.triangles.push([q[0], q[1], q[2]]);
        m.triangles.push([q[0], q[2], q[3]]);
    }
    m
}

/// A stepped block (an L profile in x-z extruded along y): `length × width`,
/// `height` for x < length/2 and `step_height` beyond. Closed, outward normals,
/// no T-junctions; 20 triangles. The CAD-like part of the tests.
///
/// ```
/// let m = inspect::synthetic::stepped_block(0.06, 0.04, 0.03, 0.015);
/// let (lo, hi) = m.bounds().unwrap();
/// assert_eq!((hi - lo).z, 0.03);
/// // Area: two L caps, bottom, top, step riser, step top, two ends, two sides.
/// let cap = 0.03 * 0.03 + 0.03 * 0.015;
/// let want = 2.0 * cap + 0.04 * (0.06 + 0.03 + 0.015 + 0.03 + 0.03 + 0.015);
/// assert!((m.area_m2() - want).abs() < 1e-12);
/// ```
pub fn stepped_block(length: f64, width: f64, height: f64, step_height: f64) -> Mesh {
    let h = length / 2.0;
    // Profile in (x, z), counter-clockwise seen from -y.
    let prof = [
        (0.0, 0.0),
        (length, 0.0),
        (length, step_height),
        (h, step_height),
        (h, height),
        (0.0, height),
    ];
    // Caps: the L triangulated without T-junctions (indices into prof).
    extrude_profile(&prof, &[[5, 0, 1], [5, 1, 3], [1, 2, 3], [5, 3, 4]], width)
}

/// An L bracket (profile in x-z extruded along y over `width`): a base plate
/// `length` long and `thickness` thick on z = 0, and a flange of the same
/// thickness at x ∈ [0, thickness] rising to `flange_height`. The profile has a
/// vertex at the flange's root on its outer face, (0, thickness), so a bend of
/// the flange about its root (`bend:` in [`crate::defect`]) moves whole
/// triangles. Closed, outward normals; 24 triangles.
///
/// ```
/// let m = inspect::synthetic::bracket(0.06, 0.04, 0.003, 0.03);
/// assert_eq!(m.triangles.len(), 24);
/// let (lo, hi) = m.bounds().unwrap();
/// assert_eq!(((hi - lo).x, (hi - lo).z), (0.06, 0.03));
/// // Area: two L caps, then the profile's perimeter times the width.
/// let cap = 0.06 * 0.003 + 0.003 * (0.03 - 0.003);
/// let want = 2.0 * cap + 0.04 * 2.0 * (0.06 + 0.03);
/// assert!((m.area_m2() - want).abs() < 1e-12);
/// ```
pub fn bracket(length: f64, width: f64, thickness: f64, flange_height: f64) -> Mesh {
    let t = thickness;
    let prof = [
        (0.0, 0.0),
        (length, 0.0),
        (length, t),
        (t, t),
        (t, flange_height),
        (0.0, flange_height),
        (0.0, t),
    ];
    // A fan from the inner corner (t, t), which sees every other vertex.
    let fan = [[3, 4, 5], [3, 5, 6], [3, 6, 0], [3, 0, 1], [3, 1, 2]];
    extrude_profile(&prof, &fan, width)
}

/// A closed solid from a simple polygon in (x, z), counter-clockwise seen from
/// −y, extruded from y = 0 to `width`; `cap` triangulates the polygon
/// (indices into `prof`, counter-clockwise).
fn extrude_profile(prof: &[(f64, f64)], cap: &[[u32; 3]], width: f64) -> Mesh {
    let mut m = Mesh::default();
    for y in [0.0, width] {
        for &(x, z) in prof {
            m.vertices_m.push(Point3::new(x, y, z));
        }
    }
    let n = prof.len() as u32;
    // Sides: profile edge k → k+1 at y=0 and y=width.
    for k in 0..n {
        let (a, b) = (k, (k + 1) % n);
        m.triangles.push([a, a + n, b + n]);
        m.triangles.push([a, b + n, b]);
    }
    for t in cap {
        m.triangles.push([t[0], t[1], t[2]]); // y = 0, normal -y
        m.triangles.push([t[0] + n, t[2] + n, t[1] + n]); // y = width, normal +y
    }
    m
}

/// A rectangular plate `length × width × thickness` on z ∈ [0, thickness] with
/// a through hole of `hole_diameter` along z at its centre, the bore a
/// polygon of at least `segments` sides (vertices on the circle). The faces
/// are rings from the bore to the plate's edge, with the plate's corners as
/// vertices; closed, outward normals, no T-junctions.
///
/// ```
/// let m = inspect::synthetic::plate_with_hole(0.06, 0.04, 0.005, 0.01, 128);
/// // Area: two faces with the hole, the outer walls and the bore (a polygon
/// // of 132 sides: 128 and the 4 corners' directions).
/// let (tops, bore) = {
///     let (mut a, mut p) = (0.0, 0.0);
///     let mut t: Vec<f64> = (0..128).map(|k| k as f64 / 128.0 * std::f64::consts::TAU).collect();
///     for (x, y) in [(0.03, 0.02), (-0.03, 0.02), (-0.03, -0.02), (0.03, -0.02)] {
///         t.push(f64::atan2(y, x).rem_euclid(std::f64::consts::TAU));
///     }
///     t.sort_by(f64::total_cmp);
///     for k in 0..t.len() {
///         let d = t[(k + 1) % t.len()] - t[k];
///         let d = d.rem_euclid(std::f64::consts::TAU);
///         a += 0.5 * 0.005f64.powi(2) * d.sin();
///         p += 2.0 * 0.005 * (d / 2.0).sin();
///     }
///     (2.0 * (0.06 * 0.04 - a), p * 0.005)
/// };
/// let want = tops + 2.0 * (0.06 + 0.04) * 0.005 + bore;
/// assert!((m.area_m2() - want).abs() < 1e-12, "{} {want}", m.area_m2());
/// ```
pub fn plate_with_hole(
    length: f64,
    width: f64,
    thickness: f64,
    hole_diameter: f64,
    segments: usize,
) -> Mesh {
    let (hx, hy) = (length / 2.0, width / 2.0);
    let r = hole_diameter / 2.0;
    let tau = std::f64::consts::TAU;
    let mut angles: Vec<f64> = (0..segments.max(8))
        .map(|k| k as f64 / segments.max(8) as f64 * tau)
        .collect();
    for (x, y) in [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)] {
        angles.push(y.atan2(x).rem_euclid(tau));
    }
    angles.sort_by(f64::total_cmp);
    angles.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let n = angles.len() as u32;
    let mut m = Mesh::default();
    // Vertex index: (z ring: 0 bottom, 1 top) × (0 bore, 1 edge) × angle.
    let idx = |top: u32, edge: u32, k: u32| (top * 2 + edge) * n + k % n;
    for z in [0.0, thickness] {
        for edge in [false, true] {
            for &a in &angles {
                let (c, s) = (a.cos(), a.sin());
                let rho = if edge {
                    (hx / c.abs().max(1e-300)).min(hy / s.abs().max(1e-300))
                } else {
                    r
                };
                m.vertices_m
                    .push(Point3::new(hx + rho * c, hy + rho * s, z));
            }
        }
    }
    for k in 0..n {
        let k1 = k + 1;
        // Top (+z) and bottom (−z) rings.
        m.triangles
            .push([idx(1, 0, k), idx(1, 1, k), idx(1, 1, k1)]);
        m.triangles
            .push([idx(1, 0, k), idx(1, 1, k1), idx(1, 0, k1)]);
        m.triangles
            .push([idx(0, 0, k), idx(0, 1, k1), idx(0, 1, k)]);
        m.triangles
            .push([idx(0, 0, k), idx(0, 0, k1), idx(0, 1, k1)]);
        // Outer walls (outward) and the bore (facing the axis).
        m.triangles
            .push([idx(0, 1, k), idx(0, 1, k1), idx(1, 1, k1)]);
        m.triangles
            .push([idx(0, 1, k), idx(1, 1, k1), idx(1, 1, k)]);
        m.triangles
            .push([idx(0, 0, k), idx(1, 0, k1), idx(0, 0, k1)]);
        m.triangles
            .push([idx(0, 0, k), idx(1, 0, k), idx(1, 0, k1)]);
    }
    m
}

/// An orthographic scan of `mesh` seen along `dir` (towards the part): a grid
/// of rays `spacing_m` apart over the part's silhouette; hits become vertices,
/// grid cells whose three corners hit within `3 × spacing_m` in depth become
/// triangles (as the scanner's organised mesh). Vertices in the mesh's frame.
pub fn ortho_scan(mesh: &Mesh, dir: Vector3<f64>, spacing_m: f64) -> Mesh {
    let Ok(tracer) = Tracer::new(mesh) else {
        return Mesh::default();
    };
    let Some(d) = dir.try_normalize(0.0) else {
        return Mesh::default();
    };
    let (u, v) = crate::basis::plane_basis(&d);
    let Some((lo, hi)) = mesh.bounds() else {
        return Mesh::default();
    };
    let c = nalgebra::center(&lo, &hi);
    let r = (hi - lo).norm() * 0.5 + spacing_m;
    let n = (2.0 * r / spacing_m).ceil() as usize + 1;
    let origin = c - d * (4.0 * r);
    let mut index = vec![u32::MAX; n * n];
    let mut depth = vec![f64::NAN; n * n];
    let mut out = Mesh::default();
    let ray = nalgebra::Unit::new_unchecked(d);
    for j in 0..n {
        for i in 0..n {
            let o = origin + u * (-r + i as f64 * spacing_m) + v * (-r + j as f64 * spacing_m);
            if let Some(hit) = tracer.cast(&o, &ray, 10.0 * r) {
                index[j * n + i] = out.vertices_m.len() as u32;
                depth[j * n + i] = hit.t_m;
                out.vertices_m.push(hit.point);
            }
        }
    }
    let near = |a: usize, b: usize| (depth[a] - depth[b]).abs() <= 3.0 * spacing_m;
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let (a, b, cc, dd) = (
                j * n + i,
                j * n + i + 1,
                (j + 1) * n + i + 1,
                (j + 1) * n + i,
            );
            for t in [[a, b, cc], [a, cc, dd]] {
                if t.iter().all(|&k| index[k] != u32::MAX)
                    && near(t[0], t[1])
                    && near(t[1], t[2])
                    && near(t[0], t[2])
                {
                    // Facing against `dir` (towards the viewer): u × v = -d.
                    out.triangles.push([index[t[0]], index[t[2]], index[t[1]]]);
                }
            }
        }
    }
    out
}

/// Each triangle split regularly into `n²` (corner positions by barycentric
/// formula; vertices on shared edges are not merged). For benchmarks: a
/// 20-triangle block with `n = 71` has 100 820 triangles.
///
/// ```
/// let m = inspect::synthetic::subdivide(&inspect::synthetic::box_mesh([1.0, 1.0, 1.0]), 3);
/// assert_eq!(m.triangles.len(), 12 * 9);
/// assert!((m.area_m2() - 6.0).abs() < 1e-12);
/// ```
pub fn subdivide(mesh: &Mesh, n: usize) -> Mesh {
    let n = n.max(1);
    let mut out = Mesh::default();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices_m[i as usize]);
        let base = out.vertices_m.len() as u32;
        let idx = |i: usize, j: usize| base + (i * (2 * n + 3 - i) / 2 + j) as u32;
        for i in 0..=n {
            for j in 0..=n - i {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                out.vertices_m.push(a + (b - a) * u + (c - a) * v);
            }
        }
        for i in 0..n {
            for j in 0..n - i {
                out.triangles
                    .push([idx(i, j), idx(i + 1, j), idx(i, j + 1)]);
                if i + j + 1 < n {
                    out.triangles
                        .push([idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    /// Divergence theorem: sum of (a · (b × c)) / 6 over triangles = volume;
    /// every edge shared by exactly two triangles, in opposite directions.
    fn assert_closed_with_volume(m: &Mesh, want: f64) {
        let vol: f64 = m
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.vertices_m[i as usize].coords);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum();
        assert!((vol - want).abs() < 1e-12, "{vol} vs {want}");
        let mut edges = std::collections::HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &c) in &edges {
            assert_eq!(c, 1);
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} unmatched");
        }
    }

    #[test]
    fn bracket_and_plate_with_hole_are_closed_and_outward() {
        assert_closed_with_volume(
            &bracket(0.06, 0.04, 0.003, 0.03),
            0.04 * (0.06 * 0.003 + 0.003 * 0.027),
        );
        let m = plate_with_hole(0.06, 0.04, 0.005, 0.01, 8);
        // 8 directions and the 4 corners', the bore a 12-gon with its vertices on
        // the circle: area Σ r² sin(Δθ) / 2.
        let mut t: Vec<f64> = (0..8)
            .map(|k| k as f64 * std::f64::consts::FRAC_PI_4)
            .collect();
        for (x, y) in [
            (0.03f64, 0.02f64),
            (-0.03, 0.02),
            (-0.03, -0.02),
            (0.03, -0.02),
        ] {
            t.push(y.atan2(x).rem_euclid(std::f64::consts::TAU));
        }
        t.sort_by(f64::total_cmp);
        let bore: f64 = (0..t.len())
            .map(|k| {
                let d = (t[(k + 1) % t.len()] - t[k]).rem_euclid(std::f64::consts::TAU);
                0.5 * 0.005f64.powi(2) * d.sin()
            })
            .sum();
        assert_eq!(m.vertices_m.len(), 4 * 12);
        assert_closed_with_volume(&m, (0.06 * 0.04 - bore) * 0.005);
    }

    #[test]
    fn stepped_block_is_closed_and_outward() {
        assert_closed_with_volume(
            &stepped_block(0.06, 0.04, 0.03, 0.015),
            0.03 * 0.04 * 0.03 + 0.03 * 0.04 * 0.015,
        );
    }

    #[test]
    fn ortho_scan_of_a_box_top_lies_on_it() {
        let m = box_mesh([0.06, 0.04, 0.02]);
        let s = ortho_scan(&m, -Vector3::z(), 0.001);
        // 61 × 41 grid points on the top face (edges included, within float luck).
        assert!(s.vertices_m.len() >= 59 * 39, "{}", s.vertices_m.len());
        assert!(s.vertices_m.iter().all(|p| (p.z - 0.02).abs() < 1e-9));
        assert!(!s.triangles.is_empty());
        let n = {
            let [a, b, c] = s.triangles[0].map(|i| s.vertices_m[i as usize]);
            (b - a).cross(&(c - a))
        };
        assert!(n.z > 0.0, "scan triangles face the viewer");
    }
}
