//! Alignment of a scan to the reference: coarse starts (a pose guess, or, with
//! none, many rotations about the centroids), then point-to-plane ICP with a
//! Tukey kernel, annealing and trimming; with the scan's normals, a fine
//! correspondence whose normals face opposite ways is left out.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6};
use rayon::prelude::*;
use serde::Serialize;

use crate::reference::Reference;
use crate::{Error, Result};

/// Alignment settings.
#[derive(Clone, Debug)]
pub struct AlignParams {
    /// Fine ICP iterations at most.
    pub max_iterations: usize,
    /// Share of correspondences kept (closest first) in each iteration.
    pub trim_keep: f64,
    /// Lower bound of the Tukey kernel's width, metres (the width is
    /// 4.685 × the residuals' robust sigma, at least this).
    pub min_kernel_m: f64,
    /// Scan points used for ICP at most (evenly subsampled); deviation uses all.
    pub max_points: usize,
    /// A scan point within this distance of the reference counts as overlapping.
    pub overlap_distance_m: f64,
    /// Rotational starts without a pose guess (super-Fibonacci samples of SO(3)).
    pub starts: usize,
    /// Converged when an iteration moves the scan by less than this (metres at
    /// the scan's radius, rotation and translation together).
    pub converged_step_m: f64,
}

impl Default for AlignParams {
    fn default() -> Self {
        AlignParams {
            max_iterations: 60,
            trim_keep: 0.9,
            min_kernel_m: 20e-6,
            max_points: 20_000,
            overlap_distance_m: 1e-3,
            starts: 96,
            converged_step_m: 0.1e-6,
        }
    }
}

/// The result of an alignment.
#[derive(Clone, Debug, Serialize)]
pub struct Alignment {
    /// Maps scan points into the reference frame.
    #[serde(serialize_with = "ser_iso")]
    pub reference_from_scan: Isometry3<f64>,
    /// RMS point-to-plane residual of the kept correspondences, mm.
    pub rms_mm: f64,
    /// Share of scan points within `overlap_distance_m` of the reference.
    pub overlap: f64,
    pub converged: bool,
    pub iterations: usize,
    /// Coarse starts tried (1 with a pose guess).
    pub starts: usize,
    /// With RPS datums in the spec: each datum after the alignment on them
    /// ([`crate::rps`]); `reference_from_scan` is then theirs, `rms_mm` and
    /// `overlap` the best fit's.
    pub datums: Vec<crate::rps::DatumReport>,
}

fn ser_iso<S: serde::Serializer>(iso: &Isometry3<f64>, s: S) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&matrix_rows(iso), s)
}

/// The 4 × 4 homogeneous matrix of `iso`, row by row.
///
/// ```
/// let iso = nalgebra::Isometry3::translation(1.0, 2.0, 3.0);
/// let m = inspect::align::matrix_rows(&iso);
/// assert_eq!(m[0], [1.0, 0.0, 0.0, 1.0]);
/// assert_eq!(m[3], [0.0, 0.0, 0.0, 1.0]);
/// ```
pub fn matrix_rows(iso: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = iso.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

/// `n` rotations spread evenly over SO(3) (Alexa 2022, super-Fibonacci spirals).
///
/// ```
/// let r = inspect::align::spread_rotations(64);
/// assert_eq!(r.len(), 64);
/// // Every rotation has a neighbour within 60°: the set covers SO(3).
/// let worst = (0..2000).map(|k| {
///     let q = nalgebra::UnitQuaternion::from_euler_angles(k as f64 * 0.7, k as f64 * 1.3, k as f64 * 0.1);
///     r.iter().map(|p| p.angle_to(&q)).fold(f64::MAX, f64::min)
/// }).fold(0.0, f64::max);
/// assert!(worst < 60f64.to_radians(), "{}", worst.to_degrees());
/// ```
pub fn spread_rotations(n: usize) -> Vec<UnitQuaternion<f64>> {
    let phi = 2f64.sqrt();
    let psi = 1.533_751_168_755_204_3;
    (0..n)
        .map(|i| {
            let s = i as f64 + 0.5;
            let (r, big_r) = ((s / n as f64).sqrt(), (1.0 - s / n as f64).sqrt());
            let (a, b) = (
                std::f64::consts::TAU * s / phi,
                std::f64::consts::TAU * s / psi,
            );
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                big_r * b.cos(),
                r * a.sin(),
                r * a.cos(),
                big_r * b.sin(),
            ))
        })
        .collect()
}

/// Every `k`-th point so that at most `max` remain.
fn subsample<T: Copy>(points: &[T], max: usize) -> Vec<T> {
    let step = points.len().div_ceil(max.max(1)).max(1);
    points.iter().step_by(step).copied().collect()
}

