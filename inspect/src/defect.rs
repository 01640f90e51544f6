//! Simulated defects for testing: a dent or bump pressed into a mesh (vertices
//! within radius R of a centre displaced along their normals by a smooth
//! profile of depth D; the mesh is refined there first so the profile is
//! resolved), the whole part scaled ([`crate::scale_error`]), a hole capped
//! ([`crate::missing_hole`]) or a flange bent ([`crate::bend`]). The reference
//! stays nominal.

use std::collections::HashMap;

use nalgebra::Point3;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::Triangle;
use scan::scene::Mesh;

use crate::bend::Bend;
use crate::defect_spec::{self, DefectSpec};
use crate::missing_hole::MissingHole;
use crate::scale_error::ScaleError;
use crate::Result;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DefectKind {
    /// Material pushed in (negative deviation).
    Dent,
    /// Material pushed out (positive deviation).
    Bump,
}

/// A dent or bump: `centre_m` on the surface (mesh frame, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimDefect {
    pub kind: DefectKind,
    pub centre_m: Point3<f64>,
    pub radius_m: f64,
    pub depth_m: f64,
}

impl SimDefect {
    /// Parses `dent:centre=x,y,z,radius_mm=R,depth_mm=D` (or `bump:…`; `centre`
    /// in metres in the mesh's frame after --mesh-scale, or `centre_mm=x,y,z`).
    ///
    /// ```
    /// use inspect::defect::{DefectKind, SimDefect};
    /// let d = SimDefect::parse("dent:centre_mm=15,20,30,radius_mm=8,depth_mm=0.5").unwrap();
    /// assert_eq!(d.kind, DefectKind::Dent);
    /// assert!((d.centre_m.x - 0.015).abs() < 1e-15 && (d.depth_m - 0.0005).abs() < 1e-15);
    /// assert!(SimDefect::parse("dent:centre=0,0,0,radius_mm=8").unwrap_err().to_string().contains("depth_mm"));
    /// ```
    pub fn parse(s: &str) -> Result<SimDefect> {
        const SYNTAX: &str = "dent|bump:centre=x,y,z,radius_mm=R,depth_mm=D";
        let (kind, rest) = s
            .split_once(':')
            .ok_or_else(|| defect_spec::error(s, SYNTAX, "no `kind:`".into()))?;
        let kind = match kind.trim() {
            "dent" => DefectKind::Dent,
            "bump" => DefectKind::Bump,
            k => {
                return Err(defect_spec::error(
                    s,
                    SYNTAX,
                    format!("unknown defect kind `{k}` (dent, bump, scale, missing_hole or bend)"),
                ))
            }
        };
        let keys = ["centre", "centre_mm", "radius_mm", "depth_mm"];
        let spec = DefectSpec::fields(s, rest, SYNTAX, &keys);
        let f = spec?;
        Ok(SimDefect {
            kind,
            centre_m: f.required_point("centre")?,
            radius_m: f.positive_mm("radius_mm")?,
            depth_m: f.positive_mm("depth_mm")?,
        })
    }

    /// Displacement along the outward normal at distance `r_m` from the
    /// centre, metres: ∓D (1 − (r/R)²)² inside R, 0 beyond (C¹ at R).
    ///
    /// ```
    /// let d = inspect::defect::SimDefect::parse("dent:centre=0,0,0,radius_mm=10,depth_mm=0.5").unwrap();
    /// assert_eq!(d.displacement_m(0.0), -0.0005);
    /// assert!((d.displacement_m(0.005) + 0.0005 * 0.5625).abs() < 1e-15);
    /// assert_eq!(d.displacement_m(0.011), 0.0);
    /// ```
    pub fn displacement_m(&self, r_m: f64) -> f64 {
        if r_m >= self.radius_m {
            return 0.0;
        }
        let s = 1.0 - (r_m / self.radius_m).powi(2);
        let d = self.depth_m * s * s;
        match self.kind {
            DefectKind::Dent => -d,
            DefectKind::Bump => d,
        }
    }

