//! RPS (3-2-1) alignment on datum regions: after the best fit, the scan is
//! moved so that its points on the primary datum fit that face of the CAD, then,
//! with what the primary fixes held, those on the secondary, then the tertiary.
//! A planar primary fixes 3 degrees of freedom (its normal's translation and the
//! two tilts), a planar secondary 2, a planar tertiary the last 1: the 3-2-1 of
//! a fixture's locators. Deviations elsewhere are then measured from the datums,
//! as a drawing dimensions them, instead of being spread by a best fit.
//!
//! Each step is a point-to-plane least-squares problem (as the ICP's, linearised
//! about the datum points' centroid) solved lexicographically: the primary's
//! normal equations in the directions they constrain (eigenvalues above
//! [`CONSTRAINED_EIGEN_SHARE`] of the largest), the secondary's in what the
//! primary left free, the tertiary's in what both left.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6};
use rayon::prelude::*;
use serde::Serialize;

use crate::reference::{Closest, Reference};
use crate::region_map::RegionMap;
use crate::spec::Region;
use crate::{Error, Result};

/// A direction of the 6-DOF step counts as constrained by a datum when its
/// eigenvalue is at least this share of the largest of the problem (rotations
/// in metres at the datum points' radius, so all six are of one scale).
pub const CONSTRAINED_EIGEN_SHARE: f64 = 1e-4;

/// A datum needs at least this many scan points.
pub const MIN_DATUM_POINTS: usize = 20;

/// Iterations of the datum alignment at most; it stops earlier when a step
/// moves the scan by less than 0.01 µm.
pub const MAX_ITERATIONS: usize = 30;

/// Correspondences farther than this from the CAD (metres) are not used.
pub const GATE_M: f64 = 2e-3;

/// One datum as aligned.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DatumReport {
    pub name: String,
    /// Scan points inside the datum's box (after the best fit).
    pub points: usize,
    /// Degrees of freedom this datum fixed (3, 2, 1 for planes in 3-2-1).
    pub fixed_dof: usize,
    /// RMS point-to-plane residual of its points after the alignment, mm.
    pub rms_mm: f64,
}

/// Each point under `iso` with its closest CAD point within the gate: one
/// query per point, which every datum's membership and rows then share.
fn closest_all(
    reference: &Reference,
    points: &[Point3<f64>],
    iso: &Isometry3<f64>,
) -> Vec<Option<(Point3<f64>, Closest)>> {
    points
        .par_iter()
        .map(|s| {
            let q = iso.transform_point(s);
            reference.closest(&q, GATE_M).map(|c| (q, c))
        })
        .collect()
}

/// Whether a point (with its closest CAD point) lies in datum region `region`.
fn in_region(map: &RegionMap, region: usize, hit: &(Point3<f64>, Closest)) -> bool {
    map.contains(region, &hit.0, Some(hit.1.triangle))
}

/// Point-to-plane rows of the points of `region` among `hits`: (J, r), the
/// rotation part of J divided by `radius_m` (so a step's rotation is in metres
/// at that radius, comparable with its translation).
fn rows(
    reference: &Reference,
    hits: &[Option<(Point3<f64>, Closest)>],
    map: &RegionMap,
    region: usize,
    centre: &Point3<f64>,
    radius_m: f64,
) -> Vec<(Vector6<f64>, f64)> {
    hits.iter()
        .flatten()
        .filter(|h| in_region(map, region, h))
        .map(|(q, c)| {
            let n = reference.normals[c.triangle as usize];
            let x = (q - centre).cross(&n) / radius_m;
            (
                Vector6::new(x.x, x.y, x.z, n.x, n.y, n.z),
                n.dot(&(q - c.point_m)),
            )
        })
        .collect()
}

/// Orthonormal vectors of the (scaled) 6-D step space.
type Basis = Vec<Vector6<f64>>;

/// Solves `a x = -b` within `free` (orthonormal vectors), in the directions of
/// `free` that `a` constrains; returns the step and the remaining free basis
/// and how many directions it fixed.
fn solve_within(
    a: &Matrix6<f64>,
    b: &Vector6<f64>,
    free: &Basis,
    scale: f64,
) -> (Vector6<f64>, Basis, usize) {
    let k = free.len();
    if k == 0 {
        return (Vector6::zeros(), Vec::new(), 0);
    }
    // The problem restricted to `free`: a_r = Fᵀ a F (k × k), b_r = Fᵀ b.
    let f = nalgebra::DMatrix::from_fn(6, k, |r, c| free[c][r]);
    let a_dyn = nalgebra::DMatrix::from_fn(6, 6, |r, c| a[(r, c)]);
    let b_dyn = nalgebra::DVector::from_fn(6, |r, _| b[r]);
    let a_r = f.transpose() * &a_dyn * &f;
    let b_r = f.transpose() * &b_dyn;
    let eig = a_r.symmetric_eigen();
    let mut step = nalgebra::DVector::zeros(k);
    let mut remaining = Vec::new();
    let mut fixed = 0;
    for i in 0..k {
        let v = eig.eigenvectors.column(i).into_owned();
        let lambda = eig.eigenvalues[i];
        let in_full = &f * &v;
        let dir = Vector6::from_fn(|r, _| in_full[r]);
        if lambda > CONSTRAINED_EIGEN_SHARE * scale {
            step -= &v * (v.dot(&b_r) / lambda);
            fixed += 1;
        } else {
            remaining.push(dir);
        }
    }
    let full = &f * step;
    (Vector6::from_fn(|r, _| full[r]), remaining, fixed)
}

