//! One inspection, end to end: align, deviate, classify, find defects,
//! measure coverage, decide. The result serialises as `inspection.json`.

use nalgebra::{Isometry3, Point3};
use scan::scene::Mesh;
use serde::Serialize;

use crate::align::{align_oriented, AlignParams, Alignment};
use crate::coverage::{covered_share, surface_samples_indexed, PointGrid};
use crate::defects::{boundary_band, classify, find_defects, Defect, DefectParams, PointClass};
use crate::deviation::{signed_deviations_and_triangles, stats, DeviationStats};
use crate::filter::smooth_deviations;
use crate::hole::{check_hole, measure_hole, HoleReport};
use crate::reference::Reference;
use crate::region_map::RegionMap;
use crate::spec::{Band, DecisionRule, Spec};
use crate::verdict::{decide, Decision, RegionCheck};
use crate::{Error, Result};

/// Out-of-tolerance points this many filter radii apart belong to one defect
/// (bridging pinholes and the points left out around them).
pub const LINK_FILTER_RADII: f64 = 2.0;

/// About this many reference samples measure coverage at most.
pub const COVERAGE_SAMPLES: f64 = 200_000.0;

/// Inspection settings beyond the spec.
#[derive(Clone, Debug)]
pub struct InspectOptions {
    pub align: AlignParams,
    /// Where the scan sits relative to the reference, if known (the fixture).
    pub reference_from_scan_guess: Option<Isometry3<f64>>,
    /// Rings of scan vertices at mesh boundaries (silhouettes, holes; pinholes
    /// one ring less) that join defects but cannot make one alone.
    pub boundary_rings: usize,
    /// Below this overlap after alignment the scan is refused as not of this
    /// reference (or not near the pose guess).
    pub min_overlap: f64,
    /// The scanner's standard uncertainty (k = 1, mm) of each scan vertex, in the
    /// order of `scan.vertices_m` (NaN where unknown), e.g. from the cloud's
    /// `uncertainty` field. With `decision_rule: guard_banded` a point's expanded
    /// uncertainty is then the larger of the spec's U and 2σ of the point: the
    /// conformance zone shrinks where the scanner measured worse. Conservative for
    /// filtered deviations, which average several points.
    pub vertex_sigma_mm: Option<Vec<f64>>,
}

