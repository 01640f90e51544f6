//! Signed deviation of every scan point to the reference surface, and its
//! summary statistics.

use nalgebra::{Isometry3, Point3};
use rayon::prelude::*;
use serde::Serialize;

use crate::reference::Reference;

/// Deviations farther than this from the reference are not searched for
/// (metres): such a point is reported as NaN (not measured against the part).
pub const SEARCH_LIMIT_M: f64 = 0.02;

/// Signed deviation of each scan point (scan frame) after mapping it into the
/// reference frame, millimetres: positive = material outside the nominal
/// surface, negative = inside (a dent). NaN for non-finite points and points
/// farther than [`SEARCH_LIMIT_M`].
///
/// ```
/// use inspect::{deviation::signed_deviations_mm, reference::Reference, synthetic::box_mesh};
/// let r = Reference::from_mesh(box_mesh([0.06, 0.04, 0.02])).unwrap();
/// let pts = [nalgebra::Point3::new(0.03, 0.02, 0.0205), nalgebra::Point3::new(0.03, 0.02, 0.0197)];
/// let d = signed_deviations_mm(&r, &pts, &nalgebra::Isometry3::identity());
/// assert!((d[0] - 0.5).abs() < 1e-9 && (d[1] + 0.3).abs() < 1e-9);
/// ```
pub fn signed_deviations_mm(
    reference: &Reference,
    scan_points: &[Point3<f64>],
    reference_from_scan: &Isometry3<f64>,
) -> Vec<f64> {
    signed_deviations_and_triangles(reference, scan_points, reference_from_scan).0
}

/// [`signed_deviations_mm`] and each point's closest reference triangle (`None`
/// where the deviation is NaN), from the same closest-point queries.
pub fn signed_deviations_and_triangles(
    reference: &Reference,
    scan_points: &[Point3<f64>],
    reference_from_scan: &Isometry3<f64>,
) -> (Vec<f64>, Vec<Option<u32>>) {
    scan_points
        .par_iter()
        .map(|p| {
            if !p.coords.iter().all(|c| c.is_finite()) {
                return (f64::NAN, None);
            }
            reference
                .closest(&reference_from_scan.transform_point(p), SEARCH_LIMIT_M)
                .map_or((f64::NAN, None), |c| (c.signed_m * 1e3, Some(c.triangle)))
        })
        .unzip()
}

/// Summary of deviations.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DeviationStats {
    pub mean_mm: f64,
    pub min_mm: f64,
    pub max_mm: f64,
    /// 95th percentile of |deviation|.
    pub p95_abs_mm: f64,
    /// Share of measured points within their tolerance band.
    pub in_tolerance_share: f64,
    /// Robust standard deviation: 1.4826 × the median absolute deviation from
    /// the median (the noise, unmoved by a few defects).
    pub robust_sigma_mm: f64,
    /// Points with a deviation (finite, within the search limit).
    pub measured_points: usize,
}

/// Statistics of `dev_mm` (NaN skipped); `in_band[i]` says whether point i is
/// within its band.
///
/// ```
/// let s = inspect::deviation::stats(&[-0.2, 0.0, 0.1, f64::NAN], &[true, true, false, false]);
/// assert_eq!((s.min_mm, s.max_mm, s.measured_points), (-0.2, 0.1, 3));
/// assert!((s.mean_mm + 0.1 / 3.0).abs() < 1e-12);
/// assert!((s.in_tolerance_share - 2.0 / 3.0).abs() < 1e-12);
/// // Median 0; absolute deviations 0, 0.1, 0.2: MAD 0.1.
/// assert!((s.robust_sigma_mm - 0.14826).abs() < 1e-12);
/// ```
pub fn stats(dev_mm: &[f64], in_band: &[bool]) -> DeviationStats {
    let finite: Vec<(f64, bool)> = dev_mm
        .iter()
        .zip(in_band)
        .filter(|(d, _)| d.is_finite())
        .map(|(d, b)| (*d, *b))
        .collect();
    if finite.is_empty() {
        return DeviationStats::default();
    }
    let n = finite.len() as f64;
    let mut abs: Vec<f64> = finite.iter().map(|x| x.0.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let k = ((0.95 * n).ceil() as usize).clamp(1, abs.len()) - 1;
    let mut sorted: Vec<f64> = finite.iter().map(|x| x.0).collect();
    sorted.sort_by(f64::total_cmp);
    let med = sorted[sorted.len() / 2];
    let mut mad: Vec<f64> = sorted.iter().map(|d| (d - med).abs()).collect();
    mad.sort_by(f64::total_cmp);
    DeviationStats {
        mean_mm: finite.iter().map(|x| x.0).sum::<f64>() / n,
        min_mm: finite.iter().map(|x| x.0).fold(f64::INFINITY, f64::min),
        max_mm: finite.iter().map(|x| x.0).fold(f64::NEG_INFINITY, f64::max),
        p95_abs_mm: abs[k],
        in_tolerance_share: finite.iter().filter(|x| x.1).count() as f64 / n,
        robust_sigma_mm: 1.4826 * mad[mad.len() / 2],
        measured_points: finite.len(),
    }
}