/// Aligns on `datums` (indices into `regions`, bound in `map`; primary first)
/// from `start` (the best fit):
/// the new reference_from_scan and a report per datum. Fails, naming the
/// datum, when one has fewer than [`MIN_DATUM_POINTS`] scan points or fixes no
/// degree of freedom that the datums before it left free.
pub fn align_on_datums(
    reference: &Reference,
    scan_points: &[Point3<f64>],
    map: &RegionMap,
    regions: &[Region],
    datums: &[usize],
    start: Isometry3<f64>,
) -> Result<(Isometry3<f64>, Vec<DatumReport>)> {
    let finite: Vec<Point3<f64>> = scan_points
        .iter()
        .filter(|p| p.coords.iter().all(|c| c.is_finite()))
        .copied()
        .collect();
    let mut iso = start;
    let mut hits = closest_all(reference, &finite, &iso);
    let counts: Vec<usize> = datums
        .iter()
        .map(|&k| {
            hits.iter()
                .flatten()
                .filter(|h| in_region(map, k, h))
                .count()
        })
        .collect();
    for (&k, &n) in datums.iter().zip(&counts) {
        if n < MIN_DATUM_POINTS {
            return Err(Error::Alignment(format!(
                "datum `{}` holds {n} scan points after the best fit ({MIN_DATUM_POINTS} needed): \
                 the scan does not measure it, so the part cannot be aligned on its datums",
                regions[k].name
            )));
        }
    }
    let mut fixed = vec![0usize; datums.len()];
    for iteration in 0..MAX_ITERATIONS {
        if iteration > 0 {
            hits = closest_all(reference, &finite, &iso);
        }
        let all: Vec<Point3<f64>> = hits
            .iter()
            .flatten()
            .filter(|h| datums.iter().any(|&k| in_region(map, k, h)))
            .map(|h| h.0)
            .collect();
        let centre = Point3::from(
            all.iter().map(|p| p.coords).sum::<Vector3<f64>>() / all.len().max(1) as f64,
        );
        let radius = all
            .iter()
            .map(|p| (p - centre).norm())
            .fold(0.0, f64::max)
            .max(1e-6);
        let systems: Vec<(Matrix6<f64>, Vector6<f64>)> = datums
            .iter()
            .map(|&k| {
                let rows = rows(reference, &hits, map, k, &centre, radius);
                let mut a = Matrix6::zeros();
                let mut b = Vector6::zeros();
                for (j, res) in &rows {
                    a += j * j.transpose();
                    b += j * *res;
                }
                // Per point, so that a datum's weight does not grow with its area.
                let n = rows.len().max(1) as f64;
                (a / n, b / n)
            })
            .collect();
        let scale = systems
            .iter()
            .map(|(a, _)| a.symmetric_eigenvalues().max())
            .fold(0.0, f64::max)
            .max(1e-30);
        let mut free: Basis = (0..6)
            .map(|i| Vector6::from_fn(|r, _| f64::from(u8::from(r == i))))
            .collect();
        let mut step = Vector6::zeros();
        for (k, (a, b)) in systems.iter().enumerate() {
            // The datums before fixed their directions at `step`: this one's
            // residuals there are b + a step.
            let (x, rest, n) = solve_within(a, &(b + a * step), &free, scale);
            step += x;
            free = rest;
            fixed[k] = n;
        }
        if let Some(k) = fixed.iter().position(|&n| n == 0) {
            return Err(Error::Alignment(format!(
                "datum `{}` fixes no degree of freedom the datums before it left free \
                 (parallel to them?): choose datums that hold the part 3-2-1",
                regions[datums[k]].name
            )));
        }
        let w = Vector3::new(step[0], step[1], step[2]) / radius;
        let t = Vector3::new(step[3], step[4], step[5]);
        let rot = UnitQuaternion::from_scaled_axis(w);
        let c = centre.coords;
        iso = Translation3::from(c + t) * rot * Translation3::from(-c) * iso;
        if w.norm() * radius + t.norm() < 1e-8 {
            break;
        }
    }
    let hits = closest_all(reference, &finite, &iso);
    let reports = datums
        .iter()
        .zip(&fixed)
        .map(|(&k, &dof)| {
            let res: Vec<f64> = rows(reference, &hits, map, k, &Point3::origin(), 1.0)
                .iter()
                .map(|(_, res)| *res)
                .collect();
            DatumReport {
                name: regions[k].name.clone(),
                points: res.len(),
                fixed_dof: dof,
                rms_mm: 1e3
                    * (res.iter().map(|x| x * x).sum::<f64>() / res.len().max(1) as f64).sqrt(),
            }
        })
        .collect();
    Ok((iso, reports))
}
