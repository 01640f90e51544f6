//! Deviation filtering before defect detection: the mean deviation of the
//! measured points within a radius (a moving-average surface filter). Scanner
//! noise is independent from point to point, so averaging N points lowers it
//! by about √N, while a dent much wider than the radius keeps most of its depth.

use std::collections::HashMap;

use nalgebra::Point3;
use rayon::prelude::*;

fn key(p: &Point3<f64>, cell: f64) -> [i64; 3] {
    [p.x, p.y, p.z].map(|c| (c / cell).floor() as i64)
}

/// For every point, the mean of the finite `dev` of the points within
/// `radius_m` of it (itself included); NaN where its own deviation is NaN.
/// `radius_m` ≤ 0 returns `dev` unchanged.
///
/// ```
/// use nalgebra::Point3;
/// // Three points 1 mm apart on a line; with a 1.5 mm radius the middle one
/// // averages all three, the ends two each.
/// let p = [Point3::new(0.0, 0.0, 0.0), Point3::new(0.001, 0.0, 0.0), Point3::new(0.002, 0.0, 0.0)];
/// let f = inspect::filter::smooth_deviations(&p, &[0.3, 0.0, -0.3], 0.0015);
/// assert!((f[0] - 0.15).abs() < 1e-12 && f[1].abs() < 1e-12 && (f[2] + 0.15).abs() < 1e-12);
/// ```
pub fn smooth_deviations(points: &[Point3<f64>], dev: &[f64], radius_m: f64) -> Vec<f64> {
    if radius_m <= 0.0 {
        return dev.to_vec();
    }
    let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (i, p) in points.iter().enumerate() {
        if dev[i].is_finite() && p.coords.iter().all(|c| c.is_finite()) {
            cells.entry(key(p, radius_m)).or_default().push(i);
        }
    }
    let r2 = radius_m * radius_m;
    points
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            if !dev[i].is_finite() {
                return f64::NAN;
            }
            let k = key(p, radius_m);
            let (mut sum, mut n) = (0.0, 0usize);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(v) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                            for &j in v {
                                if (points[j] - p).norm_squared() <= r2 {
                                    sum += dev[j];
                                    n += 1;
                                }
                            }
                        }
                    }
                }
            }
            sum / n.max(1) as f64
        })
        .collect()
}
