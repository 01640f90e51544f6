#![allow(clippy::unwrap_used, clippy::expect_used)]
//! End to end on synthetic scans whose answers are known by construction: an
//! orthographic grid scan (0.5 mm spacing) of a stepped block, moved by a known
//! rigid transform, with and without a dent of known centre and depth.

use inspect::defect::SimDefect;
use inspect::reference::Reference;
use inspect::spec::Spec;
use inspect::synthetic::{ortho_scan, stepped_block};
use inspect::verdict::Decision;
use inspect::{inspect, InspectOptions};
use nalgebra::{Isometry3, Point3, Vector3};
use scan::scene::Mesh;

const SPACING_M: f64 = 0.0005;

fn cad() -> Mesh {
    stepped_block(0.06, 0.04, 0.03, 0.015)
}

/// The part seen along (0.3, 0.4, -1), placed 0.7 m ahead and turned.
fn scan_of(part: &Mesh) -> (Mesh, Isometry3<f64>) {
    let s = ortho_scan(part, Vector3::new(0.3, 0.4, -1.0), SPACING_M);
    let scan_from_reference =
        Isometry3::new(Vector3::new(0.02, -0.01, 0.7), Vector3::new(0.2, 2.5, -0.4));
    (
        s.transformed(&scan_from_reference),
        scan_from_reference.inverse(),
    )
}

