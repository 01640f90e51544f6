//! Virtual artefacts of the VDI/VDE 2634-2 acceptance test and where they stand in
//! the measuring volume: a sphere, a ball bar (two spheres) and a plane, as meshes
//! with their true geometry (the simulator knows it exactly).
//!
//! Sizes, and why (our sources are secondary: the DTU study used 25 mm spheres and
//! a 199 mm dumbbell; "sphere diameter 0.1–0.2 × L0" is recalled, not read):
//!
//! | artefact | size | why |
//! |---|---|---|
//! | sphere | Ø 60 mm | 0.2 × L0 for L0 ≈ 300 mm, the measuring volume's diagonal scale; ~190 px across at full size |
//! | ball bar | two Ø 30 mm spheres, 200 mm apart | ≥ 2/3 of the volume's 300 mm side; 30 mm keeps ~100 px per ball at full size |
//! | plane | 200 × 150 mm | about 2/3 of the field of view in each direction at 0.7 m |
//!
//! Spheres are icospheres with every vertex on the nominal sphere; at
//! [`ICOSPHERE_SUBDIVISIONS`] the facets lie at most 0.54 µm inside it for Ø 60 mm
//! and 0.27 µm for Ø 30 mm (tested), far below the figures measured. Everything is matte with a uniform albedo. The ball
//! bar has no rod (virtual spheres need none; a rod would only shadow them).
//!
//! ```
//! use scan::scene::artefacts::{Artefact, Truth};
//! let a = Artefact::BallBar;
//! assert_eq!(a.positions(true).len(), 7);
//! let Truth::BallBar { centres_m, .. } = a.truth() else { unreachable!() };
//! assert!(((centres_m[1] - centres_m[0]).norm() - 0.200).abs() < 1e-12);
//! ```

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, Unit, Vector3};
use serde::Serialize;

use super::{Material, Mesh, Pattern, Pose, Scene};

/// Diameter of the sphere for PF and PS, metres.
pub const SPHERE_DIAMETER_M: f64 = 0.060;
/// Diameter of each ball-bar sphere, metres.
pub const BALL_BAR_SPHERE_DIAMETER_M: f64 = 0.030;
/// Centre distance of the ball bar, metres.
pub const BALL_BAR_LENGTH_M: f64 = 0.200;
/// Plane size (width × height), metres.
pub const PLANE_SIZE_M: (f64, f64) = (0.200, 0.150);
/// Icosphere subdivisions (20 · 4^7 = 327,680 triangles per sphere).
pub const ICOSPHERE_SUBDIVISIONS: u32 = 7;

/// An artefact of the acceptance test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Artefact {
    /// One sphere: PF, PS.
    Sphere,
    /// Two spheres at a known distance: SD.
    BallBar,
    /// A flat plate: F.
    Plane,
}

/// The true geometry of an artefact, metres, in some frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Truth {
    Sphere {
        centre_m: Point3<f64>,
        diameter_m: f64,
    },
    BallBar {
        centres_m: [Point3<f64>; 2],
        diameter_m: f64,
        length_m: f64,
    },
    Plane {
        point_m: Point3<f64>,
        normal: Unit<Vector3<f64>>,
    },
}

impl Truth {
    /// The same geometry mapped by `iso` (e.g. object → rig → left camera).
    pub fn transformed(&self, iso: &Isometry3<f64>) -> Truth {
        match *self {
            Truth::Sphere {
                centre_m,
                diameter_m,
            } => Truth::Sphere {
                centre_m: iso.transform_point(&centre_m),
                diameter_m,
            },
            Truth::BallBar {
                centres_m,
                diameter_m,
                length_m,
            } => Truth::BallBar {
                centres_m: centres_m.map(|c| iso.transform_point(&c)),
                diameter_m,
                length_m,
            },
            Truth::Plane { point_m, normal } => Truth::Plane {
                point_m: iso.transform_point(&point_m),
                normal: Unit::new_normalize(iso.transform_vector(&normal)),
            },
        }
    }
}

impl Artefact {
    pub const ALL: [Artefact; 3] = [Artefact::Sphere, Artefact::BallBar, Artefact::Plane];