    /// The mesh with the defect applied: refined until every edge of a
    /// triangle within 1.2 R of the centre is at most R/8 long (conforming
    /// edge splits, no cracks), then displaced.
    pub fn apply(&self, mesh: &Mesh) -> Mesh {
        let mut m = Mesh {
            vertices_m: mesh.vertices_m.clone(),
            triangles: mesh.triangles.clone(),
            uvs: None,
        };
        let target = self.radius_m / 8.0;
        let c = PVec::new(self.centre_m.x, self.centre_m.y, self.centre_m.z);
        for _ in 0..24 {
            let mut split: HashMap<(u32, u32), u32> = HashMap::new();
            for t in &m.triangles {
                let [a, b, cc] = t.map(|i| m.vertices_m[i as usize]);
                let tri = Triangle::new(
                    PVec::new(a.x, a.y, a.z),
                    PVec::new(b.x, b.y, b.z),
                    PVec::new(cc.x, cc.y, cc.z),
                );
                if tri.distance_to_local_point(c, true) > 1.2 * self.radius_m {
                    continue;
                }
                for k in 0..3 {
                    let (i, j) = (t[k], t[(k + 1) % 3]);
                    if (m.vertices_m[i as usize] - m.vertices_m[j as usize]).norm() > target {
                        split.entry((i.min(j), i.max(j))).or_insert(u32::MAX);
                    }
                }
            }
            if split.is_empty() {
                break;
            }
            for (&(i, j), mid) in split.iter_mut() {
                *mid = m.vertices_m.len() as u32;
                let p = nalgebra::center(&m.vertices_m[i as usize], &m.vertices_m[j as usize]);
                m.vertices_m.push(p);
            }
            let mid = |i: u32, j: u32| split.get(&(i.min(j), i.max(j))).copied();
            let mut tris = Vec::with_capacity(m.triangles.len() * 2);
            for t in &m.triangles {
                let mids = [0, 1, 2].map(|k| mid(t[k], t[(k + 1) % 3]));
                match mids.iter().filter(|x| x.is_some()).count() {
                    0 => tris.push(*t),
                    1 => {
                        // Rotate so edge 0 (a→b) is split.
                        let k = mids.iter().position(|x| x.is_some()).unwrap_or(0);
                        let (a, b, cc) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                        let mm = mids[k].unwrap_or(a);
                        tris.push([a, mm, cc]);
                        tris.push([mm, b, cc]);
                    }
                    2 => {
                        // Rotate so edge 2 (c→a) is the unsplit one.
                        let k = (mids.iter().position(|x| x.is_none()).unwrap_or(2) + 1) % 3;
                        let (a, b, cc) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                        let m1 = mids[k].unwrap_or(a);
                        let m2 = mids[(k + 1) % 3].unwrap_or(b);
                        tris.push([m1, b, m2]);
                        tris.push([a, m1, m2]);
                        tris.push([a, m2, cc]);
                    }
                    _ => {
                        let (a, b, cc) = (t[0], t[1], t[2]);
                        let [mab, mbc, mca] = mids.map(|x| x.unwrap_or(a));
                        tris.extend([
                            [a, mab, mca],
                            [mab, b, mbc],
                            [mca, mbc, cc],
                            [mab, mbc, mca],
                        ]);
                    }
                }
            }
            m.triangles = tris;
        }
        let normals = m.vertex_normals();
        for (v, n) in m.vertices_m.iter_mut().zip(&normals) {
            let d = self.displacement_m((*v - self.centre_m).norm());
            if d != 0.0 {
                *v += n * d;
            }
        }
        m
    }
}

/// Any simulated defect `--defect` takes: a local dent or bump, a scale
/// error, a missing hole or a bent flange.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Defect {
    Local(SimDefect),
    Scale(ScaleError),
    MissingHole(MissingHole),
    Bend(Bend),
}

impl Defect {
    /// `dent|bump:…` ([`SimDefect::parse`]), `scale:…` ([`ScaleError::parse`]),
    /// `missing_hole:…` ([`MissingHole::parse`]) or `bend:…` ([`Bend::parse`]).
    ///
    /// ```
    /// use inspect::defect::Defect;
    /// assert!(matches!(Defect::parse("scale:percent=-0.5").unwrap(), Defect::Scale(_)));
    /// assert!(matches!(
    ///     Defect::parse("bump:centre=0,0,0,radius_mm=5,depth_mm=0.1").unwrap(),
    ///     Defect::Local(_)
    /// ));
    /// assert!(Defect::parse("crack:width_mm=1").unwrap_err().to_string().contains("unknown defect kind `crack`"));
    /// ```
    pub fn parse(s: &str) -> Result<Defect> {
        let t = s.trim_start();
        if t.starts_with("scale:") {
            ScaleError::parse(t).map(Defect::Scale)
        } else if t.starts_with("missing_hole:") {
            MissingHole::parse(t).map(Defect::MissingHole)
        } else if t.starts_with("bend:") {
            Bend::parse(t).map(Defect::Bend)
        } else {
            SimDefect::parse(s).map(Defect::Local)
        }
    }

    /// The mesh with the defect applied.
    pub fn apply(&self, mesh: &Mesh) -> Mesh {
        match self {
            Defect::Local(d) => d.apply(mesh),
            Defect::Scale(d) => d.apply(mesh),
            Defect::MissingHole(d) => d.apply(mesh),
            Defect::Bend(d) => d.apply(mesh),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::reference::Reference;
    use crate::synthetic::box_mesh;

    #[test]
    fn a_dent_on_a_box_face_has_the_profile_by_construction() {
        let nominal = box_mesh([0.06, 0.04, 0.02]);
        let d = SimDefect::parse("dent:centre=0.025,0.018,0.02,radius_mm=8,depth_mm=0.5").unwrap();
        let dented = d.apply(&nominal);
        assert!(
            dented.triangles.len() > 200,
            "refined: {}",
            dented.triangles.len()
        );
        let r = Reference::from_mesh(nominal).unwrap();
        let mut deepest: f64 = 0.0;
        for v in &dented.vertices_m {
            let s = r.closest(v, 1.0).unwrap().signed_m;
            // Flat face: the signed distance is the profile at the vertex's
            // (undisplaced) distance from the centre.
            let flat = Point3::new(v.x, v.y, 0.02);
            let want = if (v.z - 0.02).abs() < 0.001 {
                d.displacement_m((flat - d.centre_m).norm())
            } else {
                0.0
            };
            assert!((s - want).abs() < 1e-12, "{v} {s} {want}");
            deepest = deepest.min(s);
        }
        // A vertex within R/8 of the centre: the profile there is at least
        // (1 - 1/64)² of D.
        assert!(
            deepest < -0.0005 * (1.0 - 1.0 / 64.0f64).powi(2),
            "{deepest}"
        );
        // Conforming: every edge is used by exactly two triangles, opposite ways.
        let mut edges = std::collections::HashMap::new();
        for t in &dented.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        assert!(edges
            .iter()
            .all(|(&(a, b), &c)| c == 1 && edges.get(&(b, a)) == Some(&1)));
    }
}
