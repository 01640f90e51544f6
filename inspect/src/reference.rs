//! The reference (CAD) surface: loading STL/PLY/OBJ in a given or detected unit,
//! and signed closest-point queries through parry's BVH.

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::{Polyline, TriMesh, TriMeshFlags};
use scan::scene::{load_mesh, Mesh};

use crate::{Error, Result};

/// Bounding-box diagonals (metres) a part in the cell can have: from a 2 mm clip
/// to a 1 m panel (the working volume is ~0.3 m). Unit detection picks the unit
/// that puts the file's diagonal in this range.
pub const PLAUSIBLE_DIAGONAL_M: (f64, f64) = (0.002, 1.0);

/// How the reference's unit was chosen.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    /// Metres per file unit (0.001 for millimetres).
    pub m_per_unit: f64,
    /// True when detected from the bounding box rather than given.
    pub detected: bool,
}

/// The closest point of the reference surface to a query point.
#[derive(Clone, Copy, Debug)]
pub struct Closest {
    /// Closest surface point, reference frame, metres.
    pub point_m: Point3<f64>,
    /// Signed distance, metres: positive outside the part (material added),
    /// negative inside (material missing); sign from the angle-weighted
    /// pseudo-normal of the closest face, edge or vertex.
    pub signed_m: f64,
    /// Index of the closest triangle.
    pub triangle: u32,
}

/// A reference surface prepared for queries.
pub struct Reference {
    /// Where it came from (for messages).
    pub path: PathBuf,
    /// The mesh in metres, reference frame.
    pub mesh: Mesh,
    pub unit: Unit,
    /// Unit outward normal of each triangle.
    pub normals: Vec<Vector3<f64>>,
    shape: TriMesh,
    /// The sharp edges (dihedral angle above [`SHARP_EDGE_DEG`], or open).
    edges: Option<Polyline>,
}

/// Edges whose faces' normals differ by more than this are the part's sharp
/// edges (where structured light is least reliable).
pub const SHARP_EDGE_DEG: f64 = 30.0;

