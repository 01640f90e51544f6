//! A simulated bent flange: every vertex on one side of a hinge rotated about
//! the hinge line, as a flange bent past its angle
//! (`bend:hinge_mm=x,y,z,axis=ax,ay,az,side=sx,sy,sz,angle_deg=A`). The
//! vertices moved are those with `(v − hinge) · side > 0`; the rotation is
//! right-handed about `axis`. The reference stays nominal.
//!
//! ```
//! use inspect::bend::Bend;
//! // The bracket's flange (x ∈ [0, 3] mm, rising to z = 30 mm) bent 1° about
//! // the line through its root's inner corner (3, ·, 3) mm along y.
//! let b = Bend::parse("bend:hinge_mm=3,0,3,axis=0,1,0,side=0,0,1,angle_deg=1").unwrap();
//! let m = inspect::synthetic::bracket(0.06, 0.04, 0.003, 0.03);
//! let bent = b.apply(&m);
//! // The inner top corner (3, 0, 30) mm turns 1° about the hinge: 27 mm × sin 1° in x.
//! let moved = bent.vertices_m[4];
//! assert!((moved.x - (0.003 + 0.027 * 1f64.to_radians().sin())).abs() < 1e-12, "{moved}");
//! // The base does not move.
//! assert_eq!(bent.vertices_m[1], m.vertices_m[1]);
//! ```

use nalgebra::{Point3, Rotation3, Unit, Vector3};
use scan::scene::Mesh;

use crate::defect_spec::DefectSpec;
use crate::Result;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bend {
    /// A point on the hinge line (mesh frame, metres).
    pub hinge_m: Point3<f64>,
    pub axis: Unit<Vector3<f64>>,
    /// The side of the hinge that moves (unit, normal to the axis).
    pub side: Unit<Vector3<f64>>,
    pub angle_rad: f64,
}

impl Bend {
    /// Parses `bend:hinge=x,y,z|hinge_mm=x,y,z,axis=…,side=…,angle_deg=A`,
    /// A in [−45°, 45°] and not 0; `side` not along `axis`.
    pub fn parse(s: &str) -> Result<Bend> {
        let f = DefectSpec::parse(
            s,
            "bend",
            "bend:hinge_mm=x,y,z,axis=ax,ay,az,side=sx,sy,sz,angle_deg=A",
            &["hinge", "hinge_mm", "axis", "side", "angle_deg"],
        )?;
        let hinge_m = f.required_point("hinge")?;
        let axis = Unit::try_new(f.required_vector("axis")?, 1e-12)
            .ok_or_else(|| f.error("`axis` is zero"))?;
        let side = f.required_vector("side")?;
        let side = Unit::try_new(side - axis.into_inner() * axis.dot(&side), 1e-9)
            .ok_or_else(|| f.error("`side` is zero or along `axis`"))?;
        let angle_deg = match f.get("angle_deg") {
            Some([a]) if *a != 0.0 && a.abs() <= 45.0 => *a,
            Some(_) => return Err(f.error("`angle_deg` needs one number in [-45, 45], not 0")),
            None => return Err(f.error("missing `angle_deg`")),
        };
        Ok(Bend {
            hinge_m,
            axis,
            side,
            angle_rad: angle_deg.to_radians(),
        })
    }

    /// The mesh with the side's vertices rotated (triangles kept; a triangle
    /// across the hinge stretches, so put vertices on the hinge line).
    pub fn apply(&self, mesh: &Mesh) -> Mesh {
        let rot = Rotation3::from_axis_angle(&self.axis, self.angle_rad);
        // A vertex closer to the hinge plane than this stays (on the hinge).
        let eps = 1e-9;
        Mesh {
            vertices_m: mesh
                .vertices_m
                .iter()
                .map(|v| {
                    if (v - self.hinge_m).dot(&self.side) > eps {
                        self.hinge_m + rot * (v - self.hinge_m)
                    } else {
                        *v
                    }
                })
                .collect(),
            ..mesh.clone()
        }
    }
}
