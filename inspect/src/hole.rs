//! A cylindrical hole's presence, diameter and position (GD&T-lite), measured
//! from the scan's points around its entry edge.
//!
//! A scanner looking into a hole sees the face around it and, obliquely, part
//! of its bore, so the hole is measured at its entry edge: in a thin slab about
//! the entry face ([`SLAB_MM`]), the rim is divided into sectors around the
//! nominal axis, each about two point spacings long, and the point nearest the
//! axis in each sector is a rim sample. A circle fitted to them (with outliers
//! beyond three robust sigmas dropped), in the plane normal to the nominal
//! axis, gives the diameter and the centre; the true position is twice the
//! centre's distance from the nominal axis (ISO 1101's ⌖, a diameter).
//!
//! **Sampling.** A rim sample on the bore's wall lies on the edge's circle; one
//! on the face lies outside it, by less than one grid diagonal (√2 s, s the
//! scan's grid spacing, [`grid_spacing_mm`]): the sample's sector, two
//! spacings long, holds a grid neighbour nearer the axis unless that one fell
//! into the hole. So every sample is between 0 and √2 s outside the edge: the
//! fitted diameter is not below the edge's (noise aside) and at most 2 √2 s
//! above it, and the centre moves by at most the samples' spread √2 s. The
//! diameter is reported as fitted, and both it and the true position (twice
//! the centre's offset) carry the sampling bound `2 √2 s`, which is the
//! decision's U (under either rule; the spec's U when that is larger under
//! guard bands, [`check_hole`]). The bound is one-sided for the diameter; it is
//! applied both ways.
//!
//! **Presence.** Points of the face found well inside the nominal bore (within
//! half its radius of the axis, in the slab) mean material where the hole
//! should be: with at least a quarter of the points such a disc would hold at
//! the scan's spacing, the hole is missing.
//!
//! ```
//! use inspect::hole::{measure_hole, HoleGeometry};
//! use nalgebra::{Point3, Vector3};
//! // Rings of face points from r = 5 mm outwards, 0.1 mm apart, on z = 0.
//! let mut pts = Vec::new();
//! for k in 0..360 {
//!     let t = (k as f64).to_radians();
//!     for j in 0..5 {
//!         let r = 0.005 + j as f64 * 1e-4;
//!         pts.push(Point3::new(0.03 + r * t.cos(), 0.02 + r * t.sin(), 0.0));
//!     }
//! }
//! let hole = HoleGeometry { centre_m: Point3::new(0.03, 0.02, 0.0), axis: Vector3::z(), diameter_mm: 10.0 };
//! let m = measure_hole(&hole, &pts, 0.1);
//! assert_eq!((m.rim_sectors, m.sectors), (72, 72));
//! assert_eq!(m.present, Some(true));
//! // The edge sampled exactly.
//! assert!((m.diameter_mm.unwrap() - 10.0).abs() < 1e-6, "{:?}", m.diameter_mm);
//! assert!(m.position_mm.unwrap() < 1e-6);
//! assert!((m.diameter_sampling_u_mm - 0.2 * 2f64.sqrt()).abs() < 1e-12);
//! ```

use nalgebra::{Matrix3, Point3, Vector3};
use scan::scene::Mesh;
use serde::Serialize;

use crate::basis::plane_basis;
use crate::spec::{Band, DecisionRule, HoleSpec, Spec};
use crate::verdict::Decision;

/// Half-thickness of the slab about the entry face that holds the rim, mm.
pub const SLAB_MM: f64 = 0.5;

/// The rim is divided into sectors about two point spacings long, at least
/// this many and at most [`MAX_SECTORS`].
pub const MIN_SECTORS: usize = 12;
pub const MAX_SECTORS: usize = 72;

/// Sectors needed with a rim sample, as a share of all: two thirds of the rim
/// (a circle fit on a shorter arc is ill-conditioned).
pub const MIN_SECTOR_SHARE: f64 = 2.0 / 3.0;

