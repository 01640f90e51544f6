//! Indexed triangle meshes (metres) with optional per-vertex UVs.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::{Error, Result};

/// A triangle mesh. Triangles are counter-clockwise seen from outside.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices_m: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex texture coordinates in [0, 1]², when the mesh has them.
    pub uvs: Option<Vec<[f64; 2]>>,
}

impl Mesh {
    /// Checks that the mesh is non-empty, finite and indexes only its vertices.
    pub fn validate(&self, what: &str) -> Result<()> {
        if self.triangles.is_empty() || self.vertices_m.is_empty() {
            return Err(Error::invalid(what, "mesh has no triangles"));
        }
        if let Some(i) = self
            .vertices_m
            .iter()
            .position(|v| !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite()))
        {
            return Err(Error::invalid(what, format!("vertex {i} is not finite")));
        }
        let n = self.vertices_m.len() as u32;
        if let Some(i) = self
            .triangles
            .iter()
            .position(|t| t.iter().any(|&k| k >= n))
        {
            return Err(Error::invalid(
                what,
                format!("triangle {i} indexes a vertex beyond the {n} vertices"),
            ));
        }
        if let Some(uv) = &self.uvs {
            if uv.len() != self.vertices_m.len() {
                return Err(Error::invalid(what, "UV count differs from vertex count"));
            }
        }
        Ok(())
    }

    /// The mesh with every vertex mapped by `iso`.
    pub fn transformed(&self, iso: &Isometry3<f64>) -> Mesh {
        Mesh {
            vertices_m: self
                .vertices_m
                .iter()
                .map(|v| iso.transform_point(v))
                .collect(),
            triangles: self.triangles.clone(),
            uvs: self.uvs.clone(),
        }
    }

    /// Axis-aligned bounds `(min, max)`; `None` for an empty mesh.
    /// Unit normals of the vertices, area-weighted over their triangles (which
    /// face outward when wound counter-clockwise); zero where a vertex has no
    /// triangle or its triangles are degenerate or not finite.
    ///
    /// ```
    /// use nalgebra::{Point3, Vector3};
    /// let m = scan::scene::Mesh {
    ///     vertices_m: vec![
    ///         Point3::new(0.0, 0.0, 0.0),
    ///         Point3::new(1.0, 0.0, 0.0),
    ///         Point3::new(0.0, 1.0, 0.0),
    ///         Point3::new(5.0, 5.0, 5.0),
    ///     ],
    ///     triangles: vec![[0, 1, 2]],
    ///     uvs: None,
    /// };
    /// let n = m.vertex_normals();
    /// assert_eq!(n[0], Vector3::z());
    /// assert_eq!(n[3], Vector3::zeros()); // in no triangle
    /// ```
    pub fn vertex_normals(&self) -> Vec<Vector3<f64>> {
        let mut n = vec![Vector3::zeros(); self.vertices_m.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices_m[i as usize]);
            let f = (b - a).cross(&(c - a));
            if f.iter().all(|v| v.is_finite()) {
                for &i in t {
                    n[i as usize] += f;
                }
            }
        }
        n.iter()
            .map(|v| v.try_normalize(0.0).unwrap_or_default())
            .collect()
    }

    pub fn bounds(&self) -> Option<(Point3<f64>, Point3<f64>)> {
        let first = *self.vertices_m.first()?;
        Some(
            self.vertices_m
                .iter()
                .fold((first, first), |(lo, hi), v| (lo.inf(v), hi.sup(v))),
        )
    }

    /// Total surface area, square metres.
    pub fn area_m2(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices_m[i as usize]);
                (b - a).cross(&(c - a)).norm() * 0.5
            })
            .sum()
    }

    /// Appends another mesh.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.vertices_m.len() as u32;
        self.vertices_m.extend_from_slice(&other.vertices_m);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
        self.uvs = match (self.uvs.take(), &other.uvs) {
            (Some(mut a), Some(b)) => {
                a.extend_from_slice(b);
                Some(a)
            }
            _ => None,
        };
    }

    /// A regular grid mesh over `(s, t) ∈ [0,1]²` with `ns × nt` quads, vertex
    /// positions from `f`. UVs are `(s, t)`.
    pub fn grid(ns: usize, nt: usize, f: impl Fn(f64, f64) -> Point3<f64>) -> Mesh {
        let mut m = Mesh {
            uvs: Some(Vec::new()),
            ..Default::default()
        };
        for j in 0..=nt {
            for i in 0..=ns {
                let (s, t) = (i as f64 / ns as f64, j as f64 / nt as f64);
                m.vertices_m.push(f(s, t));
                if let Some(uv) = m.uvs.as_mut() {
                    uv.push([s, t]);
                }
            }
        }
        let idx = |i: usize, j: usize| (j * (ns + 1) + i) as u32;
        for j in 0..nt {
            for i in 0..ns {
                let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
                m.triangles.push([a, b, c]);
                m.triangles.push([a, c, d]);
            }
        }
        m
    }

    /// Drops triangles with (near) zero area, e.g. at the poles of a sphere grid.
    pub fn without_degenerate(mut self) -> Mesh {
        let v = &self.vertices_m;
        self.triangles.retain(|t| {
            let [a, b, c] = t.map(|i| v[i as usize]);
            (b - a).cross(&(c - a)).norm() > 1e-14
        });
        self
    }
}
