//! The figures of VDI/VDE 2634 Part 2 (optical 3D measuring systems, area scanning)
//! from measured points of an artefact:
//!
//! | figure | artefact | definition |
//! |---|---|---|
//! | PF, probing error form | sphere | range of the radial residuals to the least-squares sphere |
//! | PS, probing error size | sphere | fitted minus nominal diameter |
//! | SD, sphere-spacing error | ball bar | fitted minus nominal centre distance |
//! | F, flatness measurement error | plane | range of the residuals to the least-squares plane |
//!
//! Up to [`MAX_REJECTED_FRACTION`] (0.3 %) of the points may be discarded before the
//! figure is taken, as the guideline allows: the points with the largest residuals
//! to a first fit are dropped and the fit is repeated on the rest. Every figure
//! reports how many points it used and rejected.
//!
//! ```
//! use nalgebra::{Point3, Vector3};
//! use scan::metrics::{sphere_figures, MAX_REJECTED_FRACTION};
//! // Octahedron vertices on a sphere of diameter 60 mm, two of them 20 µm outside.
//! let c = Point3::new(0.0, 0.0, 0.7);
//! let d: [[f64; 3]; 6] = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
//!                         [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
//! let pts: Vec<_> = d.iter().enumerate()
//!     .map(|(i, d)| c + Vector3::from(*d) * (0.030 + if i < 2 { 20e-6 } else { 0.0 }))
//!     .collect();
//! let s = sphere_figures(&pts, Some(0.060), MAX_REJECTED_FRACTION).unwrap();
//! assert!((s.form_error_mm - 0.020).abs() < 1e-9); // PF = range of the offsets
//! assert_eq!(s.rejected, 0); // 0.3 % of 6 points is no point
//! ```

use nalgebra::{Point3, Vector3};
use serde::Serialize;

use super::plane_fit::{fit_plane, PlaneFit};
use super::sphere_fit::{fit_sphere, SphereFit};
use crate::{Error, Result};

/// Largest share of the points the guideline lets an evaluation discard (0.3 %).
pub const MAX_REJECTED_FRACTION: f64 = 0.003;

/// How many of `n` points a rejection of `fraction` discards (rounded down).
pub fn rejected_count(n: usize, fraction: f64) -> usize {
    (n as f64 * fraction.clamp(0.0, 1.0)).floor() as usize
}

/// PF and PS of one sphere.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SphereFigures {
    /// PF: range of the radial residuals of the kept points, mm.
    pub form_error_mm: f64,
    /// Fitted diameter, mm.
    pub diameter_mm: f64,
    /// PS: fitted minus nominal diameter, mm (when a nominal diameter was given).
    pub size_error_mm: Option<f64>,
    /// Fitted centre, metres, in the points' frame.
    pub centre_m: [f64; 3],
    /// Points kept for the figure.
    pub points: usize,
    /// Points discarded (largest residuals to the first fit).
    pub rejected: usize,
}

/// F of one plane.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PlaneFigures {
    /// F: range of the residuals of the kept points to their least-squares plane, mm.
    pub flatness_error_mm: f64,
    /// Fitted unit normal (towards the camera).
    pub normal: [f64; 3],
    pub points: usize,
    pub rejected: usize,
}

/// SD of one ball bar, with both spheres' own figures.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct BallBarFigures {
    /// Distance of the fitted centres, mm.
    pub length_mm: f64,
    /// SD: fitted minus nominal centre distance, mm (when a nominal length was given).
    pub spacing_error_mm: Option<f64>,
    pub spheres: [SphereFigures; 2],
}

/// Fits `fit` to `points`, discards the `rejected_count` points with the largest
/// |residual| and fits again; returns the second fit, the kept residuals and the
/// number discarded.
fn fit_with_rejection<F: Copy>(
    points: &[Point3<f64>],
    fraction: f64,
    fit: impl Fn(&[Point3<f64>]) -> Result<F>,
    residual_m: impl Fn(&F, &Point3<f64>) -> f64,
) -> Result<(F, Vec<f64>, usize)> {
    let first = fit(points)?;
    let k = rejected_count(points.len(), fraction);
    let (kept_fit, kept): (F, Vec<Point3<f64>>) = if k == 0 {
        (first, points.to_vec())
    } else {
        let mut by_residual: Vec<(f64, Point3<f64>)> = points
            .iter()
            .map(|p| (residual_m(&first, p).abs(), *p))
            .collect();
        by_residual.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        by_residual.truncate(points.len() - k);
        let kept: Vec<Point3<f64>> = by_residual.into_iter().map(|(_, p)| p).collect();
        (fit(&kept)?, kept)
    };
    let residuals = kept.iter().map(|p| residual_m(&kept_fit, p)).collect();
    Ok((kept_fit, residuals, k))
}

