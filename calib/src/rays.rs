//! The viewing ray of every supersample of a camera, computed once: undistorting a
//! pixel is an iterative solve, and a capture renders many views with the same camera.

use nalgebra::Point2;
use scan::rig::Camera;

/// Undistorted normalised coordinates `(x, y)` of each supersample, row-major at
/// `supersample ×` resolution; NaN where the distortion cannot be inverted.
pub struct RayTable {
    pub width_px: usize,
    pub height_px: usize,
    pub supersample: usize,
    pub normalised: Vec<[f32; 2]>,
}

impl RayTable {
    /// Sample `(sx, sy)` sits at pixel `((sx + ½)/S − ½, (sy + ½)/S − ½)`, as in the
    /// scan renderer.
    pub fn new(camera: &Camera, supersample: u32) -> RayTable {
        use rayon::prelude::*;
        let ss = supersample.max(1) as usize;
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let sw = w * ss;
        let normalised = (0..h * ss)
            .into_par_iter()
            .flat_map_iter(|sy| {
                let y = (sy as f64 + 0.5) / ss as f64 - 0.5;
                (0..sw).map(move |sx| {
                    let x = (sx as f64 + 0.5) / ss as f64 - 0.5;
                    match camera.normalised_from_pixel(Point2::new(x, y)) {
                        Some(n) => [n.x as f32, n.y as f32],
                        None => [f32::NAN, f32::NAN],
                    }
                })
            })
            .collect();
        RayTable {
            width_px: w,
            height_px: h,
            supersample: ss,
            normalised,
        }
    }
}
