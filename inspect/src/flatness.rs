//! Flatness of measured points: the range of their distances to their
//! least-squares plane (a CMM's "LSQ" flatness). It is never below the
//! minimum-zone flatness that ISO 1101 defines (the narrowest pair of parallel
//! planes holding every point), so a part it passes passes that too, and on a
//! flat face with one local deviation the two differ by a small part of it.
//!
//! ```
//! use nalgebra::Point3;
//! // A twisted square, 10 mm, corners ±0.05 mm off z = 0: the plane is z = 0
//! // by symmetry, and the flatness 0.1 mm.
//! let d = 0.05e-3;
//! let p = [
//!     Point3::new(0.0, 0.0, d),
//!     Point3::new(0.01, 0.01, d),
//!     Point3::new(0.01, 0.0, -d),
//!     Point3::new(0.0, 0.01, -d),
//! ];
//! let f = inspect::flatness::flatness_mm(&p).unwrap();
//! assert!((f - 0.1).abs() < 1e-9, "{f}");
//! // Points on one line span no plane.
//! assert_eq!(inspect::flatness::flatness_mm(&[Point3::origin(), Point3::new(1.0, 0.0, 0.0), Point3::new(2.0, 0.0, 0.0)]), None);
//! ```

use nalgebra::{Matrix3, Point3, Vector3};

/// The least-squares plane's residual range of `points_m`, in millimetres;
/// `None` with fewer than 3 points, points that span no plane (all on a line,
/// relative to their spread), or non-finite coordinates.
pub fn flatness_mm(points_m: &[Point3<f64>]) -> Option<f64> {
    if points_m.len() < 3
        || points_m
            .iter()
            .any(|p| !p.coords.iter().all(|c| c.is_finite()))
    {
        return None;
    }
    let n = points_m.len() as f64;
    let centroid: Vector3<f64> = points_m.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let scatter: Matrix3<f64> = points_m
        .iter()
        .map(|p| {
            let d = p.coords - centroid;
            d * d.transpose()
        })
        .sum();
    let eig = scatter.symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (smallest, middle, largest) = (order[0], order[1], order[2]);
    // A plane needs spread along two directions.
    if !(eig.eigenvalues[middle] > 1e-12 * eig.eigenvalues[largest]) {
        return None;
    }
    let normal = eig.eigenvectors.column(smallest).into_owned();
    let (lo, hi) = points_m
        .iter()
        .map(|p| normal.dot(&(p.coords - centroid)))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
            (lo.min(r), hi.max(r))
        });
    Some((hi - lo) * 1e3)
}