/// Range (max − min) of `v`, converted from metres to millimetres.
fn range_mm(v: &[f64]) -> f64 {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    (hi - lo) * 1e3
}

/// PF and (with `nominal_diameter_m`) PS of the points of one sphere, discarding up
/// to `reject_fraction` of them (at most [`MAX_REJECTED_FRACTION`] per the guideline).
pub fn sphere_figures(
    points: &[Point3<f64>],
    nominal_diameter_m: Option<f64>,
    reject_fraction: f64,
) -> Result<SphereFigures> {
    let (s, residuals, rejected) = fit_with_rejection(
        points,
        reject_fraction,
        fit_sphere,
        SphereFit::radial_residual_m,
    )?;
    let diameter_mm = 2.0 * s.radius_m * 1e3;
    Ok(SphereFigures {
        form_error_mm: range_mm(&residuals),
        diameter_mm,
        size_error_mm: nominal_diameter_m.map(|d| diameter_mm - d * 1e3),
        centre_m: s.centre_m.coords.into(),
        points: residuals.len(),
        rejected,
    })
}

/// F of the points of one plane, discarding up to `reject_fraction` of them.
pub fn plane_figures(points: &[Point3<f64>], reject_fraction: f64) -> Result<PlaneFigures> {
    let (p, residuals, rejected) = fit_with_rejection(
        points,
        reject_fraction,
        fit_plane,
        PlaneFit::signed_distance_m,
    )?;
    Ok(PlaneFigures {
        flatness_error_mm: range_mm(&residuals),
        normal: p.normal.into_inner().into(),
        points: residuals.len(),
        rejected,
    })
}

/// SD (and both spheres' PF/PS) of a ball bar from the points of each sphere.
pub fn ball_bar_figures(
    sphere_points: [&[Point3<f64>]; 2],
    nominal_diameter_m: Option<f64>,
    nominal_length_m: Option<f64>,
    reject_fraction: f64,
) -> Result<BallBarFigures> {
    let a = sphere_figures(sphere_points[0], nominal_diameter_m, reject_fraction)?;
    let b = sphere_figures(sphere_points[1], nominal_diameter_m, reject_fraction)?;
    let length_mm = (Vector3::from(a.centre_m) - Vector3::from(b.centre_m)).norm() * 1e3;
    Ok(BallBarFigures {
        length_mm,
        spacing_error_mm: nominal_length_m.map(|l| length_mm - l * 1e3),
        spheres: [a, b],
    })
}

/// The points whose distance to a known surface is at most `band_m`, and how many
/// were left out: the segmentation of an artefact's points by its known pose.
pub fn within_band(
    points: &[Point3<f64>],
    band_m: f64,
    distance_m: impl Fn(&Point3<f64>) -> f64,
) -> (Vec<Point3<f64>>, usize) {
    let kept: Vec<Point3<f64>> = points
        .iter()
        .filter(|p| distance_m(p).abs() <= band_m)
        .copied()
        .collect();
    let left_out = points.len() - kept.len();
    (kept, left_out)
}

