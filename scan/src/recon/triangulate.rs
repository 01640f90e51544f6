//! Triangulates a flow field into an organised point cloud.

use rayon::prelude::*;

use crate::io::FlowImage;
use crate::matching::UndistortMap;
use crate::rig::Rig;
use crate::{Error, Result};

/// An organised point cloud on the left pixel grid: left-camera frame, metres,
/// NaN where there is no point.
#[derive(Clone, Debug)]
pub struct PointCloud {
    pub width: usize,
    pub height: usize,
    pub points_m: Vec<[f32; 3]>,
}

impl PointCloud {
    pub fn valid_count(&self) -> usize {
        self.points_m.iter().filter(|p| p[0].is_finite()).count()
    }

    /// The valid points.
    pub fn valid_points(&self) -> impl Iterator<Item = &[f32; 3]> {
        self.points_m.iter().filter(|p| p[0].is_finite())
    }
}

/// Midpoint triangulation of every finite flow vector. Pixels whose flow is NaN or
/// infinite, whose rays are parallel, or whose point lies behind a camera get NaN.
/// `left_map` may be passed in to reuse the undistortion of the left pixel grid.
pub fn triangulate_flow(
    rig: &Rig,
    flow: &FlowImage,
    left_map: Option<&UndistortMap>,
) -> Result<PointCloud> {
    let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
    if flow.width != w || flow.height != h || flow.data.len() != w * h {
        return Err(Error::invalid(
            "flow",
            format!(
                "flow is {}x{}, the rig's left camera {w}x{h}",
                flow.width, flow.height
            ),
        ));
    }
    let map = UndistortMap::given_or_new(left_map, &rig.left);
    let map = map.as_ref();
    let stereo = rig.stereo();
    let points_m = (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let stereo = &stereo;
            (0..w).map(move |x| {
                let f = flow.data[y * w + x];
                if !(f[0].is_finite() && f[1].is_finite()) {
                    return [f32::NAN; 3];
                }
                let right =
                    nalgebra::Point2::new(x as f64 + f64::from(f[0]), y as f64 + f64::from(f[1]));
                let Some(nr) = rig.right.normalised_from_pixel(right) else {
                    return [f32::NAN; 3];
                };
                match stereo.triangulate_normalised_midpoint(map.at(x, y), nr) {
                    Some(p) => [p.x as f32, p.y as f32, p.z as f32],
                    None => [f32::NAN; 3],
                }
            })
        })
        .collect();
    Ok(PointCloud {
        width: w,
        height: h,
        points_m,
    })
}
