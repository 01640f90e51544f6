//! Least-squares sphere: the centre and radius minimising the sum of squared radial
//! residuals (geometric fit, as VDI/VDE 2634-2 asks for the probing errors).
//!
//! An algebraic fit (linear in the centre and `r² − |c|²`) gives the start; Gauss–
//! Newton on the geometric residuals `|p − c| − r` converges from it in a few steps.
//!
//! ```
//! use nalgebra::Point3;
//! use scan::metrics::fit_sphere;
//! // Six points on a sphere of radius 30 mm about (0.1, 0, 0.7) m.
//! let c = Point3::new(0.1, 0.0, 0.7);
//! let r = 0.030;
//! let pts: Vec<_> = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
//!                    [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]
//!     .iter().map(|d| c + nalgebra::Vector3::from(*d) * r).collect();
//! let s = fit_sphere(&pts).unwrap();
//! assert!((s.centre_m - c).norm() < 1e-12);
//! assert!((s.radius_m - r).abs() < 1e-12);
//! ```

use nalgebra::{Matrix4, Point3, Vector4};

use crate::{Error, Result};

/// A fitted sphere, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereFit {
    pub centre_m: Point3<f64>,
    pub radius_m: f64,
}

impl SphereFit {
    /// Signed radial residual of `p`, metres (positive outside the sphere).
    pub fn radial_residual_m(&self, p: &Point3<f64>) -> f64 {
        (p - self.centre_m).norm() - self.radius_m
    }
}

/// Gauss–Newton steps at most; it stops earlier once a step moves less than 1 pm.
const MAX_ITERATIONS: usize = 50;

/// The least-squares sphere through `points` (at least 4, not all on one plane).
pub fn fit_sphere(points: &[Point3<f64>]) -> Result<SphereFit> {
    if points.len() < 4 {
        return Err(Error::invalid(
            "sphere fit",
            format!("needs at least 4 points, got {}", points.len()),
        ));
    }
    // Centre the data for conditioning.
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords)
        / n;
    // Algebraic: |q|² = 2 c·q + d with q = p − mean, d = r² − |c|².
    let mut ata = Matrix4::<f64>::zeros();
    let mut atb = Vector4::<f64>::zeros();
    for p in points {
        let q = p.coords - mean;
        let row = Vector4::new(2.0 * q.x, 2.0 * q.y, 2.0 * q.z, 1.0);
        ata += row * row.transpose();
        atb += row * q.norm_squared();
    }
    let sol = ata.lu().solve(&atb).ok_or_else(degenerate)?;
    let mut c = nalgebra::Vector3::new(sol[0], sol[1], sol[2]);
    let r2 = sol[3] + c.norm_squared();
    if !(r2.is_finite() && r2 > 0.0) {
        return Err(degenerate());
    }
    let mut r = r2.sqrt();
    // Geometric: minimise Σ (|q − c| − r)².
    for _ in 0..MAX_ITERATIONS {
        let mut jtj = Matrix4::<f64>::zeros();
        let mut jtr = Vector4::<f64>::zeros();
        for p in points {
            let d = p.coords - mean - c;
            let dist = d.norm();
            if dist == 0.0 {
                continue;
            }
            let u = d / dist;
            let j = Vector4::new(-u.x, -u.y, -u.z, -1.0);
            jtj += j * j.transpose();
            jtr += j * (dist - r);
        }
        let step = jtj.lu().solve(&(-jtr)).ok_or_else(degenerate)?;
        c += step.fixed_rows::<3>(0);
        r += step[3];
        if step.norm() < 1e-12 {
            break;
        }
    }
    if !(r.is_finite() && r > 0.0 && c.iter().all(|v| v.is_finite())) {
        return Err(degenerate());
    }
    Ok(SphereFit {
        centre_m: Point3::from(c + mean),
        radius_m: r,
    })
}

fn degenerate() -> Error {
    Error::invalid(
        "sphere fit",
        "the points do not determine a sphere (coplanar, collinear or repeated)",
    )
}

#[cfg(test)]
pub(crate) mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use nalgebra::Vector3;

    /// Directions of a Fibonacci lattice and their antipodes (centrally symmetric).
    pub(crate) fn symmetric_directions(n: usize) -> Vec<Vector3<f64>> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let mut v = Vec::new();
        for i in 0..n {
            let y = 1.0 - (i as f64 + 0.5) / n as f64; // upper half only, then mirrored
            let rho = (1.0 - y * y).sqrt();
            let t = golden * i as f64;
            let d = Vector3::new(rho * t.cos(), y, rho * t.sin());
            v.push(d);
            v.push(-d);
        }
        v
    }

    #[test]
    fn recovers_a_known_sphere_from_a_cap() {
        // A 60° cap only (what a scanner sees of a sphere), no noise.
        let c = Point3::new(-0.05, 0.02, 0.65);
        let r = 0.030;
        let pts: Vec<_> = symmetric_directions(500)
            .into_iter()
            .filter(|d| d.z < -0.5)
            .map(|d| c + d * r)
            .collect();
        assert!(pts.len() > 100);
        let s = fit_sphere(&pts).unwrap();
        assert!((s.centre_m - c).norm() < 1e-10, "{:?}", s.centre_m);
        assert!((s.radius_m - r).abs() < 1e-10);
    }

    #[test]
    fn symmetric_offsets_shift_the_radius_by_their_mean() {
        // Points at r + δ, δ the same for each antipodal pair: by symmetry the centre
        // stays, and the radius minimising Σ(|p − c| − r)² is r + mean δ.
        let c = Point3::new(0.0, 0.0, 0.7);
        let r = 0.030;
        let dirs = symmetric_directions(400);
        let delta = |i: usize| 1e-5 * (((i / 2) % 5) as f64 - 1.0); // −10…30 µm, mean 10 µm
        let pts: Vec<_> = dirs
            .iter()
            .enumerate()
            .map(|(i, d)| c + d * (r + delta(i)))
            .collect();
        let s = fit_sphere(&pts).unwrap();
        assert!((s.centre_m - c).norm() < 1e-12);
        assert!((s.radius_m - (r + 1e-5)).abs() < 1e-12, "{}", s.radius_m);
    }

    #[test]
    fn too_few_or_coplanar_points_are_refused() {
        let p = |x, y, z| Point3::new(x, y, z);
        assert!(fit_sphere(&[p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(0.0, 1.0, 0.0)]).is_err());
        let flat: Vec<_> = (0..20)
            .map(|i| p(f64::from(i % 5), f64::from(i / 5), 0.0))
            .collect();
        assert!(matches!(fit_sphere(&flat), Err(Error::Invalid { .. })));
    }
}