#[test]
fn nominal_passes_and_dent_fails_at_the_right_place() {
    let reference = Reference::from_mesh(cad()).unwrap();
    let spec = Spec::symmetric(0.1).unwrap();
    let (nominal, truth) = scan_of(&cad());
    let (r, pts) = inspect(&nominal, &reference, &spec, &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Pass, "{}", r.reason);
    assert!(r.alignment.rms_mm < 1e-3, "{:?}", r.alignment);
    assert!(r.deviation.p95_abs_mm < 1e-3);
    assert_eq!(r.deviation.in_tolerance_share, 1.0);
    // Every scan point lands within 1 µm of where the true transform puts it.
    let worst = nominal
        .vertices_m
        .iter()
        .zip(&pts.points_reference_m)
        .map(|(s, p)| (truth.transform_point(s) - p).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "{worst}");

    // A 0.5 mm dent of radius 8 mm on the upper top face (z = 30 mm).
    let centre = Point3::new(0.012, 0.022, 0.03);
    let dent = SimDefect::parse("dent:centre=0.012,0.022,0.03,radius_mm=8,depth_mm=0.5").unwrap();
    let (dented, _) = scan_of(&dent.apply(&cad()));
    let (r, _) = inspect(&dented, &reference, &spec, &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    assert_eq!(r.defects.len(), 1, "{:?}", r.defects);
    let d = &r.defects[0];
    assert_eq!(d.sign, -1);
    // Peak: defects are found on deviations averaged over a disc of radius
    // r_f; at the centre the profile D (1 − u²)², u = r/R, averages to
    // D (1 − (1 − a²)³) / (3 a²), a = r_f / R (the disc's sampling adds ±0.01 mm).
    let a = r.filter_radius_mm / 8.0;
    let want_peak = -0.5 * (1.0 - (1.0 - a * a).powi(3)) / (3.0 * a * a);
    assert!(
        (d.peak_mm - want_peak).abs() < 0.01,
        "{} vs {want_peak}",
        d.peak_mm
    );
    // Out of ±0.1 mm where D (1 − (r/R)²)² > 0.1: r < R √(1 − √0.2) = 5.94 mm,
    // a disc of 111 mm² (projected; the slope adds < 1 %), ± a grid ring.
    let r_out: f64 = 8.0 * (1.0 - 0.2f64.sqrt()).sqrt();
    let want = std::f64::consts::PI * r_out * r_out;
    assert!(
        (d.area_mm2 - want).abs() < 0.1 * want,
        "{} vs {want}",
        d.area_mm2
    );
    // Centre: the disc's centroid, 0.5 mm × (mean profile) below the face.
    let c = Point3::from(d.centre_reference_m);
    assert!((c.xy() - centre.xy()).norm() < 3.0 * SPACING_M, "{c}");
    assert!((c.z - centre.z).abs() < 0.0005, "{c}");
}

#[test]
fn a_scan_of_another_part_does_not_pass() {
    // The same block with its step 3 mm higher, inspected against the nominal CAD.
    let other = stepped_block(0.06, 0.04, 0.03, 0.018);
    let (scan, _) = scan_of(&other);
    let reference = Reference::from_mesh(cad()).unwrap();
    let spec = Spec::symmetric(0.1).unwrap();
    match inspect(&scan, &reference, &spec, &InspectOptions::default()) {
        Ok((r, _)) => assert_eq!(r.verdict, Decision::Fail, "{}", r.reason),
        Err(e) => assert!(e.to_string().contains("overlap"), "{e}"),
    }
}

#[test]
fn bad_scans_are_refused_with_their_cause() {
    let reference = Reference::from_mesh(cad()).unwrap();
    let spec = Spec::symmetric(0.1).unwrap();
    let nan = Mesh {
        vertices_m: vec![Point3::new(f64::NAN, 0.0, 0.0); 10],
        triangles: vec![[0, 1, 2]],
        uvs: None,
    };
    let e = inspect(&nan, &reference, &spec, &InspectOptions::default()).unwrap_err();
    assert!(
        e.is_bad_input() && e.to_string().contains("0 of its 10 points are finite"),
        "{e}"
    );
    // The nominal scan in millimetres (a reference 1000× too small for it).
    let (nominal, _) = scan_of(&cad());
    let mm = Mesh {
        vertices_m: nominal
            .vertices_m
            .iter()
            .map(|p| Point3::from(p.coords * 1e3))
            .collect(),
        ..nominal.clone()
    };
    let e = inspect(&mm, &reference, &spec, &InspectOptions::default()).unwrap_err();
    assert!(e.to_string().contains("wrong unit"), "{e}");
    // A scan 0.5 m away from a pose guess of identity: no overlap.
    let opt = InspectOptions {
        reference_from_scan_guess: Some(Isometry3::identity()),
        ..Default::default()
    };
    let e = inspect(&nominal, &reference, &spec, &opt).unwrap_err();
    assert!(e.to_string().contains("does not overlap"), "{e}");
}

/// The scanner's per-point σ enters the guard-banded rule: a 0.2 mm dent against
/// ±0.1 mm fails with U = 0.02 mm; when the scanner says its points there have
/// σ = 0.1 mm (U = 2σ = 0.2 mm), the dent at 0.2 mm lies in the zone
/// [0.1 − 0.2, 0.1 + 0.2] mm that the measurement cannot decide: UNCERTAIN, not FAIL.
#[test]
fn per_point_uncertainty_turns_an_unprovable_fail_into_uncertain() {
    let reference = Reference::from_mesh(cad()).unwrap();
    let spec = Spec::parse(
        "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\ndecision_rule: guard_banded\nuncertainty: 0.02\n",
    )
    .unwrap();
    let dent = SimDefect::parse("dent:centre=0.012,0.022,0.03,radius_mm=8,depth_mm=0.2").unwrap();
    let (dented, _) = scan_of(&dent.apply(&cad()));
    let (r, _) = inspect(&dented, &reference, &spec, &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    let sigma = vec![0.1; dented.vertices_m.len()];
    let opt = InspectOptions {
        vertex_sigma_mm: Some(sigma),
        ..Default::default()
    };
    let (r, _) = inspect(&dented, &reference, &spec, &opt).unwrap();
    assert_eq!(r.verdict, Decision::Uncertain, "{}", r.reason);
    // Small σ (U = 2σ below the spec's 0.02 mm) changes nothing.
    let opt = InspectOptions {
        vertex_sigma_mm: Some(vec![0.005; dented.vertices_m.len()]),
        ..Default::default()
    };
    let (r, _) = inspect(&dented, &reference, &spec, &opt).unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    // A σ list of the wrong length is refused.
    let opt = InspectOptions {
        vertex_sigma_mm: Some(vec![0.1; 3]),
        ..Default::default()
    };
    let e = inspect(&dented, &reference, &spec, &opt).unwrap_err();
    assert!(e.to_string().contains("per-vertex uncertainties"), "{e}");
}

/// A 2 % shrink about the block's centre (30, 20, 15) mm: the two top faces
/// (z = 30 and z = 15 mm, both facing +z) end 14.7 mm apart instead of 15 mm.
/// A rigid motion moves two parallel faces by the same normal offset (to first
/// order in the small rotation), so wherever the best fit puts the scan, the
/// faces' deviations differ by 0.3 mm and one of them is at least 0.15 mm out:
/// beyond ±0.1 mm over a whole face, FAIL. The same part shrunk by 0.1 %
/// (0.015 mm between the faces, at most 0.04 mm at the corners, 39 mm from
/// its centre) PASSes at ±0.1 mm.
#[test]
fn a_two_percent_shrink_fails_where_the_fit_cannot_absorb_it() {
    use inspect::defect::Defect;
    let reference = Reference::from_mesh(cad()).unwrap();
    let spec = Spec::symmetric(0.1).unwrap();
    let shrunk = Defect::parse("scale:percent=-2").unwrap().apply(&cad());
    let (scan, _) = scan_of(&shrunk);
    let (r, _) = inspect(&scan, &reference, &spec, &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    assert!(
        r.deviation.max_mm.abs().max(r.deviation.min_mm.abs()) >= 0.15 - 0.005,
        "{:?}",
        r.deviation
    );
    let slight = Defect::parse("scale:percent=-0.1").unwrap().apply(&cad());
    let (scan, _) = scan_of(&slight);
    let (r, _) = inspect(&scan, &reference, &spec, &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Pass, "{}", r.reason);
}

/// Flatness of the block's upper top face (z = 30 mm), a region of the spec.
/// Nominal, the exact synthetic scan lies on the face: flatness ≈ 0. With a
/// 0.1 mm bump of radius 8 mm on it, the face's least-squares plane rises by the
/// bump's mean height over the face (its volume π R² D / 3 = 6.7 mm³ over
/// 30 × 40 mm, 0.006 mm), so the residual range is the bump's height, 0.1 mm,
/// less what the 0.5 mm grid misses of the peak (≤ 0.5 %) and a tilt of the
/// plane: within 0.01 mm of 0.1 mm. Against a flatness tolerance of 0.05 mm the
/// bumped part FAILs, naming the region, though the ±0.5 mm band holds the
/// bump; against 0.2 mm it PASSes.
#[test]
fn a_bump_fails_the_flatness_of_its_face_within_the_band() {
    let reference = Reference::from_mesh(cad()).unwrap();
    // The face without its edges (the riser at x = 30 mm, the block's sides).
    let spec = |flatness_mm: f64| {
        Spec::parse(&format!(
            "units: mm\ntolerance: {{minus: 0.5, plus: 0.5}}\nregions:\n  - name: top\n    box: {{min: [0.5, 0.5, 29.5], max: [29.5, 39.5, 30.5]}}\n    flatness: {flatness_mm}\n"
        ))
        .unwrap()
    };
    let (nominal, _) = scan_of(&cad());
    let (r, _) = inspect(
        &nominal,
        &reference,
        &spec(0.05),
        &InspectOptions::default(),
    )
    .unwrap();
    assert_eq!(r.verdict, Decision::Pass, "{}", r.reason);
    let top = &r.regions[0];
    assert!(top.points > 1000, "{}", top.points);
    assert!(top.flatness_mm.unwrap() < 1e-3, "{:?}", top.flatness_mm);

    let bump = SimDefect::parse("bump:centre=0.012,0.022,0.03,radius_mm=8,depth_mm=0.1").unwrap();
    let (bumped, _) = scan_of(&bump.apply(&cad()));
    let (r, _) = inspect(&bumped, &reference, &spec(0.05), &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    assert!(r.reason.contains("region `top`: flatness"), "{}", r.reason);
    let f = r.regions[0].flatness_mm.unwrap();
    assert!((f - 0.1).abs() < 0.01, "{f}");
    assert_eq!(r.regions[0].flatness_tolerance_mm, Some(0.05));
    let (r, _) = inspect(&bumped, &reference, &spec(0.2), &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Pass, "{}", r.reason);
}
