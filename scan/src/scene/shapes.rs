//! Seeded procedural training shapes: unions of displaced superquadrics, boxy
//! steps and tori (through-holes), for unlimited training geometry.
//!
//! A union of overlapping closed surfaces needs no CSG for ray casting: the first
//! hit along a ray is on the union's boundary, and the interior faces are never
//! seen. Every part is a closed parametric grid, so the union has depth
//! discontinuities (one part in front of another), self-occlusion, creases where
//! parts meet, steps (boxy parts) and holes (tori), besides smooth regions.
//!
//! ```
//! use scan::scene::shapes::procedural_shape;
//! let a = procedural_shape(7);
//! assert_eq!(a, procedural_shape(7)); // deterministic
//! let (lo, hi) = a.bounds().unwrap();
//! // Fits the 300 mm working volume around the object origin.
//! assert!((hi - lo).amax() <= 0.30);
//! ```

use nalgebra::{Point3, Rotation3, Vector3};

use super::{hash64, Mesh};

fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Signed power: `sign(x)·|x|^e`.
fn spow(x: f64, e: f64) -> f64 {
    x.signum() * x.abs().powf(e)
}

/// Range of the bump phases, radians. Not TAU on purpose: 6.28 is what the shipped
/// model's dataset was generated with, and changing it would change every shape.
#[allow(clippy::approx_constant)]
const PHASE_RANGE: f64 = 6.28;

/// Largest extent of a shape, metres (the working volume is ~300 mm on a side).
pub const MAX_EXTENT_M: f64 = 0.22;

/// Grid resolution of each part (quads along each parameter).
const N_S: usize = 96;
const N_T: usize = 64;

/// One seeded shape in its object frame (metres, centred near the origin, within
/// [`MAX_EXTENT_M`]). Different seeds give different shapes.
pub fn procedural_shape(seed: u64) -> Mesh {
    let h = |k: u64| unit(hash64(seed ^ hash64(0x5eed_0000 + k)));
    let mut mesh = Mesh::default();
    let parts = 2 + (h(0) * 3.0) as u64; // 2–4 parts
    for p in 0..parts {
        let g = |k: u64| h(100 * (p + 1) + k);
        let kind = g(0);
        let centre = if p == 0 {
            Vector3::zeros()
        } else {
            Vector3::new(g(1) - 0.5, g(2) - 0.5, (g(3) - 0.5) * 0.6) * 0.10
        };
        let rot = Rotation3::from_euler_angles(
            (g(4) - 0.5) * 3.0,
            (g(5) - 0.5) * 3.0,
            g(6) * std::f64::consts::TAU,
        );
        // Displacement: a few low-frequency bumps (amplitude up to 4 mm).
        let bumps: Vec<(f64, f64, f64, f64)> = (0..3)
            .map(|b| {
                let q = |k: u64| g(20 + 4 * b + k);
                (
                    q(0) * 0.004,
                    2.0 + (q(1) * 5.0).floor(),
                    1.0 + (q(2) * 4.0).floor(),
                    q(3) * PHASE_RANGE,
                )
            })
            .collect();
        let bump = |s: f64, t: f64| -> f64 {
            bumps
                .iter()
                .map(|&(a, fs, ft, ph)| {
                    a * (fs * s * std::f64::consts::TAU + ph).sin()
                        * (ft * t * std::f64::consts::PI).sin()
                })
                .sum()
        };
        let part = if p > 0 && kind < 0.25 {
            // Torus: a through-hole (major radius 35–60 mm, tube 10–20 mm).
            let (rr, tube) = (0.035 + g(7) * 0.025, 0.010 + g(8) * 0.010);
            Mesh::grid(N_S, N_T, |s, t| {
                let (u, v) = (s * std::f64::consts::TAU, t * std::f64::consts::TAU);
                let r = tube + 0.5 * bump(s, t).abs();
                Point3::new(
                    (rr + r * v.cos()) * u.cos(),
                    (rr + r * v.cos()) * u.sin(),
                    r * v.sin(),
                )
            })
        } else {
            // Superquadric: boxy (steps, creases) for small exponents, round or
            // pinched otherwise; semi-axes 25–90 mm (the first part is the largest).
            let size = if p == 0 {
                0.06 + g(9) * 0.03
            } else {
                0.025 + g(9) * 0.04
            };
            let axes = Vector3::new(size, size * (0.6 + 0.6 * g(10)), size * (0.6 + 0.6 * g(11)));
            let (e1, e2) = if kind < 0.5 {
                (0.15 + 0.2 * g(12), 0.15 + 0.2 * g(13)) // boxy: steps and edges
            } else {
                (0.4 + 1.4 * g(12), 0.4 + 1.4 * g(13))
            };
            Mesh::grid(N_S, N_T, |s, t| {
                let w = s * std::f64::consts::TAU - std::f64::consts::PI;
                let eta = (t - 0.5) * std::f64::consts::PI;
                let n = Vector3::new(
                    spow(eta.cos(), e1) * spow(w.cos(), e2),
                    spow(eta.cos(), e1) * spow(w.sin(), e2),
                    spow(eta.sin(), e1),
                );
                let d = 1.0 + bump(s, t) / size;
                Point3::from(n.component_mul(&axes) * d)
            })
        };
        let iso = nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::from(centre),
            nalgebra::UnitQuaternion::from_rotation_matrix(&rot),
        );
        mesh.append(&part.transformed(&iso));
    }
    mesh.uvs = None;
    // Scale into the working volume.
    if let Some((lo, hi)) = mesh.bounds() {
        let ext = (hi - lo).amax();
        let c = nalgebra::center(&lo, &hi).coords;
        let k = if ext > MAX_EXTENT_M {
            MAX_EXTENT_M / ext
        } else {
            1.0
        };
        for v in &mut mesh.vertices_m {
            *v = Point3::from((v.coords - c) * k);
        }
    }
    mesh.without_degenerate()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_differ_and_meshes_validate() {
        let (a, b) = (procedural_shape(1), procedural_shape(2));
        assert_ne!(a.vertices_m, b.vertices_m);
        a.validate("a").unwrap();
        b.validate("b").unwrap();
    }
}
