//! The VDI/VDE 2634-2 figures of a scan of a known artefact: its points are
//! segmented by the artefact's true geometry (the simulator knows it), then fitted
//! as in [`super::metrology`].
//!
//! Segmentation: a point belongs to a sphere when its distance to the true centre
//! is within [`SEGMENT_BAND_M`] of the true radius, to the plane when it is within
//! that band of the true plane. The scene holds nothing else, so a point outside
//! the band is a gross error of the scanner; those are counted
//! (`outside_segment`), not hidden, but do not enter the figure, as a user's
//! segmentation of a real scan would cut them off too.
//!
//! ```
//! use nalgebra::{Point3, Vector3};
//! use scan::metrics::artefact::{measure_artefact, SEGMENT_BAND_M};
//! use scan::scene::artefacts::Truth;
//! let c = Point3::new(0.0, 0.0, 0.7);
//! let truth = Truth::Sphere { centre_m: c, diameter_m: 0.060 };
//! // Two great circles of 36 points each, on the sphere.
//! let mut pts: Vec<_> = (0..36)
//!     .flat_map(|k| {
//!         let a = f64::from(k).to_radians() * 10.0;
//!         [Vector3::new(a.cos(), a.sin(), 0.0), Vector3::new(a.cos(), 0.0, a.sin())]
//!     })
//!     .map(|d| c + d * 0.030)
//!     .collect();
//! pts.push(c + Vector3::new(0.0, 0.0, -0.05)); // 20 mm off the surface
//! let m = measure_artefact(&truth, &pts, SEGMENT_BAND_M).unwrap();
//! assert_eq!((m.points, m.outside_segment), (72, 1));
//! assert!(m.figure("PS_mm").unwrap().abs() < 1e-9);
//! ```

use std::collections::BTreeMap;

use nalgebra::Point3;
use serde::Serialize;

use super::metrology::{
    ball_bar_figures, plane_figures, sphere_figures, within_band, BallBarFigures, PlaneFigures,
    SphereFigures, MAX_REJECTED_FRACTION,
};
use crate::scene::artefacts::Truth;
use crate::{Error, Result};

/// Half-width of the segmentation band around the true surface, metres (5 mm).
pub const SEGMENT_BAND_M: f64 = 0.005;

/// Fewest segmented points a figure is taken from (per sphere).
pub const MIN_POINTS: usize = 20;

/// The fitted figures of one artefact.
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(untagged)]
pub enum ArtefactFigures {
    Sphere(SphereFigures),
    BallBar(BallBarFigures),
    Plane(PlaneFigures),
}

/// One artefact scan's figures.
#[derive(Clone, Debug, Serialize)]
pub struct ArtefactMeasurement {
    /// Named figures, mm: `PF_mm`, `PS_mm` (sphere), `SD_mm` (ball bar), `F_mm` (plane).
    pub figures: BTreeMap<&'static str, f64>,
    /// Points used (both spheres for a ball bar).
    pub points: usize,
    /// Points rejected by the 0.3 % rule.
    pub rejected: usize,
    /// Points outside the segmentation band (gross errors; not in the figure).
    pub outside_segment: usize,
    pub fit: ArtefactFigures,
}

impl ArtefactMeasurement {
    /// The figure called `name` (e.g. `PF_mm`).
    pub fn figure(&self, name: &str) -> Option<f64> {
        self.figures.get(name).copied()
    }
}

fn enough(what: &str, points: &[Point3<f64>]) -> Result<()> {
    if points.len() < MIN_POINTS {
        return Err(Error::invalid(
            what,
            format!(
                "{} points within {} mm of the true surface, fewer than {MIN_POINTS}: the artefact is \
                 not seen (outside the working volume, or the scan failed)",
                points.len(),
                SEGMENT_BAND_M * 1e3
            ),
        ));
    }
    Ok(())
}

/// The figures of `truth` from `points` (same frame, metres), segmented within
/// `band_m` of the true surface, with up to 0.3 % of each fit's points rejected.
pub fn measure_artefact(
    truth: &Truth,
    points: &[Point3<f64>],
    band_m: f64,
) -> Result<ArtefactMeasurement> {
    match *truth {
        Truth::Sphere {
            centre_m,
            diameter_m,
        } => {
            let (seg, out) =
                within_band(points, band_m, |p| (p - centre_m).norm() - diameter_m / 2.0);
            enough("sphere", &seg)?;
            let s = sphere_figures(&seg, Some(diameter_m), MAX_REJECTED_FRACTION)?;
            Ok(ArtefactMeasurement {
                figures: BTreeMap::from([
                    ("PF_mm", s.form_error_mm),
                    ("PS_mm", s.size_error_mm.unwrap_or(f64::NAN)),
                ]),
                points: s.points,
                rejected: s.rejected,
                outside_segment: out,
                fit: ArtefactFigures::Sphere(s),
            })
        }
        Truth::BallBar {
            centres_m,
            diameter_m,
            length_m,
        } => {
            let seg = centres_m
                .map(|c| within_band(points, band_m, |p| (p - c).norm() - diameter_m / 2.0).0);
            enough("ball bar sphere 1", &seg[0])?;
            enough("ball bar sphere 2", &seg[1])?;
            let f = ball_bar_figures(
                [&seg[0], &seg[1]],
                Some(diameter_m),
                Some(length_m),
                MAX_REJECTED_FRACTION,
            )?;
            Ok(ArtefactMeasurement {
                figures: BTreeMap::from([("SD_mm", f.spacing_error_mm.unwrap_or(f64::NAN))]),
                points: f.spheres[0].points + f.spheres[1].points,
                rejected: f.spheres[0].rejected + f.spheres[1].rejected,
                outside_segment: points.len() - seg[0].len() - seg[1].len(),
                fit: ArtefactFigures::BallBar(f),
            })
        }
        Truth::Plane { point_m, normal } => {
            let (seg, out) = within_band(points, band_m, |p| (p - point_m).dot(&normal));
            enough("plane", &seg)?;
            let f = plane_figures(&seg, MAX_REJECTED_FRACTION)?;
            Ok(ArtefactMeasurement {
                figures: BTreeMap::from([("F_mm", f.flatness_error_mm)]),
                points: f.points,
                rejected: f.rejected,
                outside_segment: out,
                fit: ArtefactFigures::Plane(f),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn a_plane_scan_with_a_gross_error_counts_it_outside() {
        let truth = Truth::Plane {
            point_m: Point3::new(0.0, 0.0, 0.7),
            normal: -Vector3::z_axis(),
        };
        let mut pts: Vec<_> = (0..100)
            .map(|i| Point3::new(f64::from(i % 10) * 0.01, f64::from(i / 10) * 0.01, 0.7))
            .collect();
        pts.push(Point3::new(0.0, 0.0, 0.69)); // 10 mm in front
        let m = measure_artefact(&truth, &pts, SEGMENT_BAND_M).unwrap();
        assert_eq!((m.points, m.outside_segment), (100, 1));
        assert!(m.figure("F_mm").unwrap() < 1e-9);
    }

    #[test]
    fn an_artefact_not_seen_is_an_error_naming_it() {
        let truth = Truth::Sphere {
            centre_m: Point3::new(0.0, 0.0, 0.7),
            diameter_m: 0.06,
        };
        let e = measure_artefact(&truth, &[Point3::new(0.0, 0.0, 0.3)], SEGMENT_BAND_M)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sphere") && e.contains("not seen"), "{e}");
    }
}
