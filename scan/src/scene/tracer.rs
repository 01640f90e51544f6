//! Ray casting and closest-point queries on a mesh through parry's BVH.

use nalgebra::{Point3, Unit, Vector3};
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::{PointQuery, Ray, RayCast};
use parry3d_f64::shape::TriMesh;

use super::Mesh;
use crate::{Error, Result};

/// A ray hit.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray, metres.
    pub t_m: f64,
    pub point: Point3<f64>,
    /// Unit geometric normal, turned to face the ray origin.
    pub normal: Vector3<f64>,
    pub triangle: u32,
}

/// A mesh prepared for queries.
pub struct Tracer {
    shape: TriMesh,
}

fn pv(p: &Point3<f64>) -> PVec {
    PVec::new(p.x, p.y, p.z)
}

impl Tracer {
    pub fn new(mesh: &Mesh) -> Result<Tracer> {
        mesh.validate("mesh")?;
        let shape = TriMesh::new(
            mesh.vertices_m.iter().map(pv).collect(),
            mesh.triangles.clone(),
        )
        .map_err(|e| Error::invalid("mesh", format!("{e:?}")))?;
        Ok(Tracer { shape })
    }

    /// First hit along the ray within `max_t_m`.
    pub fn cast(
        &self,
        origin: &Point3<f64>,
        dir: &Unit<Vector3<f64>>,
        max_t_m: f64,
    ) -> Option<Hit> {
        let ray = Ray::new(pv(origin), PVec::new(dir.x, dir.y, dir.z));
        let hit = self
            .shape
            .cast_local_ray_and_get_normal(&ray, max_t_m, false)?;
        let mut n = Vector3::new(hit.normal.x, hit.normal.y, hit.normal.z);
        if n.dot(dir) > 0.0 {
            n = -n;
        }
        Some(Hit {
            t_m: hit.time_of_impact,
            point: origin + dir.into_inner() * hit.time_of_impact,
            normal: n,
            triangle: hit.subshape,
        })
    }

    /// True when the segment from `from` to `to` is blocked before `to`
    /// (with a relative tolerance for the surface `to` lies on).
    pub fn occluded(&self, from: &Point3<f64>, to: &Point3<f64>) -> bool {
        let d = to - from;
        let len = d.norm();
        if len <= 0.0 {
            return false;
        }
        let ray = Ray::new(pv(from), PVec::new(d.x / len, d.y / len, d.z / len));
        let eps = 1e-6 + 1e-6 * len;
        self.shape.intersects_local_ray(&ray, len - eps)
    }

    /// Unsigned distance from `p` to the mesh surface, metres.
    pub fn distance_m(&self, p: &Point3<f64>) -> f64 {
        let proj = self.shape.project_local_point(pv(p), false);
        let q = proj.point;
        ((q.x - p.x).powi(2) + (q.y - p.y).powi(2) + (q.z - p.z).powi(2)).sqrt()
    }
}