impl Default for InspectOptions {
    fn default() -> Self {
        InspectOptions {
            align: AlignParams::default(),
            reference_from_scan_guess: None,
            boundary_rings: 2,
            min_overlap: 0.5,
            vertex_sigma_mm: None,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct CoverageReport {
    /// Covered share of the whole reference surface (one view sees part of it).
    pub reference_share: f64,
    /// A reference point is covered with a scan point this near, mm.
    pub radius_mm: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct RegionReport {
    pub name: String,
    pub critical: bool,
    pub band: Band,
    pub coverage: Option<f64>,
    pub min_coverage: Option<f64>,
    pub points: usize,
    pub in_tolerance_share: Option<f64>,
    pub max_abs_mm: Option<f64>,
    /// The measurement's expanded uncertainty U (k = 2) over the region's
    /// points, mm: the median and the largest of what the decision rule applied
    /// per point under guard bands (the spec's U, or 2σ of the point when the
    /// scanner gave σ and that is larger); 0 under the simple rule.
    pub uncertainty_median_mm: Option<f64>,
    pub uncertainty_max_mm: Option<f64>,
    /// The spec's flatness tolerance, mm, when it has one.
    pub flatness_tolerance_mm: Option<f64>,
    /// The region's measured flatness, mm ([`crate::flatness`]), when its
    /// tolerance is given and its points span a plane.
    pub flatness_mm: Option<f64>,
}

/// The result, as `inspection.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Inspection {
    pub verdict: Decision,
    pub reason: String,
    pub alignment: Alignment,
    pub deviation: DeviationStats,
    pub coverage: CoverageReport,
    /// Radius of the deviation filter defects were found on, mm (0: raw).
    pub filter_radius_mm: f64,
    /// Statistics of the filtered deviations defects were found on (points
    /// off the scan's boundary band): the noise floor of defect detection.
    pub filtered_deviation: DeviationStats,
    /// The minimum defect area applied, mm²: the spec's, or half the filter's
    /// disc (π r² / 2) when that is larger.
    pub min_defect_area_mm2: f64,
    pub defects: Vec<Defect>,
    pub regions: Vec<RegionReport>,
    /// The spec's GD&T-lite features: its holes ([`crate::hole`]).
    pub features: Vec<HoleReport>,
    pub spec: Spec,
    pub scan_points: usize,
    pub warnings: Vec<String>,
}

/// Per-point results kept beside the report (for the coloured PLY).
#[derive(Clone, Debug)]
pub struct PointResults {
    /// Scan vertices in the reference frame, metres.
    pub points_reference_m: Vec<Point3<f64>>,
    /// Signed deviation, mm (NaN: not measured).
    pub deviation_mm: Vec<f64>,
}

fn median_edge_m(mesh: &Mesh) -> f64 {
    let mut e: Vec<f64> = mesh
        .triangles
        .iter()
        .take(200_000)
        .map(|t| (mesh.vertices_m[t[0] as usize] - mesh.vertices_m[t[1] as usize]).norm())
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if e.is_empty() {
        return 0.0;
    }
    let k = e.len() / 2;
    *e.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Checks that the scan and the reference have comparable sizes: a reference
/// read in the wrong unit is 1000× (or 25.4×) off.
fn check_sizes(scan: &[Point3<f64>], reference: &Reference) -> Result<()> {
    let first = scan[0];
    let (lo, hi) = scan
        .iter()
        .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
    let scan_diag = (hi - lo).norm();
    let ratio = reference.diagonal_m() / scan_diag.max(f64::MIN_POSITIVE);
    if !(1.0 / 3.0..=10.0).contains(&ratio) {
        return Err(Error::Reference {
            path: reference.path.clone(),
            reason: format!(
                "it is {:.1} mm across but the scan is {:.1} mm across ({ratio:.3}×): a reference in the wrong \
                 unit? (--reference-scale is metres per file unit, 0.001 for millimetres)",
                reference.diagonal_m() * 1e3,
                scan_diag * 1e3
            ),
        });
    }
    Ok(())
}

/// Inspects `scan` (a mesh in the scan frame, metres; NaN vertices allowed)
/// against `reference` under `spec`.
pub fn inspect(
    scan: &Mesh,
    reference: &Reference,
    spec: &Spec,
    opt: &InspectOptions,
) -> Result<(Inspection, PointResults)> {
    if let Some(s) = &opt.vertex_sigma_mm {
        if s.len() != scan.vertices_m.len() {
            return Err(Error::BadScan(format!(
                "{} per-vertex uncertainties for a scan of {} vertices",
                s.len(),
                scan.vertices_m.len()
            )));
        }
    }
    let finite: Vec<Point3<f64>> = scan
        .vertices_m
        .iter()
        .filter(|p| p.coords.iter().all(|c| c.is_finite()))
        .copied()
        .collect();
    if finite.len() < 6 {
        return Err(Error::BadScan(format!(
            "{} of its {} points are finite; nothing to inspect",
            finite.len(),
            scan.vertices_m.len()
        )));
    }
    check_sizes(&finite, reference)?;
    let mut alignment = align_oriented(
        reference,
        &scan.vertices_m,
        Some(&scan.vertex_normals()),
        opt.reference_from_scan_guess,
        &opt.align,
    )?;
    if alignment.overlap < opt.min_overlap {
        return Err(Error::Alignment(format!(
            "only {:.1} % of the scan's points lie within {:.1} mm of the reference after alignment \
             (at least {:.0} % needed): the scan does not overlap this reference (wrong part, or a pose guess far off)",
            100.0 * alignment.overlap,
            opt.align.overlap_distance_m * 1e3,
            100.0 * opt.min_overlap
        )));
    }
    let map = RegionMap::new(spec, reference)?;
    if !spec.datums.is_empty() {
        let (iso, reports) = crate::rps::align_on_datums(
            reference,
            &scan.vertices_m,
            &map,
            &spec.regions,
            &spec.datums,
            alignment.reference_from_scan,
        )?;
        alignment.reference_from_scan = iso;
        alignment.datums = reports;
    }
    let iso = alignment.reference_from_scan;
    let points: Vec<Point3<f64>> = scan
        .vertices_m
        .iter()
        .map(|p| iso.transform_point(p))
        .collect();
    // Each point's closest CAD triangle too, for face-group regions.
    let (dev, triangles) = signed_deviations_and_triangles(reference, &scan.vertices_m, &iso);
    let (bands, region_idx): (Vec<Band>, Vec<Option<usize>>) = points
        .iter()
        .zip(&triangles)
        .map(|(p, t)| match map.first(p, *t) {
            Some(k) => (spec.regions[k].band, Some(k)),
            None => (spec.band, None),
        })
        .unzip();
    let in_band: Vec<bool> = dev
        .iter()
        .zip(&bands)
        .map(|(d, b)| b.contains(*d))
        .collect();
    let deviation = stats(&dev, &in_band);
    let mut edge = boundary_band(scan, opt.boundary_rings);
    let spacing_mm = 1e3 * median_edge_m(scan);
    let filter_radius_mm = spec.filter_radius_mm.unwrap_or(1.5 * spacing_mm);
    let filtered = smooth_deviations(&points, &dev, filter_radius_mm * 1e-3);
    // Points within a filter radius of the part's sharp edges are unreliable
    // too: mixed pixels and occlusion there, smeared over the filter's disc.
    {
        use rayon::prelude::*;
        edge.par_iter_mut().enumerate().for_each(|(i, e)| {
            if !*e && dev[i].is_finite() {
                *e = reference.distance_to_sharp_edge_m(&points[i]) < filter_radius_mm * 1e-3;
            }
        });
    }
    // A region smaller than half the filter's disc is below what the filtered
    // deviations resolve: one noisy point spreads over the whole disc.
    let min_defect_area_mm2 = spec
        .min_defect_area_mm2
        .max(0.5 * std::f64::consts::PI * filter_radius_mm.powi(2));
    let interior: Vec<f64> = (0..dev.len())
        .map(|i| if edge[i] { f64::NAN } else { filtered[i] })
        .collect();
    let filtered_in_band: Vec<bool> = interior
        .iter()
        .zip(&bands)
        .map(|(d, b)| b.contains(*d))
        .collect();
    let filtered_deviation = stats(&interior, &filtered_in_band);
    let class: Vec<PointClass> = (0..dev.len())
        .map(|i| {
            classify(
                filtered[i],
                bands[i],
                spec.rule,
                expanded_uncertainty_mm(spec, opt, i),
            )
        })
        .collect();
    let region_of: Vec<Option<String>> = region_idx
        .iter()
        .map(|r| r.map(|i| spec.regions[i].name.clone()))
        .collect();
    let defects = find_defects(
        scan,
        &points,
        &filtered,
        &class,
        &region_of,
        &edge,
        DefectParams {
            min_area_mm2: min_defect_area_mm2,
            link_radius_m: LINK_FILTER_RADII * filter_radius_mm * 1e-3,
        },
    );
    let radius_mm = spec
        .coverage_radius_mm
        .unwrap_or((2.0 * spacing_mm).max(0.2));
    let measured: Vec<Point3<f64>> = points
        .iter()
        .zip(&dev)
        .filter(|(_, d)| d.is_finite())
        .map(|(p, _)| *p)
        .collect();
    let grid = PointGrid::new(measured, radius_mm * 1e-3);
    // Samples half a radius apart, but at most ~COVERAGE_SAMPLES of them: the
    // share is then known to a fraction of a percent.
    let spacing_m = (radius_mm * 0.5e-3).max((reference.mesh.area_m2() / COVERAGE_SAMPLES).sqrt());
    let (samples, sample_triangles) = surface_samples_indexed(&reference.mesh, spacing_m);
    let coverage = CoverageReport {
        reference_share: covered_share(&samples, &grid, |_, _| true).unwrap_or(0.0),
        radius_mm,
    };
    // What the decision rule applied at point i (0 under the simple rule).
    let applied_u = |i: usize| match spec.rule {
        DecisionRule::GuardBanded => expanded_uncertainty_mm(spec, opt, i),
        DecisionRule::Simple => 0.0,
    };
    let mut regions = Vec::new();
    let mut region_cov = Vec::new();
    for (k, r) in spec.regions.iter().enumerate() {
        let mine: Vec<usize> = (0..dev.len())
            .filter(|&i| region_idx[i] == Some(k) && dev[i].is_finite())
            .collect();
        let cov = covered_share(&samples, &grid, |i, p| {
            map.contains(k, p, Some(sample_triangles[i]))
        });
        // Every measured point in the box, also those an earlier region's
        // band took.
        let flat = r.flatness_mm.and_then(|_| {
            let pts: Vec<Point3<f64>> = points
                .iter()
                .zip(&dev)
                .zip(&triangles)
                .filter(|((p, d), t)| d.is_finite() && map.contains(k, p, **t))
                .map(|((p, _), _)| *p)
                .collect();
            crate::flatness::flatness_mm(&pts)
        });
        regions.push(RegionReport {
            name: r.name.clone(),
            critical: r.critical,
            band: r.band,
            coverage: cov,
            min_coverage: r.min_coverage,
            points: mine.len(),
            in_tolerance_share: (!mine.is_empty())
                .then(|| mine.iter().filter(|&&i| in_band[i]).count() as f64 / mine.len() as f64),
            max_abs_mm: mine.iter().map(|&i| dev[i].abs()).reduce(f64::max),
            uncertainty_median_mm: {
                let mut u: Vec<f64> = mine.iter().map(|&i| applied_u(i)).collect();
                (!u.is_empty()).then(|| {
                    let m = u.len() / 2;
                    *u.select_nth_unstable_by(m, f64::total_cmp).1
                })
            },
            uncertainty_max_mm: mine.iter().map(|&i| applied_u(i)).reduce(f64::max),
            flatness_tolerance_mm: r.flatness_mm,
            flatness_mm: flat,
        });
        region_cov.push(RegionCheck {
            name: r.name.clone(),
            critical: r.critical,
            coverage: cov,
            min_coverage: r.min_coverage,
            flatness_tolerance_mm: r.flatness_mm,
            flatness_mm: flat,
        });
    }
    let features: Vec<HoleReport> = if spec.holes.is_empty() {
        Vec::new()
    } else {
        let grid_mm = crate::hole::grid_spacing_mm(scan);
        spec.holes
            .iter()
            .map(|h| check_hole(spec, h, measure_hole(&h.geometry, &points, grid_mm)))
            .collect()
    };
    let verdict = decide(spec, &defects, &region_cov, &features, min_defect_area_mm2);
    let mut warnings: Vec<String> = reference.warning().into_iter().collect();
    if !alignment.converged {
        warnings.push(format!(
            "ICP did not converge in {} iterations (rms {:.4} mm)",
            alignment.iterations, alignment.rms_mm
        ));
    }
    if spec.rule == DecisionRule::Simple && spec.uncertainty_mm > 0.0 {
        warnings.push("uncertainty given but decision_rule is simple: it is not used".into());
    }
    Ok((
        Inspection {
            verdict: verdict.decision,
            reason: verdict.reason,
            alignment,
            deviation,
            coverage,
            filter_radius_mm,
            filtered_deviation,
            min_defect_area_mm2,
            defects,
            regions,
            features,
            spec: spec.clone(),
            scan_points: finite.len(),
            warnings,
        },
        PointResults {
            points_reference_m: points,
            deviation_mm: dev,
        },
    ))
}

/// The expanded uncertainty U (mm) the decision rule uses at scan vertex `i`: the
/// spec's, or twice the vertex's standard uncertainty when that is larger.
fn expanded_uncertainty_mm(spec: &Spec, opt: &InspectOptions, i: usize) -> f64 {
    let point = opt
        .vertex_sigma_mm
        .as_ref()
        .and_then(|s| s.get(i).copied())
        .filter(|s| s.is_finite())
        .map_or(0.0, |s| 2.0 * s);
    spec.uncertainty_mm.max(point)
}
