//! Brown–Conrady ("plumb_bob") lens distortion on normalised image coordinates.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// Radial (k1 k2 k3) and tangential (p1 p2) coefficients, in OpenCV order
/// `[k1, k2, p1, p2, k3]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Distortion {
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
}

impl Distortion {
    /// From OpenCV / CameraInfo order `[k1, k2, p1, p2, k3]`.
    pub fn from_opencv(d: [f64; 5]) -> Self {
        Distortion {
            k1: d[0],
            k2: d[1],
            p1: d[2],
            p2: d[3],
            k3: d[4],
        }
    }

    /// OpenCV / CameraInfo order `[k1, k2, p1, p2, k3]`.
    pub fn to_opencv(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.to_opencv().iter().all(|c| *c == 0.0)
    }

    /// Distorts an undistorted normalised point.
    ///
    /// ```
    /// use scan::rig::Distortion;
    /// use nalgebra::Vector2;
    /// let d = Distortion { k1: 0.1, ..Default::default() };
    /// let p = d.distort(Vector2::new(0.5, 0.0));
    /// assert!((p.x - 0.5 * (1.0 + 0.1 * 0.25)).abs() < 1e-15);
    /// ```
    pub fn distort(&self, p: Vector2<f64>) -> Vector2<f64> {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        Vector2::new(
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    /// Jacobian of [`Distortion::distort`] at `p`.
    fn jacobian(&self, p: Vector2<f64>) -> Matrix2<f64> {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d(radial)/d(r2)
        let dr = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
        let dxdx = radial + x * dr * 2.0 * x + 2.0 * self.p1 * y + self.p2 * 6.0 * x;
        let dxdy = x * dr * 2.0 * y + 2.0 * self.p1 * x + self.p2 * 2.0 * y;
        let dydx = y * dr * 2.0 * x + self.p1 * 2.0 * x + 2.0 * self.p2 * y;
        let dydy = radial + y * dr * 2.0 * y + self.p1 * 6.0 * y + 2.0 * self.p2 * x;
        Matrix2::new(dxdx, dxdy, dydx, dydy)
    }

    /// Inverts [`Distortion::distort`] by Gauss–Newton; `None` when it does not
    /// converge (a point far outside the lens' calibrated field).
    pub fn undistort(&self, distorted: Vector2<f64>) -> Option<Vector2<f64>> {
        if self.is_zero() {
            return Some(distorted);
        }
        let mut p = distorted;
        for _ in 0..50 {
            let residual = self.distort(p) - distorted;
            if residual.norm() < 1e-15 {
                return Some(p);
            }
            let step = self.jacobian(p).try_inverse()? * residual;
            p -= step;
            if !p.x.is_finite() || !p.y.is_finite() {
                return None;
            }
        }
        ((self.distort(p) - distorted).norm() < 1e-12).then_some(p)
    }
}