fn centroid(points: &[Point3<f64>]) -> Point3<f64> {
    let s: Vector3<f64> = points.iter().map(|p| p.coords).sum();
    Point3::from(s / points.len().max(1) as f64)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let k = v.len() / 2;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// One ICP run's state.
struct Icp {
    iso: Isometry3<f64>,
    rms_m: f64,
    converged: bool,
    iterations: usize,
    /// Share of the last iteration's correspondences left out for facing
    /// opposite ways.
    opposed: f64,
}

/// A fine-stage correspondence is left out if the scan point's normal and the
/// reference face's are more than 120° apart (cosine below this): a face's
/// points are not pulled onto the face behind it (a plate's top onto its
/// bottom). Faces at right angles still pair, as the closest point of a wall
/// point away from its wall may be on the face next to it.
pub const NORMAL_COMPATIBLE_COS: f64 = -0.5;

/// Each fine iteration's annealing distance is this share of the one before.
pub const ANNEAL_RATE: f64 = 0.8;

/// Point-to-plane ICP from `start`. `robust`: Tukey kernel (fine stage) or
/// plain least squares (coarse stage); both trimmed.
///
/// The fine stage anneals: it starts with every correspondence kept (up to
/// the first iteration's farthest), and a kernel that wide, and narrows both by [`ANNEAL_RATE`] per iteration down to the trimmed share and
/// the residuals' own kernel. Without that, a part whose large face fits
/// before its small ones (a plate, whose walls alone fix its turn in its
/// plane) converges with the small faces trimmed and down-weighted, and the
/// pose they alone fix stays where the start put it. It converges only once
/// the annealing is over.
fn icp(
    reference: &Reference,
    points: &[Point3<f64>],
    normals: Option<&[Vector3<f64>]>,
    start: Isometry3<f64>,
    iterations: usize,
    robust: bool,
    p: &AlignParams,
) -> Icp {
    let normals = normals.filter(|_| robust);
    let gate = reference.diagonal_m();
    let radius = {
        let c = centroid(points);
        points
            .iter()
            .map(|q| (q - c).norm())
            .fold(0.0, f64::max)
            .max(1e-6)
    };
    let mut iso = start;
    let mut state = Icp {
        iso,
        rms_m: f64::INFINITY,
        converged: false,
        iterations: 0,
        opposed: 0.0,
    };
    let mut anneal_m: Option<f64> = None;
    for it in 0..iterations {
        // Correspondences: (point in the reference frame, unit normal, residual,
        // distance), or None for a pair whose normals face opposite ways.
        let all: Vec<Option<(Point3<f64>, Vector3<f64>, f64, f64)>> = points
            .par_iter()
            .enumerate()
            .filter_map(|(i, s)| {
                let q = iso.transform_point(s);
                let c = reference.closest(&q, gate)?;
                let n = reference.normals[c.triangle as usize];
                if let Some(ns) = normals.map(|v| v[i]) {
                    if ns != Vector3::zeros() && (iso.rotation * ns).dot(&n) < NORMAL_COMPATIBLE_COS
                    {
                        return Some(None);
                    }
                }
                Some(Some((
                    q,
                    n,
                    n.dot(&(q - c.point_m)),
                    (q - c.point_m).norm(),
                )))
            })
            .collect();
        let opposed = all.iter().filter(|c| c.is_none()).count();
        let corr: Vec<(Point3<f64>, Vector3<f64>, f64, f64)> = all.into_iter().flatten().collect();
        state.opposed = opposed as f64 / (opposed + corr.len()).max(1) as f64;
        if corr.len() < 6 {
            break;
        }
        let mut d: Vec<f64> = corr.iter().map(|c| c.3).collect();
        let k = ((d.len() as f64 * p.trim_keep) as usize).clamp(1, d.len() - 1);
        let cut = *d.select_nth_unstable_by(k, f64::total_cmp).1;
        let anneal = if robust {
            // The first iteration keeps every correspondence: a face whose
            // points start farthest (the one that alone fixes a direction) must
            // be in before the trimming narrows.
            let farthest = d.iter().copied().fold(0.0, f64::max);
            let a = anneal_m.map_or(farthest, |a| a * ANNEAL_RATE);
            anneal_m = Some(a);
            a
        } else {
            0.0
        };
        let kept: Vec<_> = corr.iter().filter(|c| c.3 <= cut.max(anneal)).collect();
        let mut abs_r: Vec<f64> = kept.iter().map(|c| c.2.abs()).collect();
        let sigma = 1.4826 * median(&mut abs_r);
        let width = (4.685 * sigma).max(p.min_kernel_m).max(anneal);
        let centre = centroid(&kept.iter().map(|c| c.0).collect::<Vec<_>>());
        let (mut a, mut b) = (Matrix6::<f64>::zeros(), Vector6::<f64>::zeros());
        let (mut sum_r2, mut count) = (0.0, 0usize);
        for &&(q, n, r, _) in &kept {
            sum_r2 += r * r;
            count += 1;
            let w = if robust {
                let u = r / width;
                if u.abs() >= 1.0 {
                    continue;
                }
                (1.0 - u * u).powi(2)
            } else {
                1.0
            };
            let x = q - centre;
            let j = Vector6::new(x.cross(&n).x, x.cross(&n).y, x.cross(&n).z, n.x, n.y, n.z);
            a += w * j * j.transpose();
            b += w * j * r;
        }
        state.rms_m = (sum_r2 / count.max(1) as f64).sqrt();
        state.iterations = it + 1;
        // Damping keeps a plane-only scan (in-plane translation free) solvable.
        let damp = 1e-9 * a.trace().max(1e-30);
        let a = a + Matrix6::identity() * damp;
        let Some(step) = a.cholesky().map(|c| c.solve(&(-b))) else {
            break;
        };
        let w = Vector3::new(step[0], step[1], step[2]);
        let t = Vector3::new(step[3], step[4], step[5]);
        let rot = UnitQuaternion::from_scaled_axis(w);
        let c = centre.coords;
        let delta = Translation3::from(c + t) * rot * Translation3::from(-c);
        iso = delta * iso;
        state.iso = iso;
        if w.norm() * radius + t.norm() < p.converged_step_m && anneal <= p.min_kernel_m {
            state.converged = true;
            break;
        }
    }
    state
}

/// Mean of min(d, τ)² over the points: a robust alignment score (lower is
/// better) that rewards both overlap and fit.
fn score(reference: &Reference, points: &[Point3<f64>], iso: &Isometry3<f64>, tau: f64) -> f64 {
    points
        .iter()
        .map(|s| {
            reference
                .closest(&iso.transform_point(s), tau)
                .map_or(tau * tau, |c| c.signed_m.powi(2))
        })
        .sum::<f64>()
        / points.len().max(1) as f64
}

/// Aligns `scan_points` (scan frame, metres) to the reference. With
/// `reference_from_scan_guess`, ICP starts there; without, from
/// [`AlignParams::starts`] rotations about the centroids, the best few refined.
pub fn align(
    reference: &Reference,
    scan_points: &[Point3<f64>],
    reference_from_scan_guess: Option<Isometry3<f64>>,
    p: &AlignParams,
) -> Result<Alignment> {
    align_oriented(reference, scan_points, None, reference_from_scan_guess, p)
}

/// [`align`], with the scan points' normals (`scan_normals[i]` of
/// `scan_points[i]`, zero for unknown): the fine stages then leave out
/// correspondences whose normals face opposite ways ([`NORMAL_COMPATIBLE_COS`]).
/// The normals face the scanner (as `grid_mesh` and
/// [`crate::synthetic::ortho_scan`] wind their triangles); should most of the
/// last fine iteration's correspondences face opposite ways (a mesh wound the
/// other way), the fine alignment is run again with them flipped, and the run
/// with fewer such correspondences is kept.
pub fn align_oriented(
    reference: &Reference,
    scan_points: &[Point3<f64>],
    scan_normals: Option<&[Vector3<f64>]>,
    reference_from_scan_guess: Option<Isometry3<f64>>,
    p: &AlignParams,
) -> Result<Alignment> {
    let normals_given = scan_normals.filter(|n| n.len() == scan_points.len());
    let (finite, finite_normals): (Vec<Point3<f64>>, Vec<Vector3<f64>>) = scan_points
        .iter()
        .enumerate()
        .filter(|(_, q)| q.coords.iter().all(|c| c.is_finite()))
        .map(|(i, q)| (*q, normals_given.map_or(Vector3::zeros(), |n| n[i])))
        .unzip();
    if finite.len() < 6 {
        return Err(Error::BadScan(format!(
            "{} finite points; alignment needs at least 6",
            finite.len()
        )));
    }
    let fine_points = subsample(&finite, p.max_points);
    let fine_normals = normals_given.map(|_| subsample(&finite_normals, p.max_points));
    let starts: Vec<Isometry3<f64>> = match reference_from_scan_guess {
        Some(g) => vec![g],
        None => {
            let (cs, cr) = (centroid(&finite), reference.centroid_m());
            spread_rotations(p.starts)
                .into_iter()
                .map(|r| Translation3::from(cr.coords) * r * Translation3::from(-cs.coords))
                .collect()
        }
    };
    let best = if starts.len() == 1 {
        starts[0]
    } else {
        let coarse = subsample(&finite, 300);
        let tau = 0.02 * reference.diagonal_m();
        let mut ranked: Vec<(f64, Isometry3<f64>)> = starts
            .par_iter()
            .map(|s| {
                let r = icp(reference, &coarse, None, *s, 12, false, p);
                (score(reference, &coarse, &r.iso, tau), r.iso)
            })
            .collect();
        ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
        let more = subsample(&finite, 1500);
        let more_normals = normals_given.map(|_| subsample(&finite_normals, 1500));
        let tau = p.overlap_distance_m * 3.0;
        ranked
            .par_iter()
            .take(6)
            .map(|(_, s)| {
                let r = icp(reference, &more, more_normals.as_deref(), *s, 30, true, p);
                (score(reference, &more, &r.iso, tau), r.iso)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(starts[0], |x| x.1)
    };
    let run = |n: Option<&[Vector3<f64>]>| {
        icp(reference, &fine_points, n, best, p.max_iterations, true, p)
    };
    let mut fine = run(fine_normals.as_deref());
    if fine.opposed > 0.5 {
        let flipped: Option<Vec<Vector3<f64>>> =
            fine_normals.map(|n| n.iter().map(|v| -v).collect());
        let other = run(flipped.as_deref());
        if other.opposed < fine.opposed {
            fine = other;
        }
    }
    let within = finite
        .par_iter()
        .filter(|s| {
            reference
                .closest(&fine.iso.transform_point(s), p.overlap_distance_m)
                .is_some()
        })
        .count();
    Ok(Alignment {
        reference_from_scan: fine.iso,
        rms_mm: fine.rms_m * 1e3,
        overlap: within as f64 / finite.len() as f64,
        converged: fine.converged,
        iterations: fine.iterations,
        starts: starts.len(),
        datums: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::synthetic::{ortho_scan, stepped_block};

    /// A part seen obliquely (three faces), the scan moved by a known transform.
    fn setup() -> (Reference, Vec<Point3<f64>>, Isometry3<f64>) {
        let cad = stepped_block(0.06, 0.04, 0.03, 0.015);
        let scan = ortho_scan(&cad, Vector3::new(0.4, 0.5, -1.0), 0.0008);
        let scan_from_reference =
            Isometry3::new(Vector3::new(0.01, -0.02, 0.7), Vector3::new(0.3, -0.5, 0.9));
        let pts = scan
            .vertices_m
            .iter()
            .map(|p| scan_from_reference.transform_point(p))
            .collect();
        (
            Reference::from_mesh(cad).unwrap(),
            pts,
            scan_from_reference.inverse(),
        )
    }

    fn error_m(a: &Isometry3<f64>, b: &Isometry3<f64>, pts: &[Point3<f64>]) -> f64 {
        pts.iter()
            .map(|p| (a.transform_point(p) - b.transform_point(p)).norm())
            .fold(0.0, f64::max)
    }

    #[test]
    fn icp_recovers_a_known_transform_from_a_5mm_5deg_guess() {
        let (r, pts, truth) = setup();
        let off = Isometry3::new(
            Vector3::new(0.004, -0.003, 0.002),
            Vector3::new(0.05, -0.06, 0.04),
        );
        let a = align(&r, &pts, Some(off * truth), &AlignParams::default()).unwrap();
        // Exact samples of the surface: the residual is rounding only; every
        // point lands within 1 µm of where the true transform puts it.
        assert!(a.converged, "{a:?}");
        assert!(a.rms_mm < 1e-3, "{a:?}");
        assert!(a.overlap > 0.999, "{a:?}");
        let e = error_m(&a.reference_from_scan, &truth, &pts);
        assert!(e < 1e-6, "max point error {e} m");
    }

    #[test]
    fn multi_start_finds_the_pose_without_a_guess() {
        let (r, pts, truth) = setup();
        let a = align(&r, &pts, None, &AlignParams::default()).unwrap();
        let e = error_m(&a.reference_from_scan, &truth, &pts);
        assert!(e < 1e-6, "max point error {e} m, {a:?}");
        assert_eq!(a.starts, AlignParams::default().starts);
    }

    #[test]
    fn too_few_finite_points_is_a_scan_error() {
        let (r, _, _) = setup();
        let nan = vec![Point3::new(f64::NAN, 0.0, 0.0); 100];
        let e = align(&r, &nan, None, &AlignParams::default()).unwrap_err();
        assert!(matches!(e, Error::BadScan(_)), "{e}");
        assert!(e.to_string().contains("0 finite points"));
    }
}
