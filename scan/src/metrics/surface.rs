//! Surface distance from reconstructed points to a reference mesh, through
//! parry's BVH closest-point queries.

use nalgebra::Point3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::scene::Tracer;

/// Surface-distance statistics, millimetres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceStats {
    pub mean_mm: f64,
    pub rms_mm: f64,
    pub median_mm: f64,
    pub p95_mm: f64,
    pub count: usize,
}

/// Distances (mm) of every finite point to `reference`; also returns the per-point distances.
pub fn surface_distance<'a>(
    points_m: impl IntoParallelIterator<Item = &'a [f32; 3]>,
    reference: &Tracer,
) -> (SurfaceStats, Vec<f64>) {
    let d: Vec<f64> = points_m
        .into_par_iter()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .map(|p| {
            reference.distance_m(&Point3::new(
                f64::from(p[0]),
                f64::from(p[1]),
                f64::from(p[2]),
            )) * 1e3
        })
        .collect();
    let n = d.len();
    let (mean, rms) = if n > 0 {
        (
            d.iter().sum::<f64>() / n as f64,
            (d.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt(),
        )
    } else {
        (f64::NAN, f64::NAN)
    };
    let mut sorted = d.clone();
    let median = super::quantile(&mut sorted, 0.5);
    let p95 = super::quantile(&mut sorted, 0.95);
    (
        SurfaceStats {
            mean_mm: mean,
            rms_mm: rms,
            median_mm: median,
            p95_mm: p95,
            count: n,
        },
        d,
    )
}