/// The sharp edges of a mesh as segments (vertices welded on a 1 nm grid, so
/// that split triangles' rounding does not open their shared edges).
///
/// ```
/// let e = inspect::reference::sharp_edges(&inspect::synthetic::box_mesh([1.0, 1.0, 1.0]));
/// assert_eq!(e.len(), 12); // the face diagonals are flat
/// // Split 7 × 7 per triangle (rounding on shared edges): 7 segments per edge.
/// let fine = inspect::synthetic::subdivide(&inspect::synthetic::box_mesh([0.06, 0.04, 0.03]), 7);
/// assert_eq!(inspect::reference::sharp_edges(&fine).len(), 12 * 7);
/// ```
pub fn sharp_edges(mesh: &Mesh) -> Vec<(Point3<f64>, Point3<f64>)> {
    use std::collections::HashMap;
    let mut weld: HashMap<[i64; 3], u32> = HashMap::new();
    let id: Vec<u32> = mesh
        .vertices_m
        .iter()
        .map(|v| {
            let n = weld.len() as u32;
            *weld
                .entry([v.x, v.y, v.z].map(|c| (c * 1e9).round() as i64))
                .or_insert(n)
        })
        .collect();
    let mut faces: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (f, t) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (id[t[k] as usize], id[t[(k + 1) % 3] as usize]);
            if a != b {
                faces.entry((a.min(b), a.max(b))).or_default().push(f);
            }
        }
    }
    let normal = |f: usize| {
        let [a, b, c] = mesh.triangles[f].map(|i| mesh.vertices_m[i as usize]);
        (b - a)
            .cross(&(c - a))
            .try_normalize(0.0)
            .unwrap_or_default()
    };
    let cos_max = SHARP_EDGE_DEG.to_radians().cos();
    let mut pos = vec![Point3::origin(); weld.len()];
    for (v, &i) in mesh.vertices_m.iter().zip(&id) {
        pos[i as usize] = *v;
    }
    let mut out: Vec<_> = faces
        .iter()
        .filter(|(_, fs)| fs.len() != 2 || normal(fs[0]).dot(&normal(fs[1])) < cos_max)
        .map(|(&(a, b), _)| (pos[a as usize], pos[b as usize]))
        .collect();
    out.sort_by(|x, y| {
        (x.0.x, x.0.y, x.0.z)
            .partial_cmp(&(y.0.x, y.0.y, y.0.z))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    out
}

fn pv(p: &Point3<f64>) -> PVec {
    PVec::new(p.x, p.y, p.z)
}

/// The unit that puts a bounding-box diagonal of `diag` file units within
/// [`PLAUSIBLE_DIAGONAL_M`]: metres first, then millimetres.
///
/// ```
/// assert_eq!(inspect::reference::detect_unit(60.0), Some(0.001)); // a 60 mm part in mm
/// assert_eq!(inspect::reference::detect_unit(0.06), Some(1.0)); // the same part in metres
/// assert_eq!(inspect::reference::detect_unit(5000.0), None); // neither
/// ```
pub fn detect_unit(diag: f64) -> Option<f64> {
    let (lo, hi) = PLAUSIBLE_DIAGONAL_M;
    [1.0, 0.001]
        .into_iter()
        .find(|s| (lo..=hi).contains(&(diag * s)))
}

impl Reference {
    /// Loads a reference mesh. `m_per_unit` converts file units to metres; `None`
    /// detects metres or millimetres from the bounding box and says so in
    /// [`Reference::warning`].
    pub fn load(path: &Path, m_per_unit: Option<f64>) -> Result<Reference> {
        let bad = |reason: String| Error::Reference {
            path: path.to_path_buf(),
            reason,
        };
        let raw = load_mesh(path, 1.0)?;
        let diag = diagonal(&raw);
        let unit = match m_per_unit {
            Some(s) => {
                if !(s.is_finite() && s > 0.0) {
                    return Err(Error::invalid(
                        "--reference-scale",
                        format!("must be a positive number of metres per unit, got {s}"),
                    ));
                }
                Unit {
                    m_per_unit: s,
                    detected: false,
                }
            }
            None => Unit {
                m_per_unit: detect_unit(diag).ok_or_else(|| {
                    bad(format!(
                        "its bounding box diagonal is {diag:.4} file units, which is a plausible part \
                         ({}-{} m) neither in metres nor in millimetres; give its unit with --reference-scale",
                        PLAUSIBLE_DIAGONAL_M.0, PLAUSIBLE_DIAGONAL_M.1
                    ))
                })?,
                detected: true,
            },
        };
        let mut mesh = raw;
        for v in &mut mesh.vertices_m {
            *v = Point3::from(v.coords * unit.m_per_unit);
        }
        let mut r = Reference::from_mesh(mesh).map_err(|e| bad(e.to_string()))?;
        r.path = path.to_path_buf();
        r.unit = unit;
        Ok(r)
    }

    /// A reference from a mesh already in metres (unit 1, not detected).
    pub fn from_mesh(mesh: Mesh) -> Result<Reference> {
        mesh.validate("reference mesh")?;
        let normals: Vec<Vector3<f64>> = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices_m[i as usize]);
                (b - a)
                    .cross(&(c - a))
                    .try_normalize(0.0)
                    .unwrap_or_default()
            })
            .collect();
        let shape = TriMesh::with_flags(
            mesh.vertices_m.iter().map(pv).collect(),
            mesh.triangles.clone(),
            TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES,
        )
        .map_err(|e| Error::invalid("reference mesh", format!("{e:?}")))?;
        let segs = sharp_edges(&mesh);
        let edges = (!segs.is_empty()).then(|| {
            let v = segs.iter().flat_map(|(a, b)| [pv(a), pv(b)]).collect();
            let idx = (0..segs.len() as u32).map(|k| [2 * k, 2 * k + 1]).collect();
            Polyline::new(v, Some(idx))
        });
        Ok(Reference {
            path: PathBuf::new(),
            mesh,
            unit: Unit {
                m_per_unit: 1.0,
                detected: false,
            },
            normals,
            shape,
            edges,
        })
    }

    /// A warning to show when the unit was detected rather than given.
    pub fn warning(&self) -> Option<String> {
        self.unit.detected.then(|| {
            format!(
                "{}: no --reference-scale given; its size ({:.1} mm diagonal) says the file is in {}",
                self.path.display(),
                self.diagonal_m() * 1e3,
                if self.unit.m_per_unit == 1.0 {
                    "metres"
                } else {
                    "millimetres"
                }
            )
        })
    }

    /// Bounding-box diagonal, metres.
    pub fn diagonal_m(&self) -> f64 {
        diagonal(&self.mesh)
    }

    /// Area-weighted centroid of the surface, metres.
    pub fn centroid_m(&self) -> Point3<f64> {
        let (mut sum, mut area) = (Vector3::zeros(), 0.0);
        for t in &self.mesh.triangles {
            let [a, b, c] = t.map(|i| self.mesh.vertices_m[i as usize]);
            let w = (b - a).cross(&(c - a)).norm() * 0.5;
            sum += w * (a.coords + b.coords + c.coords) / 3.0;
            area += w;
        }
        Point3::from(sum / area.max(f64::MIN_POSITIVE))
    }

    /// Distance from `p` to the nearest sharp edge, metres (infinite without any).
    pub fn distance_to_sharp_edge_m(&self, p: &Point3<f64>) -> f64 {
        use parry3d_f64::query::PointQuery;
        match &self.edges {
            Some(e) => {
                let q = e.project_local_point(pv(p), false).point;
                (Point3::new(q.x, q.y, q.z) - p).norm()
            }
            None => f64::INFINITY,
        }
    }

    /// The closest surface point to `p` (reference frame, metres) within
    /// `max_dist_m`; `None` beyond it or for a non-finite `p`.
    pub fn closest(&self, p: &Point3<f64>, max_dist_m: f64) -> Option<Closest> {
        let (proj, (tri, _)) = self
            .shape
            .project_local_point_and_get_location_with_max_dist(pv(p), false, max_dist_m)?;
        let q = Point3::new(proj.point.x, proj.point.y, proj.point.z);
        let d = (p - q).norm();
        Some(Closest {
            point_m: q,
            signed_m: if proj.is_inside { -d } else { d },
            triangle: tri,
        })
    }
}

