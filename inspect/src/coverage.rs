//! Coverage: the share of the reference surface that has a scan point within a
//! radius, overall and per region.

use std::collections::HashMap;

use nalgebra::Point3;
use scan::scene::Mesh;

/// A hash grid over points for "is any point within r" queries (cell = r).
pub struct PointGrid {
    cell_m: f64,
    cells: HashMap<[i64; 3], Vec<Point3<f64>>>,
}

impl PointGrid {
    pub fn new(points: impl IntoIterator<Item = Point3<f64>>, cell_m: f64) -> PointGrid {
        let mut cells: HashMap<[i64; 3], Vec<Point3<f64>>> = HashMap::new();
        for p in points {
            if p.coords.iter().all(|c| c.is_finite()) {
                cells.entry(key(&p, cell_m)).or_default().push(p);
            }
        }
        PointGrid { cell_m, cells }
    }

    /// True when a point lies within the grid's cell size of `p`.
    pub fn any_within(&self, p: &Point3<f64>) -> bool {
        let k = key(p, self.cell_m);
        let r2 = self.cell_m * self.cell_m;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        if v.iter().any(|q| (q - p).norm_squared() <= r2) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

fn key(p: &Point3<f64>, cell: f64) -> [i64; 3] {
    [p.x, p.y, p.z].map(|c| (c / cell).floor() as i64)
}

/// Area-weighted sample points of a mesh surface, about `spacing_m` apart
/// (a triangular lattice in barycentric coordinates per triangle): (point, area m²).
pub fn surface_samples(mesh: &Mesh, spacing_m: f64) -> Vec<(Point3<f64>, f64)> {
    surface_samples_indexed(mesh, spacing_m).0
}

/// [`surface_samples`] and, for each sample, the index of its triangle.
pub fn surface_samples_indexed(mesh: &Mesh, spacing_m: f64) -> (Vec<(Point3<f64>, f64)>, Vec<u32>) {
    let mut out = Vec::new();
    let mut tri = Vec::new();
    for (ti, t) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|i| mesh.vertices_m[i as usize]);
        let area = (b - a).cross(&(c - a)).norm() * 0.5;
        if area <= 0.0 {
            continue;
        }
        // n² samples of area A: one per spacing² of area.
        let n = ((area.sqrt() / spacing_m).ceil() as usize).clamp(1, 1024);
        // Centres of the n² sub-triangles of a regular split.
        let mut pts = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n - i {
                let (fi, fj, nf) = (i as f64, j as f64, n as f64);
                pts.push(((fi + 1.0 / 3.0) / nf, (fj + 1.0 / 3.0) / nf));
                if i + j + 1 < n {
                    pts.push(((fi + 2.0 / 3.0) / nf, (fj + 2.0 / 3.0) / nf));
                }
            }
        }
        let w = area / pts.len() as f64;
        for (u, v) in pts {
            out.push((a + (b - a) * u + (c - a) * v, w));
            tri.push(ti as u32);
        }
    }
    (out, tri)
}

/// Covered share of the area of the samples that `select` accepts (given the
/// sample's index and point); `None` when it accepts none.
///
/// ```
/// use inspect::coverage::{covered_share, surface_samples, PointGrid};
/// use inspect::synthetic::box_mesh;
/// // Scan points on the top face only: covered are the top (0.06·0.04 m²) and a
/// // 1.5 mm band of the sides below its rim (0.2 m × 1.5 mm), of 0.0088 m².
/// let m = box_mesh([0.06, 0.04, 0.02]);
/// let pts = (0..=60).flat_map(|i| (0..=40).map(move |j| nalgebra::Point3::new(i as f64 * 1e-3, j as f64 * 1e-3, 0.02)));
/// let grid = PointGrid::new(pts, 1.5e-3);
/// let s = surface_samples(&m, 0.5e-3);
/// let c = covered_share(&s, &grid, |_, _| true).unwrap();
/// assert!((c - (0.0024 + 0.2 * 0.0015) / 0.0088).abs() < 0.005, "{c}");
/// ```
pub fn covered_share(
    samples: &[(Point3<f64>, f64)],
    grid: &PointGrid,
    select: impl Fn(usize, &Point3<f64>) -> bool + Sync,
) -> Option<f64> {
    use rayon::prelude::*;
    let (covered, total) = samples
        .par_iter()
        .enumerate()
        .filter(|(i, (p, _))| select(*i, p))
        .map(|(_, s)| s)
        .map(|(p, w)| (if grid.any_within(p) { *w } else { 0.0 }, *w))
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    (total > 0.0).then(|| covered / total)
}
