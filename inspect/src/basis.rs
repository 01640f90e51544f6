//! An orthonormal basis of the plane normal to a direction: for the hole
//! measurement's face plane, the missing-hole cap and the orthographic scan's
//! image plane.
//!
//! ```
//! let (e1, e2) = inspect::basis::plane_basis(&nalgebra::Vector3::z());
//! assert_eq!(e1.cross(&e2), nalgebra::Vector3::z());
//! assert!(e1.dot(&e2).abs() < 1e-15 && (e1.norm() - 1.0).abs() < 1e-15);
//! ```

use nalgebra::Vector3;

/// Two unit vectors `(e1, e2)` spanning the plane normal to `axis` (unit),
/// with `e1 × e2 = axis`.
pub fn plane_basis(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = axis.cross(&helper).normalize();
    (e1, axis.cross(&e1))
}