/// Unsigned distance from `p` to `mesh` by testing every triangle: the
/// reference (oracle and benchmark peer) for the BVH queries.
///
/// ```
/// let m = inspect::synthetic::box_mesh([1.0, 1.0, 1.0]);
/// let d = inspect::reference::brute_force_distance_m(&m, &nalgebra::Point3::new(0.5, 0.5, 1.25));
/// assert!((d - 0.25).abs() < 1e-12);
/// ```
pub fn brute_force_distance_m(mesh: &Mesh, p: &Point3<f64>) -> f64 {
    use parry3d_f64::query::PointQuery;
    let q = pv(p);
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| pv(&mesh.vertices_m[i as usize]));
            parry3d_f64::shape::Triangle::new(a, b, c).distance_to_local_point(q, true)
        })
        .fold(f64::INFINITY, f64::min)
}

fn diagonal(m: &Mesh) -> f64 {
    m.bounds().map(|(lo, hi)| (hi - lo).norm()).unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::synthetic::box_mesh;

    #[test]
    fn signed_distance_of_a_box_is_known() {
        let r = Reference::from_mesh(box_mesh([0.06, 0.04, 0.02])).unwrap();
        // 1 mm above the top face (z = 0.02), and 1 mm below it inside.
        let up = r.closest(&Point3::new(0.03, 0.02, 0.021), 1.0).unwrap();
        assert!((up.signed_m - 0.001).abs() < 1e-12, "{}", up.signed_m);
        let down = r.closest(&Point3::new(0.03, 0.02, 0.019), 1.0).unwrap();
        assert!((down.signed_m + 0.001).abs() < 1e-12, "{}", down.signed_m);
        // Outside a corner: distance to the corner, positive.
        let c = r
            .closest(&Point3::new(-0.001, -0.001, -0.001), 1.0)
            .unwrap();
        assert!((c.signed_m - 0.001 * 3f64.sqrt()).abs() < 1e-12);
        assert!(r.closest(&Point3::new(1.0, 1.0, 1.0), 0.01).is_none());
        assert!((r.centroid_m() - Point3::new(0.03, 0.02, 0.01)).norm() < 1e-12);
        // The top's centre is 20 mm from the long edges, 5 mm above the face 15 mm.
        let e = r.distance_to_sharp_edge_m(&Point3::new(0.03, 0.02, 0.02));
        assert!((e - 0.02).abs() < 1e-12, "{e}");
        let e = r.distance_to_sharp_edge_m(&Point3::new(0.03, 0.005, 0.02));
        assert!((e - 0.005).abs() < 1e-12, "{e}");
    }

    #[test]
    fn unit_is_detected_from_size_and_wrong_sizes_are_refused() {
        let t = tempfile::tempdir().unwrap();
        let mut mm = box_mesh([60.0, 40.0, 20.0]);
        let p = t.path().join("part.stl");
        scan::io::write_mesh(&p, &mm, scan::io::MeshFormat::Stl).unwrap();
        let r = Reference::load(&p, None).unwrap();
        assert_eq!(r.unit.m_per_unit, 0.001);
        assert!(r.warning().unwrap().contains("millimetres"));
        assert!(
            (r.diagonal_m() - (0.06f64.powi(2) + 0.04f64.powi(2) + 0.02f64.powi(2)).sqrt()).abs()
                < 1e-6
        );
        // 5 km of "millimetres or metres" is no part.
        for v in &mut mm.vertices_m {
            *v = Point3::from(v.coords * 100.0);
        }
        scan::io::write_mesh(&p, &mm, scan::io::MeshFormat::Stl).unwrap();
        let e = Reference::load(&p, None).err().unwrap().to_string();
        assert!(e.contains("--reference-scale"), "{e}");
        assert!(Reference::load(&p, Some(-1.0)).is_err());
    }
}
