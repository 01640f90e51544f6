//! Least-squares plane: the plane minimising the sum of squared orthogonal
//! distances (total least squares), through the centroid with the normal along
//! the covariance's smallest eigenvector.
//!
//! ```
//! use nalgebra::Point3;
//! use scan::metrics::fit_plane;
//! // A tilted plane z = 0.7 + 0.5 x, sampled on a grid.
//! let pts: Vec<_> = (0..100)
//!     .map(|i| {
//!         let (x, y) = (f64::from(i % 10) * 0.01, f64::from(i / 10) * 0.01);
//!         Point3::new(x, y, 0.7 + 0.5 * x)
//!     })
//!     .collect();
//! let p = fit_plane(&pts).unwrap();
//! assert!(pts.iter().all(|q| p.signed_distance_m(q).abs() < 1e-12));
//! ```

use nalgebra::{Matrix3, Point3, Unit, Vector3};

use crate::{Error, Result};

/// A fitted plane: a point on it (the centroid of the fitted points) and its unit
/// normal (sign: pointing towards the origin of the points' frame, the camera).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneFit {
    pub point_m: Point3<f64>,
    pub normal: Unit<Vector3<f64>>,
}

impl PlaneFit {
    /// Signed distance of `p` from the plane, metres (positive on the normal's side).
    pub fn signed_distance_m(&self, p: &Point3<f64>) -> f64 {
        (p - self.point_m).dot(&self.normal)
    }
}

/// The least-squares plane through `points` (at least 3, not all on one line).
pub fn fit_plane(points: &[Point3<f64>]) -> Result<PlaneFit> {
    if points.len() < 3 {
        return Err(Error::invalid(
            "plane fit",
            format!("needs at least 3 points, got {}", points.len()),
        ));
    }
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut cov = Matrix3::<f64>::zeros();
    for p in points {
        let d = p.coords - mean;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    // Collinear points: two eigenvalues (near) zero, no unique normal.
    let scale = eig.eigenvalues[order[2]];
    if !(scale.is_finite() && scale > 0.0) || eig.eigenvalues[order[1]] <= scale * 1e-18 {
        return Err(Error::invalid(
            "plane fit",
            "the points do not determine a plane (collinear or repeated)",
        ));
    }
    let mut normal: Vector3<f64> = eig.eigenvectors.column(order[0]).into_owned();
    if normal.dot(&mean) > 0.0 {
        normal = -normal;
    }
    Ok(PlaneFit {
        point_m: Point3::from(mean),
        normal: Unit::new_normalize(normal),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn checkerboard_offsets_leave_the_plane_in_place() {
        // An even grid centred on the plane's point with ±a offsets in a checkerboard:
        // zero mean and no correlation with either in-plane axis, so the least-squares
        // plane is the true one and every residual is ±a.
        let a = 7e-6;
        let (u, v) = (Vector3::new(0.8, 0.0, 0.6), Vector3::new(0.0, 1.0, 0.0));
        let n = u.cross(&v);
        let origin = Point3::new(0.02, -0.01, 0.7);
        let pts: Vec<_> = (0..40)
            .flat_map(|i| (0..30).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (s, t) = (f64::from(i) - 19.5, f64::from(j) - 14.5);
                let sign = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
                origin + u * s * 0.005 + v * t * 0.005 + n * sign * a
            })
            .collect();
        let p = fit_plane(&pts).unwrap();
        assert!((p.point_m - origin).norm() < 1e-12);
        assert!(p.normal.cross(&n).norm() < 1e-12);
        for q in &pts {
            assert!((p.signed_distance_m(q).abs() - a).abs() < 1e-12);
        }
    }

    #[test]
    fn the_normal_faces_the_camera() {
        let pts: Vec<_> = (0..9)
            .map(|i| Point3::new(f64::from(i % 3), f64::from(i / 3), 0.7))
            .collect();
        assert!(fit_plane(&pts).unwrap().normal.z < -0.999);
    }

    #[test]
    fn collinear_or_too_few_points_are_refused() {
        let line: Vec<_> = (0..10)
            .map(|i| Point3::new(f64::from(i), 0.0, 0.0))
            .collect();
        assert!(matches!(fit_plane(&line), Err(Error::Invalid { .. })));
        assert!(fit_plane(&line[..2]).is_err());
    }
}
