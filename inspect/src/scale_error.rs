//! A simulated scale error: the whole part larger or smaller than nominal about
//! a centre, as shrinkage leaves a moulded or cast part
//! (`scale:percent=P[,centre=x,y,z | centre_mm=x,y,z]`). The reference stays
//! nominal.
//!
//! ```
//! use inspect::scale_error::ScaleError;
//! let s = ScaleError::parse("scale:percent=-2,centre_mm=0,0,0").unwrap();
//! assert_eq!(s.factor(), 0.98);
//! let m = inspect::synthetic::box_mesh([0.06, 0.04, 0.02]);
//! let shrunk = s.apply(&m);
//! // Every vertex moves to 0.98 of its distance from the centre.
//! for (a, b) in m.vertices_m.iter().zip(&shrunk.vertices_m) {
//!     assert!((b.coords - 0.98 * a.coords).norm() < 1e-15);
//! }
//! ```

use nalgebra::Point3;
use scan::scene::Mesh;

use crate::defect_spec::DefectSpec;
use crate::Result;

/// A uniform scale of `1 + percent / 100` about `centre_m` (mesh frame, metres;
/// `None`: the centre of the mesh's bounding box).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleError {
    pub percent: f64,
    pub centre_m: Option<Point3<f64>>,
}

impl ScaleError {
    /// Parses `scale:percent=P` with an optional `centre=x,y,z` (metres) or
    /// `centre_mm=x,y,z`; P in (−50, 50) and not 0.
    pub fn parse(s: &str) -> Result<ScaleError> {
        let f = DefectSpec::parse(
            s,
            "scale",
            "scale:percent=P[,centre=x,y,z|centre_mm=x,y,z]",
            &["percent", "centre", "centre_mm"],
        )?;
        let percent = match f.get("percent") {
            Some([p]) if p.abs() < 50.0 && *p != 0.0 => *p,
            Some(_) => return Err(f.error("`percent` needs one number in (-50, 50), not 0")),
            None => return Err(f.error("missing `percent`")),
        };
        let centre_m = f.point("centre")?;
        Ok(ScaleError { percent, centre_m })
    }

    /// The scale factor, `1 + percent / 100`.
    pub fn factor(&self) -> f64 {
        1.0 + self.percent / 100.0
    }

    /// The mesh scaled about the centre (triangles and texture coordinates kept).
    pub fn apply(&self, mesh: &Mesh) -> Mesh {
        let centre = self.centre_m.unwrap_or_else(|| bounding_box_centre(mesh));
        let k = self.factor();
        Mesh {
            vertices_m: mesh
                .vertices_m
                .iter()
                .map(|p| centre + (p - centre) * k)
                .collect(),
            ..mesh.clone()
        }
    }
}

fn bounding_box_centre(mesh: &Mesh) -> Point3<f64> {
    mesh.bounds()
        .map_or(Point3::origin(), |(lo, hi)| nalgebra::center(&lo, &hi))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn the_default_centre_is_the_bounding_boxs_and_stays_put() {
        // A box from (0, 0, 0) to (60, 40, 20) mm: centre (30, 20, 10) mm.
        let m = crate::synthetic::box_mesh([0.06, 0.04, 0.02]);
        let s = ScaleError::parse("scale:percent=1").unwrap();
        assert_eq!(s.centre_m, None);
        let grown = s.apply(&m);
        let c = bounding_box_centre(&m);
        assert!((bounding_box_centre(&grown) - c).norm() < 1e-15);
        for (a, b) in m.vertices_m.iter().zip(&grown.vertices_m) {
            assert!(((b - c) - 1.01 * (a - c)).norm() < 1e-15);
        }
        assert_eq!(grown.triangles, m.triangles);
    }

    #[test]
    fn bad_scale_specs_name_their_fault() {
        for (spec, says) in [
            ("scale:percent=0", "not 0"),
            ("scale:percent=60", "(-50, 50)"),
            ("scale:centre_mm=1,2,3", "missing `percent`"),
            (
                "scale:percent=1,centre_mm=1,2",
                "centre needs 3 numbers, got 2",
            ),
            (
                "scale:percent=1,centre=0,0,0,centre_mm=0,0,0",
                "at most one of",
            ),
            ("scale:percent=1,factor=2", "unknown key `factor`"),
            ("scale:percent=NaN", "not finite"),
        ] {
            let e = ScaleError::parse(spec).unwrap_err().to_string();
            assert!(e.contains(says), "{spec}: {e}");
        }
    }
}