    pub fn name(self) -> &'static str {
        match self {
            Artefact::Sphere => "sphere",
            Artefact::BallBar => "ballbar",
            Artefact::Plane => "plane",
        }
    }

    pub fn from_name(s: &str) -> Option<Artefact> {
        Artefact::ALL.into_iter().find(|a| a.name() == s)
    }

    /// The true geometry in the object frame.
    pub fn truth(self) -> Truth {
        match self {
            Artefact::Sphere => Truth::Sphere {
                centre_m: Point3::origin(),
                diameter_m: SPHERE_DIAMETER_M,
            },
            Artefact::BallBar => Truth::BallBar {
                centres_m: [-0.5, 0.5].map(|s| Point3::new(s * BALL_BAR_LENGTH_M, 0.0, 0.0)),
                diameter_m: BALL_BAR_SPHERE_DIAMETER_M,
                length_m: BALL_BAR_LENGTH_M,
            },
            Artefact::Plane => Truth::Plane {
                point_m: Point3::origin(),
                normal: -Vector3::z_axis(),
            },
        }
    }

    /// The mesh in the object frame.
    pub fn mesh(self) -> Mesh {
        match self.truth() {
            Truth::Sphere {
                centre_m,
                diameter_m,
            } => icosphere(centre_m, diameter_m / 2.0, ICOSPHERE_SUBDIVISIONS),
            Truth::BallBar {
                centres_m,
                diameter_m,
                ..
            } => {
                let mut m = icosphere(centres_m[0], diameter_m / 2.0, ICOSPHERE_SUBDIVISIONS);
                m.append(&icosphere(
                    centres_m[1],
                    diameter_m / 2.0,
                    ICOSPHERE_SUBDIVISIONS,
                ));
                m
            }
            // In the object z = 0 plane, facing −z (towards the rig), as the built-in plane.
            Truth::Plane { .. } => {
                let (w, h) = PLANE_SIZE_M;
                Mesh::grid(80, 60, |s, t| {
                    Point3::new((s - 0.5) * w, (t - 0.5) * h, 0.0)
                })
            }
        }
    }

    /// The artefact at `pose`: matte, uniform albedo.
    pub fn scene(self, pose: Pose, seed: u64) -> Scene {
        Scene {
            name: self.name().to_string(),
            mesh_object: self.mesh(),
            material: Material::matte(Pattern::Uniform, seed),
            pose,
        }
    }

    /// Positions in the measuring volume (~300 mm around 0.7 m), rig frame. `full`:
    /// the guideline's counts (sphere 10, ball bar 7, plane 6); otherwise 2 each
    /// (the first two of the full list, for a quick run).
    pub fn positions(self, full: bool) -> Vec<Pose> {
        let pose = |x_m, y_m, z_m, yaw_deg, pitch_deg, roll_deg| Pose {
            x_m,
            y_m,
            z_m,
            yaw_deg,
            pitch_deg,
            roll_deg,
        };
        let all: Vec<Pose> = match self {
            // The centre, the farthest corner first (the worst depth), then the other
            // corners of a 180 × 140 × 160 mm box and one off-axis at mid depth.
            Artefact::Sphere => {
                let mut v = vec![pose(0.0, 0.0, 0.70, 0.0, 0.0, 0.0)];
                for z in [0.78, 0.62] {
                    for (x, y) in [(0.09, 0.07), (-0.09, 0.07), (0.09, -0.07), (-0.09, -0.07)] {
                        v.push(pose(x, y, z, 0.0, 0.0, 0.0));
                    }
                }
                v.push(pose(0.09, 0.0, 0.70, 0.0, 0.0, 0.0));
                v
            }
            // Centred at 0.7 m: the bar's axis (object x) along the four space
            // diagonals (roll ±35.26° then yaw ±45° gives (±1, ±1, ±1)/√3), then along
            // x, along y, and in the x–z plane at 45°.
            Artefact::BallBar => {
                let r = (1.0f64 / 3f64.sqrt()).asin().to_degrees();
                let mut v = vec![pose(0.0, 0.0, 0.7, -45.0, 0.0, r)];
                v.push(pose(0.0, 0.0, 0.7, 0.0, 0.0, 0.0));
                v.push(pose(0.0, 0.0, 0.7, -45.0, 0.0, -r));
                v.push(pose(0.0, 0.0, 0.7, 45.0, 0.0, r));
                v.push(pose(0.0, 0.0, 0.7, 45.0, 0.0, -r));
                v.push(pose(0.0, 0.0, 0.7, 0.0, 0.0, 90.0));
                v.push(pose(0.0, 0.0, 0.7, -45.0, 0.0, 0.0));
                v
            }
            // Facing the rig at the middle, front and back of the volume, then turned
            // ±30° about y (across the epipolar lines) and 30° about x.
            Artefact::Plane => vec![
                pose(0.0, 0.0, 0.70, 0.0, 0.0, 0.0),
                pose(0.0, 0.0, 0.70, 30.0, 0.0, 0.0),
                pose(0.0, 0.0, 0.63, 0.0, 0.0, 0.0),
                pose(0.0, 0.0, 0.77, 0.0, 0.0, 0.0),
                pose(0.0, 0.0, 0.70, -30.0, 0.0, 0.0),
                pose(0.0, 0.0, 0.70, 0.0, 30.0, 0.0),
            ],
        };
        if full {
            all
        } else {
            all.into_iter().take(2).collect()
        }
    }
}

