//! A pinhole camera (or projector) with Brown–Conrady distortion and a pose in the rig frame.
//!
//! Pixel convention (OpenCV / ROS): the centre of the top-left pixel is (0, 0); pixel
//! `(u, v)` covers `[u - 0.5, u + 0.5] × [v - 0.5, v + 0.5]`.

use nalgebra::{Isometry3, Matrix3, Point2, Point3, Unit, Vector2, Vector3};

use super::Distortion;

/// Intrinsics, distortion, image size and extrinsics of one camera or projector.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    pub width_px: u32,
    pub height_px: u32,
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    pub distortion: Distortion,
    /// Maps points in this device's frame (x right, y down, z forward) to the rig frame.
    pub rig_from_camera: Isometry3<f64>,
}

impl Camera {
    /// The 3×3 intrinsic matrix K.
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fx_px, 0.0, self.cx_px, 0.0, self.fy_px, self.cy_px, 0.0, 0.0, 1.0,
        )
    }

    /// Camera centre in the rig frame, metres.
    pub fn centre_rig(&self) -> Point3<f64> {
        Point3::from(self.rig_from_camera.translation.vector)
    }

    /// Normalised (undistorted) coordinates → distorted pixel.
    pub fn pixel_from_normalised(&self, n: Vector2<f64>) -> Point2<f64> {
        let d = self.distortion.distort(n);
        Point2::new(self.fx_px * d.x + self.cx_px, self.fy_px * d.y + self.cy_px)
    }

    /// Distorted pixel → undistorted normalised coordinates; `None` where the
    /// distortion model cannot be inverted.
    pub fn normalised_from_pixel(&self, px: Point2<f64>) -> Option<Vector2<f64>> {
        let d = Vector2::new(
            (px.x - self.cx_px) / self.fx_px,
            (px.y - self.cy_px) / self.fy_px,
        );
        self.distortion.undistort(d)
    }

    /// Projects a point given in this camera's frame; `None` behind the camera.
    pub fn project_camera(&self, p_camera: &Point3<f64>) -> Option<Point2<f64>> {
        if p_camera.z <= 1e-12 {
            return None;
        }
        Some(self.pixel_from_normalised(Vector2::new(
            p_camera.x / p_camera.z,
            p_camera.y / p_camera.z,
        )))
    }

    /// Projects a point given in the rig frame; `None` behind the camera.
    ///
    /// ```
    /// use scan::rig::Rig;
    /// use nalgebra::Point3;
    /// let rig = Rig::table1();
    /// // The point the cameras converge on projects near both principal points.
    /// let px = rig.left.project_rig(&Point3::new(0.0, 0.0, 0.7)).unwrap();
    /// assert!((px.x - rig.left.cx_px).abs() < 1.0);
    /// ```
    pub fn project_rig(&self, p_rig: &Point3<f64>) -> Option<Point2<f64>> {
        self.project_camera(&self.rig_from_camera.inverse_transform_point(p_rig))
    }

    /// Unit viewing direction of a pixel in this camera's frame.
    pub fn ray_camera(&self, px: Point2<f64>) -> Option<Unit<Vector3<f64>>> {
        let n = self.normalised_from_pixel(px)?;
        Some(Unit::new_normalize(Vector3::new(n.x, n.y, 1.0)))
    }

    /// Ray of a pixel in the rig frame: (origin = camera centre, unit direction).
    pub fn ray_rig(&self, px: Point2<f64>) -> Option<(Point3<f64>, Unit<Vector3<f64>>)> {
        let d = self.ray_camera(px)?;
        Some((
            self.centre_rig(),
            Unit::new_unchecked(self.rig_from_camera.rotation * d.into_inner()),
        ))
    }

    /// Back-projects a pixel at depth `z_m` (along this camera's optical axis) to a
    /// point in the camera frame.
    pub fn unproject_camera(&self, px: Point2<f64>, z_m: f64) -> Option<Point3<f64>> {
        let n = self.normalised_from_pixel(px)?;
        Some(Point3::new(n.x * z_m, n.y * z_m, z_m))
    }

    /// True when a (sub-)pixel position lies on the sensor.
    pub fn contains(&self, px: Point2<f64>) -> bool {
        px.x >= -0.5
            && px.y >= -0.5
            && px.x < self.width_px as f64 - 0.5
            && px.y < self.height_px as f64 - 0.5
    }

    /// The same device with its image scaled by `s` (pixel-centre convention kept).
    pub fn scaled(&self, s: f64) -> Camera {
        let w = ((self.width_px as f64) * s).round().max(1.0) as u32;
        let h = ((self.height_px as f64) * s).round().max(1.0) as u32;
        Camera {
            name: self.name.clone(),
            width_px: w,
            height_px: h,
            fx_px: self.fx_px * s,
            fy_px: self.fy_px * s,
            cx_px: (self.cx_px + 0.5) * s - 0.5,
            cy_px: (self.cy_px + 0.5) * s - 0.5,
            distortion: self.distortion,
            rig_from_camera: self.rig_from_camera,
        }
    }
}
