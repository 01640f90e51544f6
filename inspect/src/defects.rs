//! Defects: connected regions of the scan mesh whose points are out of
//! tolerance on the same side, above a minimum area.

use nalgebra::{Point3, Vector3};
use scan::scene::Mesh;
use serde::Serialize;

use crate::spec::{Band, DecisionRule};

/// How one point's deviation compares with its band.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointClass {
    /// No deviation (not finite, beyond the search limit, or excluded).
    Unmeasured,
    /// Within the band (guard-banded: within the band shrunk by U).
    Conforming,
    /// Guard-banded only: beyond the shrunk band but not beyond the grown one;
    /// `sign` says on which side.
    Uncertain { sign: i8 },
    /// Beyond the band (guard-banded: beyond the band grown by U).
    Nonconforming { sign: i8 },
}

impl PointClass {
    fn sign(self) -> i8 {
        match self {
            PointClass::Uncertain { sign } | PointClass::Nonconforming { sign } => sign,
            _ => 0,
        }
    }
}

/// Classifies a deviation (ISO 14253-1 zones for the guard-banded rule).
///
/// ```
/// use inspect::defects::{classify, PointClass};
/// use inspect::spec::{Band, DecisionRule};
/// let b = Band::symmetric(0.1);
/// assert_eq!(classify(0.09, b, DecisionRule::Simple, 0.02), PointClass::Conforming);
/// assert_eq!(classify(0.09, b, DecisionRule::GuardBanded, 0.02), PointClass::Uncertain { sign: 1 });
/// assert_eq!(classify(-0.13, b, DecisionRule::GuardBanded, 0.02), PointClass::Nonconforming { sign: -1 });
/// assert_eq!(classify(f64::NAN, b, DecisionRule::Simple, 0.0), PointClass::Unmeasured);
/// ```
pub fn classify(dev_mm: f64, band: Band, rule: DecisionRule, u_mm: f64) -> PointClass {
    if !dev_mm.is_finite() {
        return PointClass::Unmeasured;
    }
    let sign = if dev_mm > band.upper_mm { 1 } else { -1 };
    let u = match rule {
        DecisionRule::Simple => 0.0,
        DecisionRule::GuardBanded => u_mm,
    };
    if dev_mm >= band.lower_mm + u && dev_mm <= band.upper_mm - u {
        PointClass::Conforming
    } else if dev_mm < band.lower_mm - u || dev_mm > band.upper_mm + u {
        PointClass::Nonconforming { sign }
    } else {
        PointClass::Uncertain {
            sign: if dev_mm > 0.5 * (band.lower_mm + band.upper_mm) {
                1
            } else {
                -1
            },
        }
    }
}

/// Whether a defect is proven or only possible.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DefectDecision {
    /// Its non-conforming part alone exceeds the minimum area.
    Fail,
    /// It exceeds the minimum area only with points in the uncertainty zone.
    Uncertain,
}

/// A connected out-of-tolerance region.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Defect {
    /// Centre of its deviation volume (points weighted by area × |deviation|,
    /// over the region and [`CENTRE_RINGS`] rings of same-sign neighbours),
    /// reference frame, metres.
    pub centre_reference_m: [f64; 3],
    /// Deviation of largest magnitude, mm (signed; of the filtered deviations
    /// the defects are found on).
    pub peak_mm: f64,
    pub area_mm2: f64,
    /// +1: material outside the nominal surface (bump); -1: inside (dent).
    pub sign: i8,
    pub points: usize,
    pub decision: DefectDecision,
    /// The region of its peak point, if any.
    pub region: Option<String>,
}

/// Area of each vertex: a third of its triangles' areas, mm².
pub fn vertex_areas_mm2(mesh: &Mesh) -> Vec<f64> {
    let mut a = vec![0.0; mesh.vertices_m.len()];
    for t in &mesh.triangles {
        let [p, q, r] = t.map(|i| mesh.vertices_m[i as usize]);
        let w = (q - p).cross(&(r - p)).norm() * 0.5e6 / 3.0;
        for &i in t {
            a[i as usize] += w;
        }
    }
    a
}

/// Boundary pieces (connected boundary edges) with fewer vertices than this
/// are pinholes of a few missing pixels, not silhouettes or occlusion edges.
pub const PINHOLE_VERTICES: usize = 24;