/// A geodesic sphere: an icosahedron subdivided `subdivisions` times, every vertex
/// on the sphere of `radius_m` about `centre_m`, triangles counter-clockwise seen
/// from outside.
pub fn icosphere(centre_m: Point3<f64>, radius_m: f64, subdivisions: u32) -> Mesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut dirs: Vec<Vector3<f64>> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|v| Vector3::from(*v).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, dirs: &mut Vec<Vector3<f64>>| {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                dirs.push((dirs[a as usize] + dirs[b as usize]).normalize());
                (dirs.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for [a, b, c] in tris {
            let ab = midpoint(a, b, &mut dirs);
            let bc = midpoint(b, c, &mut dirs);
            let ca = midpoint(c, a, &mut dirs);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    Mesh {
        vertices_m: dirs.iter().map(|d| centre_m + d * radius_m).collect(),
        triangles: tris,
        uvs: None,
    }
}

/// The largest depth of a facet of `mesh` inside the sphere of `radius_m` about
/// `centre_m`: radius minus the distance from the centre to the nearest triangle
/// plane, over the triangles (the faceting error of an icosphere).
pub fn max_facet_depth_m(mesh: &Mesh, centre_m: Point3<f64>, radius_m: f64) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.vertices_m[i as usize]);
            let n = (b - a).cross(&(c - a)).normalize();
            radius_m - (a - centre_m).dot(&n).abs()
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn icosphere_is_closed_outward_and_on_the_sphere() {
        let c = Point3::new(0.1, 0.0, 0.7);
        let m = icosphere(c, 0.03, 3);
        m.validate("icosphere").unwrap();
        assert_eq!(m.triangles.len(), 20 * 4usize.pow(3));
        // Euler characteristic of a closed sphere: V − E + F = 2, E = 3F/2.
        assert_eq!(
            m.vertices_m.len() + m.triangles.len() - 3 * m.triangles.len() / 2,
            2
        );
        assert!(m
            .vertices_m
            .iter()
            .all(|v| ((v - c).norm() - 0.03).abs() < 1e-15));
        for t in &m.triangles {
            let [a, b, c2] = t.map(|i| m.vertices_m[i as usize]);
            assert!(
                (b - a).cross(&(c2 - a)).dot(&(a - c)) > 0.0,
                "inward triangle"
            );
        }
    }

    #[test]
    fn facets_of_the_artefact_spheres_are_within_a_micrometre() {
        for d in [SPHERE_DIAMETER_M, BALL_BAR_SPHERE_DIAMETER_M] {
            let m = icosphere(Point3::origin(), d / 2.0, ICOSPHERE_SUBDIVISIONS);
            let depth = max_facet_depth_m(&m, Point3::origin(), d / 2.0);
            assert!(
                depth > 0.0 && depth < 0.6e-6 * d / SPHERE_DIAMETER_M,
                "Ø {d} m: {depth} m"
            );
        }
    }

    #[test]
    fn truth_follows_the_pose() {
        let pose = Artefact::BallBar.positions(true)[0];
        let t = Artefact::BallBar
            .truth()
            .transformed(&pose.rig_from_object());
        let Truth::BallBar { centres_m, .. } = t else {
            panic!()
        };
        // The first position lies along a space diagonal: equal |dx|, |dy|, |dz|.
        let d = (centres_m[1] - centres_m[0]).abs();
        assert!(
            (d.x - d.y).abs() < 1e-9 && (d.y - d.z).abs() < 1e-9,
            "{d:?}"
        );
        assert!(
            ((centres_m[0] + centres_m[1].coords) / 2.0 - Point3::new(0.0, 0.0, 0.7)).norm()
                < 1e-12
        );
        let names: Vec<_> = Artefact::ALL.iter().map(|a| a.name()).collect();
        assert_eq!(names, ["sphere", "ballbar", "plane"]);
        assert_eq!(Artefact::from_name("plane"), Some(Artefact::Plane));
    }
}
