//! Which spec region a point is in, with the regions bound to the reference:
//! boxes as given, face groups grown over the CAD's triangles from their seed,
//! masks as meshes with a distance. A point of a face group is one whose
//! closest CAD triangle is in the group, so the callers pass that triangle
//! (the deviation's query finds it: `deviation::signed_deviations_and_triangles`).
//!
//! ```
//! use inspect::{reference::Reference, region_map::RegionMap, spec::Spec, synthetic::stepped_block};
//! use nalgebra::Point3;
//! let reference = Reference::from_mesh(stepped_block(0.06, 0.04, 0.03, 0.015)).unwrap();
//! let spec = Spec::parse("units: mm\ntolerance: {minus: 0.1, plus: 0.1}\nregions:\n  - {name: upper, faces: {seed: [15, 20, 30]}}\n").unwrap();
//! let map = RegionMap::new(&spec, &reference).unwrap();
//! // The upper top face: the block's 2 triangles at z = 30 mm.
//! assert_eq!(map.group_triangles(0), Some(2));
//! let at = |p: Point3<f64>| map.first(&p, reference.closest(&p, 1.0).map(|c| c.triangle));
//! assert_eq!(at(Point3::new(0.01, 0.01, 0.0301)), Some(0));
//! assert_eq!(at(Point3::new(0.045, 0.01, 0.0151)), None); // the lower top
//! ```

use std::collections::HashMap;

use nalgebra::{Point3, Vector3};

use crate::reference::Reference;
use crate::spec::{RegionShape, Spec};
use crate::{Error, Result};

/// A face group's seed must lie this close to the CAD's surface, metres.
pub const SEED_DISTANCE_M: f64 = 1e-3;

enum Bound {
    Box {
        min_m: [f64; 3],
        max_m: [f64; 3],
    },
    Faces {
        member: Vec<bool>,
        count: usize,
    },
    Mask {
        mask: Box<Reference>,
        distance_m: f64,
    },
}

/// The spec's regions bound to one reference.
pub struct RegionMap {
    bound: Vec<Bound>,
}

/// Triangles of `mesh` adjacent across an edge (vertices matched by position,
/// as STL files repeat them): for each triangle, its neighbours.
fn adjacency(mesh: &scan::scene::Mesh) -> Vec<Vec<u32>> {
    // Positions to canonical ids, quantised to 1 nm.
    let mut ids: HashMap<[i64; 3], u32> = HashMap::new();
    let canon: Vec<u32> = mesh
        .vertices_m
        .iter()
        .map(|v| {
            let k = [v.x, v.y, v.z].map(|c| (c * 1e9).round() as i64);
            let n = ids.len() as u32;
            *ids.entry(k).or_insert(n)
        })
        .collect();
    let mut edges: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (canon[tri[k] as usize], canon[tri[(k + 1) % 3] as usize]);
            edges
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push(t as u32);
        }
    }
    let mut adj = vec![Vec::new(); mesh.triangles.len()];
    for tris in edges.values() {
        for &a in tris {
            for &b in tris {
                if a != b {
                    adj[a as usize].push(b);
                }
            }
        }
    }
    adj
}

impl RegionMap {
    /// Binds `spec`'s regions to `reference`; a face group whose seed is not on
    /// the CAD's surface (within [`SEED_DISTANCE_M`]) is an error naming it.
    pub fn new(spec: &Spec, reference: &Reference) -> Result<RegionMap> {
        let mut adj: Option<Vec<Vec<u32>>> = None;
        let mut bound = Vec::new();
        for (i, r) in spec.regions.iter().enumerate() {
            bound.push(match &r.shape {
                RegionShape::Box { min_m, max_m } => Bound::Box {
                    min_m: *min_m,
                    max_m: *max_m,
                },
                RegionShape::Faces {
                    seed_m,
                    max_angle_deg,
                } => {
                    let seed = Point3::from(*seed_m);
                    let c = reference.closest(&seed, SEED_DISTANCE_M).ok_or_else(|| {
                        Error::invalid(
                            format!("regions[{i}].faces.seed of region `{}`", r.name),
                            format!(
                                "({:.3}, {:.3}, {:.3}) mm is not within {} mm of the reference's surface",
                                seed.x * 1e3,
                                seed.y * 1e3,
                                seed.z * 1e3,
                                SEED_DISTANCE_M * 1e3
                            ),
                        )
                    })?;
                    let adj = adj.get_or_insert_with(|| adjacency(&reference.mesh));
                    let cos = max_angle_deg.to_radians().cos();
                    let n = &reference.normals;
                    let mut member = vec![false; n.len()];
                    let mut stack = vec![c.triangle];
                    member[c.triangle as usize] = true;
                    let mut count = 1;
                    while let Some(t) = stack.pop() {
                        for &o in &adj[t as usize] {
                            let (a, b): (&Vector3<f64>, &Vector3<f64>) = (&n[t as usize], &n[o as usize]);
                            if !member[o as usize] && a.dot(b) >= cos - 1e-12 {
                                member[o as usize] = true;
                                count += 1;
                                stack.push(o);
                            }
                        }
                    }
                    Bound::Faces { member, count }
                }
                RegionShape::Mask {
                    distance_m, mesh, ..
                } => Bound::Mask {
                    mask: Box::new(Reference::from_mesh((**mesh).clone()).map_err(|e| {
                        Error::invalid(format!("regions[{i}].mask of region `{}`", r.name), e.to_string())
                    })?),
                    distance_m: *distance_m,
                },
            });
        }
        Ok(RegionMap { bound })
    }

    /// Triangles in face group `k` (`None`: not a face group).
    pub fn group_triangles(&self, k: usize) -> Option<usize> {
        match self.bound.get(k) {
            Some(Bound::Faces { count, .. }) => Some(*count),
            _ => None,
        }
    }

    /// Whether `p` (reference frame), whose closest CAD triangle is `triangle`,
    /// is in region `k`. A face group holds no point without its triangle.
    pub fn contains(&self, k: usize, p: &Point3<f64>, triangle: Option<u32>) -> bool {
        match &self.bound[k] {
            Bound::Box { min_m, max_m } => (0..3).all(|i| p[i] >= min_m[i] && p[i] <= max_m[i]),
            Bound::Faces { member, .. } => {
                triangle.is_some_and(|t| member.get(t as usize).copied().unwrap_or(false))
            }
            Bound::Mask { mask, distance_m } => mask.closest(p, *distance_m).is_some(),
        }
    }

    /// The first region holding `p`, as the spec's order decides bands.
    pub fn first(&self, p: &Point3<f64>, triangle: Option<u32>) -> Option<usize> {
        (0..self.bound.len()).find(|&k| self.contains(k, p, triangle))
    }

    pub fn len(&self) -> usize {
        self.bound.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bound.is_empty()
    }
}