/// Vertices on the mesh's boundary (edges used by one triangle) and `rings`
/// rings of neighbours inwards: at silhouettes and occlusion edges the
/// scanner's points are least reliable. Pinholes (boundary pieces of fewer than
/// [`PINHOLE_VERTICES`] vertices) get one ring less.
pub fn boundary_band(mesh: &Mesh, rings: usize) -> Vec<bool> {
    let n = mesh.vertices_m.len();
    let mut edges: std::collections::HashMap<(u32, u32), u32> = Default::default();
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut on = vec![false; n];
    for (&(a, b), &c) in &edges {
        if c == 1 {
            on[a as usize] = true;
            on[b as usize] = true;
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                parent[ra as usize] = rb;
            }
        }
    }
    let mut size: std::collections::HashMap<u32, usize> = Default::default();
    for (i, _) in on.iter().enumerate().filter(|(_, &b)| b) {
        *size.entry(find(&mut parent, i as u32)).or_insert(0) += 1;
    }
    let mut band: Vec<bool> = (0..n)
        .map(|i| on[i] && size[&find(&mut parent, i as u32)] >= PINHOLE_VERTICES)
        .collect();
    for ring in 0..rings {
        if rings >= 2 && ring + 1 == rings {
            // Pinholes join before the last ring: the pixels next to a failed
            // one are often wrong too, but not as far in as at a silhouette.
            for i in 0..n {
                band[i] |= on[i];
            }
        }
        let prev = band.clone();
        for &(a, b) in edges.keys() {
            if prev[a as usize] || prev[b as usize] {
                band[a as usize] = true;
                band[b as usize] = true;
            }
        }
    }
    for i in 0..n {
        band[i] |= on[i];
    }
    band
}

/// Rings of same-sign neighbours around a region that its centre is taken over.
pub const CENTRE_RINGS: usize = 3;

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        parent[i as usize] = parent[parent[i as usize] as usize];
        i = parent[i as usize];
    }
    i
}

/// Sizes of defect detection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefectParams {
    /// Regions with less reliable area are ignored, mm².
    pub min_area_mm2: f64,
    /// Out-of-band points this near each other connect (0: mesh edges only), metres.
    pub link_radius_m: f64,
}

