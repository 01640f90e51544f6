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

/// Distance (mm) of every point to `reference`, in input order (NaN for points with
/// a non-finite coordinate, e.g. the holes of an organised cloud), and statistics
/// over the finite ones.
///
/// ```
/// use nalgebra::Point3;
/// use scan::metrics::surface_distance;
/// use scan::scene::{Mesh, Tracer};
/// let plane = Mesh::grid(1, 1, |s, t| Point3::new(s - 0.5, t - 0.5, 0.0));
/// let tracer = Tracer::new(&plane).unwrap();
/// let (stats, d) = surface_distance(&[[0.1, 0.0, 0.001], [f32::NAN; 3]], &tracer);
/// assert!((d[0] - 1.0).abs() < 1e-4 && d[1].is_nan());
/// assert_eq!(stats.count, 1);
/// ```
pub fn surface_distance(points_m: &[[f32; 3]], reference: &Tracer) -> (SurfaceStats, Vec<f64>) {
    let d: Vec<f64> = points_m
        .par_iter()
        .map(|p| {
            if p.iter().all(|c| c.is_finite()) {
                reference.distance_m(&Point3::new(
                    f64::from(p[0]),
                    f64::from(p[1]),
                    f64::from(p[2]),
                )) * 1e3
            } else {
                f64::NAN
            }
        })
        .collect();
    let mut finite: Vec<f64> = d.iter().copied().filter(|x| x.is_finite()).collect();
    let n = finite.len();
    let (mean, rms) = if n > 0 {
        (
            finite.iter().sum::<f64>() / n as f64,
            (finite.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt(),
        )
    } else {
        (f64::NAN, f64::NAN)
    };
    let median = super::quantile(&mut finite, 0.5);
    let p95 = super::quantile(&mut finite, 0.95);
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