/// A nominal hole: a point on its axis in its entry face, the axis pointing
/// out of the material (towards the scanner), and its diameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HoleGeometry {
    pub centre_m: Point3<f64>,
    pub axis: Vector3<f64>,
    pub diameter_mm: f64,
}

/// What the scan says of one hole.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HoleMeasurement {
    /// `Some(false)`: material where the bore should be; `None`: the face
    /// around it was not seen well enough to tell.
    pub present: Option<bool>,
    /// Scan points of the face within half the nominal radius of the axis.
    pub points_in_bore: usize,
    /// Rim samples the circle was fitted to (after dropping outliers).
    pub rim_points: usize,
    /// Sectors holding a rim sample, of `sectors`.
    pub rim_sectors: usize,
    pub sectors: usize,
    /// The fitted diameter, mm.
    pub diameter_mm: Option<f64>,
    /// The fitted centre's offset from the nominal axis, mm, in the face plane.
    pub centre_offset_mm: Option<f64>,
    /// True position: twice the offset, mm.
    pub position_mm: Option<f64>,
    /// RMS of the rim points' radial residuals to the fitted circle, mm.
    pub fit_rms_mm: Option<f64>,
    /// The sampling bound on the diameter, mm (2 √2 s).
    pub diameter_sampling_u_mm: f64,
    /// The sampling bound on the true position, mm (2 √2 s).
    pub position_sampling_u_mm: f64,
}

/// Least-squares circle through 2-D points (mm): Kåsa's algebraic fit, then
/// Gauss–Newton on the geometric residuals. `(centre, radius)`.
fn fit_circle(p: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if p.len() < 3 {
        return None;
    }
    // Kåsa: x² + y² + D x + E y + F = 0 in least squares.
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for &[x, y] in p {
        let row = Vector3::new(x, y, 1.0);
        a += row * row.transpose();
        b -= row * (x * x + y * y);
    }
    let s = a.lu().solve(&b)?;
    let (mut cx, mut cy) = (-s[0] / 2.0, -s[1] / 2.0);
    let r2 = cx * cx + cy * cy - s[2];
    if !(r2 > 0.0) {
        return None;
    }
    let mut r = r2.sqrt();
    for _ in 0..10 {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for &[x, y] in p {
            let (dx, dy) = (x - cx, y - cy);
            let d = (dx * dx + dy * dy).sqrt().max(1e-12);
            let j = Vector3::new(-dx / d, -dy / d, -1.0);
            let res = d - r;
            jtj += j * j.transpose();
            jtr += j * res;
        }
        let step = jtj.lu().solve(&(-jtr))?;
        cx += step[0];
        cy += step[1];
        r += step[2];
        if step.norm() < 1e-9 {
            break;
        }
    }
    (r.is_finite() && r > 0.0).then_some(([cx, cy], r))
}