/// Connected regions of non-conforming or uncertain points of the same sign
/// whose area of reliable points (`unreliable[i]` false) reaches `min_area_mm2`,
/// largest first: unreliable points (near the scan's boundaries) connect and
/// count in the area, but cannot make a defect alone. Points connect along the
/// mesh's edges and, across pinholes and left-out points, when within
/// `link_radius_m` of each other. `points_reference_m` are the mesh's vertices
/// in the reference frame; `region_of[i]` names point i's region.
pub fn find_defects(
    mesh: &Mesh,
    points_reference_m: &[Point3<f64>],
    dev_mm: &[f64],
    class: &[PointClass],
    region_of: &[Option<String>],
    unreliable: &[bool],
    p: DefectParams,
) -> Vec<Defect> {
    let DefectParams {
        min_area_mm2,
        link_radius_m,
    } = p;
    let n = mesh.vertices_m.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    if link_radius_m > 0.0 {
        let key = |p: &Point3<f64>| [p.x, p.y, p.z].map(|c| (c / link_radius_m).floor() as i64);
        let mut cells: std::collections::HashMap<[i64; 3], Vec<u32>> = Default::default();
        for i in 0..n {
            if class[i].sign() != 0 {
                cells
                    .entry(key(&points_reference_m[i]))
                    .or_default()
                    .push(i as u32);
            }
        }
        let r2 = link_radius_m * link_radius_m;
        for i in 0..n {
            let s = class[i].sign();
            if s == 0 {
                continue;
            }
            let p = points_reference_m[i];
            let k = key(&p);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(v) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                            continue;
                        };
                        for &j in v {
                            if class[j as usize].sign() == s
                                && (points_reference_m[j as usize] - p).norm_squared() <= r2
                            {
                                let (ra, rb) = (find(&mut parent, i as u32), find(&mut parent, j));
                                if ra != rb {
                                    parent[ra as usize] = rb;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let s = class[a as usize].sign();
            if s != 0 && s == class[b as usize].sign() {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                if ra != rb {
                    parent[ra as usize] = rb;
                }
            }
        }
    }
    let area = vertex_areas_mm2(mesh);
    let mut members: std::collections::HashMap<u32, Vec<usize>> = Default::default();
    for (i, c) in class.iter().enumerate().take(n) {
        if c.sign() != 0 {
            members
                .entry(find(&mut parent, i as u32))
                .or_default()
                .push(i);
        }
    }
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
    }
    let mut out: Vec<Defect> = Vec::new();
    for pts in members.into_values() {
        let total: f64 = pts.iter().map(|&i| area[i]).sum();
        let reliable: f64 = pts
            .iter()
            .filter(|&&i| !unreliable[i])
            .map(|&i| area[i])
            .sum();
        if !(reliable >= min_area_mm2 && reliable > 0.0) {
            continue;
        }
        let nonconf: f64 = pts
            .iter()
            .filter(|&&i| !unreliable[i] && matches!(class[i], PointClass::Nonconforming { .. }))
            .map(|&i| area[i])
            .sum();
        let peak = pts
            .iter()
            .copied()
            .max_by(|&a, &b| dev_mm[a].abs().total_cmp(&dev_mm[b].abs()))
            .unwrap_or(pts[0]);
        let sign = class[peak].sign();
        // Centre: the deviation volume of the region and its shoulders
        // (CENTRE_RINGS rings of same-sign neighbours): thresholding alone
        // cuts the region's edge where noise happens to dip, biasing it.
        let mut set: std::collections::HashSet<usize> = pts.iter().copied().collect();
        let mut front = pts.clone();
        for _ in 0..CENTRE_RINGS {
            let mut next = Vec::new();
            for &i in &front {
                for &j in &neighbours[i] {
                    let j = j as usize;
                    if dev_mm[j].is_finite() && dev_mm[j] * f64::from(sign) > 0.0 && set.insert(j) {
                        next.push(j);
                    }
                }
            }
            front = next;
        }
        let (mut c, mut volume) = (Vector3::zeros(), 0.0);
        for &i in &set {
            let w = area[i] * dev_mm[i].abs();
            c += points_reference_m[i].coords * w;
            volume += w;
        }
        out.push(Defect {
            centre_reference_m: (c / volume.max(f64::MIN_POSITIVE)).into(),
            peak_mm: dev_mm[peak],
            area_mm2: total,
            sign,
            points: pts.len(),
            decision: if nonconf >= min_area_mm2 {
                DefectDecision::Fail
            } else {
                DefectDecision::Uncertain
            },
            region: region_of[peak].clone(),
        });
    }
    out.sort_by(|a, b| b.area_mm2.total_cmp(&a.area_mm2));
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    /// A 1 mm grid on z = 0, 41 × 41 points; deviation -0.5 mm within 5 mm (+ rounding) of
    /// (10, 20) mm, +0.3 mm at one isolated point.
    #[test]
    fn a_disc_out_of_tolerance_is_one_defect_of_known_area_and_centre() {
        let m = Mesh::grid(40, 40, |s, t| Point3::new(s * 0.04, t * 0.04, 0.0));
        let dev: Vec<f64> = m
            .vertices_m
            .iter()
            .map(|p| {
                if ((p.x - 0.01).powi(2) + (p.y - 0.02).powi(2)).sqrt() <= 0.005_000_1 {
                    -0.5
                } else if (p - Point3::new(0.03, 0.03, 0.0)).norm() < 1e-9 {
                    0.3
                } else {
                    0.0
                }
            })
            .collect();
        let b = Band::symmetric(0.1);
        let class: Vec<_> = dev
            .iter()
            .map(|&d| classify(d, b, DecisionRule::Simple, 0.0))
            .collect();
        let regions = vec![None; dev.len()];
        let d = find_defects(
            &m,
            &m.vertices_m,
            &dev,
            &class,
            &regions,
            &vec![false; dev.len()],
            DefectParams {
                min_area_mm2: 4.0,
                link_radius_m: 0.0,
            },
        );
        assert_eq!(d.len(), 1, "{d:?}");
        let d = &d[0];
        assert_eq!(
            (d.sign, d.peak_mm, d.decision),
            (-1, -0.5, DefectDecision::Fail)
        );
        // 81 lattice points within 5 mm, 1 mm² each (interior vertices).
        assert_eq!(d.points, 81);
        assert!((d.area_mm2 - 81.0).abs() < 1e-9, "{}", d.area_mm2);
        assert!((d.centre_reference_m[0] - 0.01).abs() < 1e-9);
        assert!((d.centre_reference_m[1] - 0.02).abs() < 1e-9);
        // The isolated point (1 mm²) is below the minimum area.
        let band = boundary_band(&m, 1);
        assert!(band[0] && band[42] && !band[2 * 41 + 2]);
    }

    #[test]
    fn pinholes_get_one_ring_less_than_the_outer_boundary() {
        let mut m = Mesh::grid(40, 40, |s, t| Point3::new(s * 0.04, t * 0.04, 0.0));
        // Remove the two triangles of the quad at (20, 20): a 4-vertex pinhole.
        let q = 2 * (20 * 40 + 20);
        m.triangles.drain(q..q + 2);
        let v = |i: usize, j: usize| j * 41 + i;
        let band = boundary_band(&m, 2);
        // The outer boundary is banded 2 rings deep, the pinhole 1.
        assert!(band[v(2, 20)] && !band[v(3, 20)]);
        assert!(band[v(20, 20)] && band[v(19, 20)] && !band[v(18, 20)]);
        let band = boundary_band(&m, 1);
        assert!(band[v(20, 20)] && !band[v(19, 20)]);
    }
}