/// Splits points into two clusters (two-means, started from the extremes along
/// the points' principal axis), e.g. the two spheres of a ball bar measured
/// elsewhere. Fewer than 2 points is an error.
pub fn two_clusters(points: &[Point3<f64>]) -> Result<[Vec<Point3<f64>>; 2]> {
    if points.len() < 2 {
        return Err(Error::invalid(
            "ball bar",
            format!("needs points of two spheres, got {} points", points.len()),
        ));
    }
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let cov = points.iter().fold(nalgebra::Matrix3::zeros(), |a, p| {
        let d = p.coords - mean;
        a + d * d.transpose()
    });
    let eig = cov.symmetric_eigen();
    let k = eig.eigenvalues.imax();
    let axis: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
    let along = |p: &Point3<f64>| (p.coords - mean).dot(&axis);
    let lo = points
        .iter()
        .copied()
        .min_by(|a, b| along(a).total_cmp(&along(b)));
    let hi = points
        .iter()
        .copied()
        .max_by(|a, b| along(a).total_cmp(&along(b)));
    let (Some(mut ca), Some(mut cb)) = (lo, hi) else {
        return Err(Error::invalid("ball bar", "no points"));
    };
    let mut split = [Vec::new(), Vec::new()];
    for _ in 0..50 {
        let mut next = [Vec::new(), Vec::new()];
        for p in points {
            let i = usize::from((p - cb).norm_squared() < (p - ca).norm_squared());
            next[i].push(*p);
        }
        let centroid = |v: &[Point3<f64>]| {
            Point3::from(v.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / v.len() as f64)
        };
        if next[0].is_empty() || next[1].is_empty() {
            return Err(Error::invalid(
                "ball bar",
                "the points do not form two clusters",
            ));
        }
        let (na, nb) = (centroid(&next[0]), centroid(&next[1]));
        let done = next[0].len() == split[0].len() && na == ca && nb == cb;
        (ca, cb, split) = (na, nb, next);
        if done {
            break;
        }
    }
    Ok(split)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::metrics::sphere_fit::tests::symmetric_directions;

    /// Points on a sphere at r + δ, δ in {−a, …, +a} per antipodal pair (mean 0).
    fn offset_sphere(c: Point3<f64>, r: f64, a: f64, pairs: usize) -> Vec<Point3<f64>> {
        symmetric_directions(pairs)
            .iter()
            .enumerate()
            .map(|(i, d)| c + d * (r + a * (((i / 2) % 3) as f64 - 1.0)))
            .collect()
    }

    #[test]
    fn pf_is_the_range_of_known_radial_offsets_and_ps_their_mean() {
        let c = Point3::new(0.05, -0.03, 0.72);
        let pts = offset_sphere(c, 0.030, 12e-6, 300); // 600 points: 1 rejected
        let s = sphere_figures(&pts, Some(0.060), 0.0).unwrap();
        assert!(
            (s.form_error_mm - 0.024).abs() < 1e-9,
            "{}",
            s.form_error_mm
        );
        assert!(s.size_error_mm.unwrap().abs() < 1e-9);
        assert!((Point3::from(s.centre_m) - c).norm() < 1e-12);
        assert_eq!((s.points, s.rejected), (600, 0));
    }

    #[test]
    fn rejection_drops_a_gross_outlier_and_no_more_than_allowed() {
        let c = Point3::new(0.0, 0.0, 0.7);
        let mut pts = offset_sphere(c, 0.030, 5e-6, 500); // 1000 points
        pts.push(c + Vector3::new(0.0, 0.0, -1.0) * 0.031); // 1 mm outside
        let all = sphere_figures(&pts, None, 0.0).unwrap();
        assert!(all.form_error_mm > 0.9, "{}", all.form_error_mm);
        let kept = sphere_figures(&pts, None, MAX_REJECTED_FRACTION).unwrap();
        assert_eq!((kept.points, kept.rejected), (998, 3)); // ⌊0.003 × 1001⌋ = 3
                                                            // The ±5 µm offsets remain: PF is their range, 10 µm, to the refit's shift.
        assert!(
            (kept.form_error_mm - 0.010).abs() < 0.001,
            "{}",
            kept.form_error_mm
        );
        assert_eq!(rejected_count(333, MAX_REJECTED_FRACTION), 0);
        assert_eq!(rejected_count(334, MAX_REJECTED_FRACTION), 1);
    }

    #[test]
    fn flatness_is_the_range_of_checkerboard_offsets() {
        let a = 4e-6;
        let pts: Vec<_> = (0..20)
            .flat_map(|i| (0..16).map(move |j| (i, j)))
            .map(|(i, j)| {
                let s = if (i + j) % 2 == 0 { a } else { -a };
                Point3::new(f64::from(i) * 0.01, f64::from(j) * 0.01, 0.7 + s)
            })
            .collect();
        let f = plane_figures(&pts, MAX_REJECTED_FRACTION).unwrap();
        assert!(
            (f.flatness_error_mm - 0.008).abs() < 1e-9,
            "{}",
            f.flatness_error_mm
        );
        assert_eq!(f.rejected, 0);
    }

    #[test]
    fn ball_bar_spacing_error_is_the_centre_distance_minus_nominal() {
        let (ca, cb) = (Point3::new(-0.1, 0.0, 0.7), Point3::new(0.1, 0.0, 0.7005));
        let a = offset_sphere(ca, 0.015, 3e-6, 200);
        let b = offset_sphere(cb, 0.015, 3e-6, 200);
        let f = ball_bar_figures([&a, &b], Some(0.030), Some(0.2), 0.0).unwrap();
        let true_mm = (cb - ca).norm() * 1e3;
        assert!((f.length_mm - true_mm).abs() < 1e-9);
        assert!((f.spacing_error_mm.unwrap() - (true_mm - 200.0)).abs() < 1e-9);
        // Split without labels, as for a mesh measured elsewhere.
        let mut both = a.clone();
        both.extend_from_slice(&b);
        let [x, y] = two_clusters(&both).unwrap();
        assert_eq!((x.len(), y.len()), (a.len(), b.len()));
    }

    #[test]
    fn segmentation_keeps_points_near_the_known_surface() {
        let c = Point3::new(0.0, 0.0, 0.7);
        let pts = vec![c + Vector3::x() * 0.030, c + Vector3::x() * 0.040, c];
        let (kept, out) = within_band(&pts, 0.005, |p| (p - c).norm() - 0.030);
        assert_eq!((kept.len(), out), (1, 2));
    }
}