/// The scan's grid spacing, mm: the median length of all its triangles' edges
/// (in a grid mesh two of each triangle's three edges run along the grid, so
/// the median is the longer grid step; the first edge alone may be the
/// diagonal). 0 without triangles.
///
/// ```
/// let s = inspect::synthetic::ortho_scan(&inspect::synthetic::box_mesh([0.02, 0.02, 0.01]), -nalgebra::Vector3::z(), 0.0005);
/// assert!((inspect::hole::grid_spacing_mm(&s) - 0.5).abs() < 1e-9);
/// ```
pub fn grid_spacing_mm(mesh: &Mesh) -> f64 {
    let mut e: Vec<f64> = mesh
        .triangles
        .iter()
        .take(100_000)
        .flat_map(|t| {
            let [a, b, c] = t.map(|i| mesh.vertices_m[i as usize]);
            [(a - b).norm(), (b - c).norm(), (c - a).norm()]
        })
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if e.is_empty() {
        return 0.0;
    }
    let k = e.len() / 2;
    1e3 * *e.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Measures `hole` from scan points in the reference frame (metres; NaN
/// allowed), `spacing_mm` the scan's grid spacing ([`grid_spacing_mm`]).
pub fn measure_hole(
    hole: &HoleGeometry,
    points_m: &[Point3<f64>],
    spacing_mm: f64,
) -> HoleMeasurement {
    let s = spacing_mm.max(1e-6);
    let r_nom = 0.5 * hole.diameter_mm;
    let tau = std::f64::consts::TAU;
    let sectors = ((tau * r_nom / (2.0 * s)).floor() as usize).clamp(MIN_SECTORS, MAX_SECTORS);
    let mut out = HoleMeasurement {
        present: None,
        points_in_bore: 0,
        rim_points: 0,
        rim_sectors: 0,
        sectors,
        diameter_mm: None,
        centre_offset_mm: None,
        position_mm: None,
        fit_rms_mm: None,
        diameter_sampling_u_mm: 2.0 * std::f64::consts::SQRT_2 * s,
        position_sampling_u_mm: 2.0 * std::f64::consts::SQRT_2 * s,
    };
    let Some(axis) = hole.axis.try_normalize(0.0) else {
        return out;
    };
    let (e1, e2) = plane_basis(&axis);
    let search = (0.5 * r_nom).max(4.0 * s).max(1.0);
    // The sample nearest the axis in each sector: (radius, x, y).
    let mut nearest: Vec<Option<(f64, f64, f64)>> = vec![None; sectors];
    for p in points_m {
        if !p.coords.iter().all(|c| c.is_finite()) {
            continue;
        }
        let d = (p - hole.centre_m) * 1e3;
        if d.dot(&axis).abs() > SLAB_MM {
            continue;
        }
        let (x, y) = (d.dot(&e1), d.dot(&e2));
        let rho = x.hypot(y);
        if rho < 0.5 * r_nom {
            out.points_in_bore += 1;
        } else if rho <= r_nom + search {
            let a = y.atan2(x).rem_euclid(tau);
            let k = ((a / tau * sectors as f64) as usize).min(sectors - 1);
            if nearest[k].is_none_or(|(r, _, _)| rho < r) {
                nearest[k] = Some((rho, x, y));
            }
        }
    }
    out.rim_sectors = nearest.iter().filter(|n| n.is_some()).count();
    // The points a filled bore disc (radius r/2) would hold at this spacing.
    let disc_points = std::f64::consts::PI * (0.5 * r_nom).powi(2) / (s * s);
    if out.points_in_bore as f64 >= 0.25 * disc_points && out.points_in_bore >= 3 {
        out.present = Some(false);
        return out;
    }
    if (out.rim_sectors as f64) < MIN_SECTOR_SHARE * sectors as f64 {
        return out;
    }
    out.present = Some(true);
    let mut rim: Vec<[f64; 2]> = nearest.iter().flatten().map(|&(_, x, y)| [x, y]).collect();
    let Some(mut fit) = fit_circle(&rim) else {
        return out;
    };
    // Outliers (a stray point inside the bore) beyond three robust sigmas, but
    // never within one spacing, are dropped and the circle fitted again.
    let residual = |f: &([f64; 2], f64), p: &[f64; 2]| (p[0] - f.0[0]).hypot(p[1] - f.0[1]) - f.1;
    let mut abs: Vec<f64> = rim.iter().map(|p| residual(&fit, p).abs()).collect();
    let mid = abs.len() / 2;
    let mad = *abs.select_nth_unstable_by(mid, f64::total_cmp).1;
    let keep = (3.0 * 1.4826 * mad).max(s);
    let before = rim.len();
    rim.retain(|p| residual(&fit, p).abs() <= keep);
    if rim.len() < before {
        match fit_circle(&rim) {
            Some(f) => fit = f,
            None => return out,
        }
    }
    let ([cx, cy], r) = fit;
    out.rim_points = rim.len();
    out.fit_rms_mm = Some(
        (rim.iter().map(|p| residual(&fit, p).powi(2)).sum::<f64>() / rim.len() as f64).sqrt(),
    );
    let offset = cx.hypot(cy);
    out.diameter_mm = Some(2.0 * r);
    out.centre_offset_mm = Some(offset);
    out.position_mm = Some(2.0 * offset);
    out
}

/// One hole's line of the report: the spec, the measurement and its decision.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HoleReport {
    /// `"hole"` (the kind of feature, as `inspection.json`'s `features` lists it).
    pub kind: &'static str,
    pub name: String,
    pub nominal_diameter_mm: f64,
    pub diameter_band: Band,
    pub position_tolerance_mm: Option<f64>,
    pub measured: HoleMeasurement,
    /// The uncertainty the decision used for the diameter and the position, mm.
    pub diameter_u_mm: f64,
    pub position_u_mm: f64,
    pub decision: Decision,
    pub reason: String,
}

/// Where `v` lies against `[lo, hi]` with guard bands `u`: beyond the band
/// grown by u fails, within u of a limit is uncertain.
fn against(v: f64, lo: f64, hi: f64, u: f64) -> Decision {
    if v < lo - u || v > hi + u {
        Decision::Fail
    } else if v < lo + u || v > hi - u {
        Decision::Uncertain
    } else {
        Decision::Pass
    }
}

fn worse(a: Decision, b: Decision) -> bool {
    let rank = |d: Decision| match d {
        Decision::Pass => 0,
        Decision::Uncertain => 1,
        Decision::Fail => 2,
    };
    rank(a) > rank(b)
}

/// Decides one hole. Its uncertainty U for the diameter (the position) is the
/// sampling bound of [`HoleMeasurement`], or the spec's U when that is larger
/// under guard bands: the sampling bound applies under the simple rule too, as
/// it is a systematic limit of the scan (samples lie outside the edge, by up to
/// a grid diagonal), not the random error simple acceptance sets aside. So a
/// hole the scan's sampling cannot resolve is UNCERTAIN, never a guessed PASS
/// or FAIL.
///
/// ```
/// use inspect::hole::{check_hole, HoleGeometry, HoleMeasurement};
/// use inspect::{spec::Spec, verdict::Decision};
/// let spec = Spec::parse("units: mm\ntolerance: {minus: 0.1, plus: 0.1}\nholes:\n  - {name: bore, centre: [0, 0, 0], \
///     diameter: 10, diameter_tolerance: {minus: 0.1, plus: 0.1}, position_tolerance: 0.2}\n").unwrap();
/// let mut m = HoleMeasurement { present: Some(true), points_in_bore: 0, rim_points: 72, rim_sectors: 72, sectors: 72,
///     diameter_mm: Some(10.05), centre_offset_mm: Some(0.05), position_mm: Some(0.1), fit_rms_mm: Some(0.01),
///     diameter_sampling_u_mm: 0.02, position_sampling_u_mm: 0.03 };
/// assert_eq!(check_hole(&spec, &spec.holes[0], m.clone()).decision, Decision::Pass);
/// m.diameter_mm = Some(10.15);
/// let r = check_hole(&spec, &spec.holes[0], m.clone());
/// assert_eq!(r.decision, Decision::Fail);
/// assert!(r.reason.contains("hole `bore`: diameter 10.150 mm"), "{}", r.reason);
/// m.present = Some(false);
/// assert!(check_hole(&spec, &spec.holes[0], m).reason.contains("missing"));
/// ```
pub fn check_hole(spec: &Spec, h: &HoleSpec, m: HoleMeasurement) -> HoleReport {
    let spec_u = match spec.rule {
        DecisionRule::GuardBanded => spec.uncertainty_mm,
        DecisionRule::Simple => 0.0,
    };
    let du = spec_u.max(m.diameter_sampling_u_mm);
    let pu = spec_u.max(m.position_sampling_u_mm);
    let nominal = h.geometry.diameter_mm;
    let (decision, reason) = match (m.present, m.diameter_mm) {
        (Some(false), _) => (
            Decision::Fail,
            format!(
                "hole `{}`: missing ({} points of the face inside its nominal bore)",
                h.name, m.points_in_bore
            ),
        ),
        (None, _) | (Some(true), None) => (
            Decision::Uncertain,
            format!(
                "hole `{}`: not measured (its rim seen in {} of {} sectors, two thirds needed)",
                h.name, m.rim_sectors, m.sectors
            ),
        ),
        (Some(true), Some(d)) => {
            let dd = against(
                d,
                nominal + h.diameter_band.lower_mm,
                nominal + h.diameter_band.upper_mm,
                du,
            );
            let words_d = format!(
                "diameter {d:.3} mm against {nominal:.3} [{:+.3}, {:+.3}] mm",
                h.diameter_band.lower_mm, h.diameter_band.upper_mm
            );
            let mut worst = (dd, words_d.clone());
            let mut words = vec![words_d];
            if let (Some(t), Some(p)) = (h.position_tolerance_mm, m.position_mm) {
                let pd = against(p, f64::NEG_INFINITY, t, pu);
                let w = format!("position {p:.3} mm against its tolerance {t:.3} mm");
                if worse(pd, worst.0) {
                    worst = (pd, w.clone());
                }
                words.push(w);
            }
            match worst.0 {
                Decision::Pass => (
                    Decision::Pass,
                    format!("hole `{}`: {}", h.name, words.join(", ")),
                ),
                Decision::Fail => (
                    Decision::Fail,
                    format!("hole `{}`: {}: out of tolerance", h.name, worst.1),
                ),
                Decision::Uncertain => (
                    Decision::Uncertain,
                    format!(
                        "hole `{}`: {}: within its uncertainty (diameter U = {du:.3} mm, position U = {pu:.3} mm) of the limit",
                        h.name, worst.1
                    ),
                ),
            }
        }
    };
    HoleReport {
        kind: "hole",
        name: h.name.clone(),
        nominal_diameter_mm: nominal,
        diameter_band: h.diameter_band,
        position_tolerance_mm: h.position_tolerance_mm,
        measured: m,
        diameter_u_mm: du,
        position_u_mm: pu,
        decision,
        reason,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn a_circle_fit_recovers_an_offset_circle() {
        let p: Vec<[f64; 2]> = (0..40)
            .map(|k| {
                let t = k as f64 * 0.15;
                [1.5 + 4.0 * t.cos(), -0.5 + 4.0 * t.sin()]
            })
            .collect();
        let ([cx, cy], r) = fit_circle(&p).unwrap();
        assert!((cx - 1.5).abs() < 1e-9 && (cy + 0.5).abs() < 1e-9 && (r - 4.0).abs() < 1e-9);
    }

    #[test]
    fn a_short_arc_is_not_measured_and_a_filled_bore_is_missing() {
        let hole = HoleGeometry {
            centre_m: Point3::origin(),
            axis: Vector3::z(),
            diameter_mm: 10.0,
        };
        // A quarter of the rim only.
        let pts: Vec<Point3<f64>> = (0..90)
            .map(|k| {
                let t = (k as f64).to_radians();
                Point3::new(0.005 * t.cos(), 0.005 * t.sin(), 0.0)
            })
            .collect();
        let m = measure_hole(&hole, &pts, 0.1);
        assert_eq!((m.present, m.rim_sectors, m.sectors), (None, 18, 72));
        // A face with no hole: a 0.1 mm grid over the bore.
        let mut pts = Vec::new();
        for i in -60..=60 {
            for j in -60..=60 {
                pts.push(Point3::new(i as f64 * 1e-4, j as f64 * 1e-4, 0.0));
            }
        }
        let m = measure_hole(&hole, &pts, 0.1);
        assert_eq!(m.present, Some(false));
        assert!(m.points_in_bore > 1900, "{}", m.points_in_bore);
    }
}
