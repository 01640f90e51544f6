//! Two-view geometry: essential and fundamental matrices, epipolar lines,
//! triangulation, and the flow ↔ depth conversion.
//!
//! Points returned here are in the **left-camera frame**, metres. Flow is
//! `right_pixel - left_pixel` in distorted (raw image) pixels.

use nalgebra::{Isometry3, Matrix3, Matrix4, Point2, Point3, Vector2, Vector3};

use super::Camera;

/// Left/right geometry of a calibrated stereo pair.
#[derive(Clone, Debug)]
pub struct Stereo<'a> {
    pub left: &'a Camera,
    pub right: &'a Camera,
    /// Maps left-camera points to right-camera points: `x_r = R x_l + t`.
    pub right_from_left: Isometry3<f64>,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl<'a> Stereo<'a> {
    pub fn new(left: &'a Camera, right: &'a Camera) -> Self {
        let right_from_left = right.rig_from_camera.inverse() * left.rig_from_camera;
        Stereo {
            left,
            right,
            right_from_left,
        }
    }

    /// Baseline length, metres.
    pub fn baseline_m(&self) -> f64 {
        self.right_from_left.translation.vector.norm()
    }

    /// Essential matrix `E = [t]× R`: `n_rᵀ E n_l = 0` for normalised coordinates.
    pub fn essential(&self) -> Matrix3<f64> {
        skew(&self.right_from_left.translation.vector)
            * self
                .right_from_left
                .rotation
                .to_rotation_matrix()
                .into_inner()
    }

    /// Fundamental matrix for *undistorted* pixel coordinates: `K_r⁻ᵀ E K_l⁻¹`.
    pub fn fundamental(&self) -> Option<Matrix3<f64>> {
        let kl_inv = self.left.k().try_inverse()?;
        let kr_inv = self.right.k().try_inverse()?;
        Some(kr_inv.transpose() * self.essential() * kl_inv)
    }

    /// Epipolar line in the right camera's normalised plane for a left (distorted)
    /// pixel, as `(a, b, c)` with `a x + b y + c = 0` and `a² + b² = 1`.
    pub fn epipolar_line_normalised(&self, left_px: Point2<f64>) -> Option<Vector3<f64>> {
        let n = self.left.normalised_from_pixel(left_px)?;
        let l = self.essential() * Vector3::new(n.x, n.y, 1.0);
        let s = l.xy().norm();
        (s > 0.0).then(|| l / s)
    }

    /// Epipolar residual of a left/right pixel pair: the distance, in right
    /// normalised units, of the right point from the left point's epipolar line.
    pub fn epipolar_residual(&self, left_px: Point2<f64>, right_px: Point2<f64>) -> Option<f64> {
        let l = self.epipolar_line_normalised(left_px)?;
        let r = self.right.normalised_from_pixel(right_px)?;
        Some((l.x * r.x + l.y * r.y + l.z).abs())
    }

    /// Midpoint triangulation: the point halfway between the closest points of the
    /// two viewing rays. `None` for parallel rays or points behind a camera.
    pub fn triangulate_midpoint(
        &self,
        left_px: Point2<f64>,
        right_px: Point2<f64>,
    ) -> Option<Point3<f64>> {
        let nl = self.left.normalised_from_pixel(left_px)?;
        let nr = self.right.normalised_from_pixel(right_px)?;
        self.triangulate_normalised_midpoint(nl, nr)
    }

    /// Midpoint triangulation from normalised coordinates.
    pub fn triangulate_normalised_midpoint(
        &self,
        nl: Vector2<f64>,
        nr: Vector2<f64>,
    ) -> Option<Point3<f64>> {
        let left_from_right = self.right_from_left.inverse();
        let d1 = Vector3::new(nl.x, nl.y, 1.0);
        let c2 = left_from_right.translation.vector;
        let d2 = left_from_right.rotation * Vector3::new(nr.x, nr.y, 1.0);
        // Solve min |s d1 - (c2 + t d2)|.
        let a = d1.dot(&d1);
        let b = d1.dot(&d2);
        let c = d2.dot(&d2);
        let d = d1.dot(&c2);
        let e = d2.dot(&c2);
        let den = a * c - b * b;
        if den.abs() < 1e-18 * a * c {
            return None;
        }
        let s = (d * c - b * e) / den;
        let t = (b * d - a * e) / den;
        if s <= 0.0 || t <= 0.0 {
            return None;
        }
        Some(Point3::from((d1 * s + (c2 + d2 * t)) * 0.5))
    }

    /// Linear (DLT) triangulation in normalised coordinates, solved by SVD.
    pub fn triangulate_linear(
        &self,
        left_px: Point2<f64>,
        right_px: Point2<f64>,
    ) -> Option<Point3<f64>> {
        let nl = self.left.normalised_from_pixel(left_px)?;
        let nr = self.right.normalised_from_pixel(right_px)?;
        let p2 = self.right_from_left.to_homogeneous();
        let mut a = Matrix4::zeros();
        // Left camera: P1 = [I | 0].
        a.set_row(0, &nalgebra::RowVector4::new(-1.0, 0.0, nl.x, 0.0));
        a.set_row(1, &nalgebra::RowVector4::new(0.0, -1.0, nl.y, 0.0));
        let r0 = p2.row(0);
        let r1 = p2.row(1);
        let r2 = p2.row(2);
        a.set_row(2, &(r2 * nr.x - r0));
        a.set_row(3, &(r2 * nr.y - r1));
        let svd = a.svd(false, true);
        let v_t = svd.v_t?;
        let (imin, _) = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.total_cmp(y.1))?;
        let x = v_t.row(imin);
        if x[3].abs() < 1e-300 {
            return None;
        }
        let p = Point3::new(x[0] / x[3], x[1] / x[3], x[2] / x[3]);
        (p.z > 0.0).then_some(p)
    }
}

/// Depth (left-camera z, metres) of a left pixel whose flow is `flow_px`.
pub fn depth_from_flow(
    stereo: &Stereo<'_>,
    left_px: Point2<f64>,
    flow_px: Vector2<f64>,
) -> Option<f64> {
    stereo
        .triangulate_midpoint(left_px, left_px + flow_px)
        .map(|p| p.z)
}

/// Flow (right − left pixel) of a left pixel seen at depth `z_m`; `None` when the
/// point falls behind the right camera.
pub fn flow_from_depth(
    stereo: &Stereo<'_>,
    left_px: Point2<f64>,
    z_m: f64,
) -> Option<Vector2<f64>> {
    let p_left = stereo.left.unproject_camera(left_px, z_m)?;
    let p_right = stereo.right_from_left.transform_point(&p_left);
    stereo.right.project_camera(&p_right).map(|r| r - left_px)
}
