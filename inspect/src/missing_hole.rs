//! A simulated missing hole: the bore capped flush with its entry face, as a
//! part whose hole was never drilled looks from the scanner's side
//! (`missing_hole:centre_mm=x,y,z,diameter_mm=D[,axis=ax,ay,az]`). The
//! reference stays nominal, with its hole.
//!
//! ```
//! use inspect::missing_hole::MissingHole;
//! let h = MissingHole::parse("missing_hole:centre_mm=30,20,5,diameter_mm=10").unwrap();
//! let plate = inspect::synthetic::plate_with_hole(0.06, 0.04, 0.005, 0.01, 64);
//! let capped = h.apply(&plate);
//! // The cap: a disc a little wider than the bore, in the face plane z = 5 mm.
//! assert_eq!(capped.triangles.len(), plate.triangles.len() + 64);
//! assert!(capped.vertices_m[plate.vertices_m.len()..].iter().all(|p| (p.z - 0.005).abs() < 1e-15));
//! assert!(MissingHole::parse("missing_hole:centre_mm=30,20,5").unwrap_err().to_string().contains("diameter_mm"));
//! ```

use nalgebra::{Point3, Vector3};
use scan::scene::Mesh;

use crate::defect_spec::DefectSpec;
use crate::Result;

/// The cap's sides.
pub const CAP_SEGMENTS: usize = 64;

/// The cap's radius over the bore's: it covers a polygonal bore and the
/// face's ring around it.
pub const CAP_OVERSIZE: f64 = 1.02;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissingHole {
    /// On the hole's axis in its entry face (mesh frame, metres).
    pub centre_m: Point3<f64>,
    /// Out of the material, towards the scanner (unit).
    pub axis: Vector3<f64>,
    pub diameter_m: f64,
}

impl MissingHole {
    /// Parses `missing_hole:centre=x,y,z|centre_mm=x,y,z,diameter_mm=D` with an
    /// optional `axis=ax,ay,az` (default +z).
    pub fn parse(s: &str) -> Result<MissingHole> {
        let f = DefectSpec::parse(
            s,
            "missing_hole",
            "missing_hole:centre_mm=x,y,z,diameter_mm=D[,axis=ax,ay,az]",
            &["centre", "centre_mm", "diameter_mm", "axis"],
        )?;
        let centre_m = f.required_point("centre")?;
        let diameter_m = f.positive_mm("diameter_mm")?;
        let axis = match f.vector("axis")? {
            None => Vector3::z(),
            Some(a) => a
                .try_normalize(1e-12)
                .ok_or_else(|| f.error("`axis` is zero"))?,
        };
        Ok(MissingHole {
            centre_m,
            axis,
            diameter_m,
        })
    }

    /// The mesh with the cap added (a fan of [`CAP_SEGMENTS`] triangles facing
    /// along the axis).
    pub fn apply(&self, mesh: &Mesh) -> Mesh {
        let mut m = Mesh {
            vertices_m: mesh.vertices_m.clone(),
            triangles: mesh.triangles.clone(),
            uvs: None,
        };
        let (e1, e2) = crate::basis::plane_basis(&self.axis);
        let r = 0.5 * self.diameter_m * CAP_OVERSIZE;
        let centre = m.vertices_m.len() as u32;
        m.vertices_m.push(self.centre_m);
        for k in 0..CAP_SEGMENTS {
            let t = k as f64 / CAP_SEGMENTS as f64 * std::f64::consts::TAU;
            m.vertices_m
                .push(self.centre_m + (e1 * t.cos() + e2 * t.sin()) * r);
        }
        let n = CAP_SEGMENTS as u32;
        for k in 0..n {
            // e1 × e2 = axis: counter-clockwise about the axis faces along it.
            m.triangles
                .push([centre, centre + 1 + k, centre + 1 + (k + 1) % n]);
        }
        m
    }
}
