//! Exact ground truth at pixel centres: flow B (left → right pixel), depth, and
//! which pixels are seen by both cameras and lit by the sweep.

use nalgebra::Point2;
use rayon::prelude::*;

use crate::rig::Rig;
use crate::scene::Tracer;

use super::cache::projector_light;

/// Ground truth on the left pixel grid.
#[derive(Clone, Debug)]
pub struct GroundTruth {
    pub width: usize,
    pub height: usize,
    /// `(right − left)` pixel displacement, NaN where invalid.
    pub flow_px: Vec<[f32; 2]>,
    /// Depth along the left optical axis, metres; NaN where nothing is hit.
    pub depth_m: Vec<f32>,
}

impl GroundTruth {
    /// True where the flow is valid.
    pub fn valid(&self, i: usize) -> bool {
        self.flow_px[i][0].is_finite()
    }

    /// Number of valid pixels.
    pub fn valid_count(&self) -> usize {
        (0..self.flow_px.len()).filter(|&i| self.valid(i)).count()
    }
}

/// Computes ground truth. `columns` is the projector column range swept.
pub fn ground_truth(
    rig: &Rig,
    tracer: &Tracer,
    columns: (f64, f64),
    reference_distance_m: f64,
) -> GroundTruth {
    let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
    let left_from_rig = rig.left_from_rig();
    let right_centre = rig.right.centre_rig();
    let cells: Vec<([f32; 2], f32)> = (0..h)
        .into_par_iter()
        .flat_map_iter(|j| {
            let left_from_rig = &left_from_rig;
            (0..w).map(move |i| {
                let nan = ([f32::NAN; 2], f32::NAN);
                let px = Point2::new(i as f64, j as f64);
                let Some((o, d)) = rig.left.ray_rig(px) else {
                    return nan;
                };
                let Some(hit) = tracer.cast(&o, &d, 100.0) else {
                    return nan;
                };
                let depth = left_from_rig.transform_point(&hit.point).z as f32;
                let invalid = ([f32::NAN; 2], depth);
                let Some(rp) = rig.right.project_rig(&hit.point) else {
                    return invalid;
                };
                let to_right = right_centre - hit.point;
                if !rig.right.contains(rp)
                    || hit.normal.dot(&to_right) <= 0.0
                    || tracer.occluded(&right_centre, &hit.point)
                {
                    return invalid;
                }
                match projector_light(rig, tracer, &hit.point, &hit.normal, reference_distance_m) {
                    Some((pp, _, _)) if pp.x >= columns.0 && pp.x <= columns.1 => {
                        ([(rp.x - px.x) as f32, (rp.y - px.y) as f32], depth)
                    }
                    _ => invalid,
                }
            })
        })
        .collect();
    GroundTruth {
        width: w,
        height: h,
        flow_px: cells.iter().map(|c| c.0).collect(),
        depth_m: cells.iter().map(|c| c.1).collect(),
    }
}
