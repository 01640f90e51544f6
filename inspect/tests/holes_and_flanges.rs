#![allow(clippy::unwrap_used, clippy::expect_used)]
//! GD&T-lite hole checks and the missing-hole and bent-flange defects, end to
//! end on orthographic grid scans whose answers are known by construction: a
//! 60 × 40 × 5 mm plate with a Ø10 mm through hole at its centre, and an L
//! bracket (60 mm base, 30 mm flange, 3 mm thick). Every bound below is the
//! derivation's in `inspect::hole` or the geometry's, stated where used.

use inspect::defect::Defect;
use inspect::reference::Reference;
use inspect::spec::Spec;
use inspect::synthetic::{bracket, ortho_scan, plate_with_hole};
use inspect::verdict::Decision;
use inspect::{inspect, InspectOptions};
use nalgebra::{Isometry3, Vector3};
use scan::scene::Mesh;

/// The grid's spacing across the view direction, mm.
const SPACING_MM: f64 = 0.2;

fn plate() -> Mesh {
    plate_with_hole(0.06, 0.04, 0.005, 0.01, 128)
}

fn scan_from_reference() -> Isometry3<f64> {
    Isometry3::new(Vector3::new(0.02, -0.01, 0.7), Vector3::new(0.2, 2.5, -0.4))
}

/// `part` seen along `dir`, placed 0.7 m ahead and turned (the scanner's frame).
fn scan_of(part: &Mesh, dir: Vector3<f64>) -> Mesh {
    ortho_scan(part, dir, SPACING_MM * 1e-3).transformed(&scan_from_reference())
}

/// The plate is symmetric under half turns about its three axes, so a global
/// alignment may end between two of its equivalent poses: as in a cell, the
/// fixture gives a pose guess, here 4 mm and 4° off the truth.
fn plate_options() -> InspectOptions {
    let off = Isometry3::new(
        Vector3::new(0.003, -0.002, 0.002),
        Vector3::new(0.03, -0.04, 0.05),
    );
    InspectOptions {
        reference_from_scan_guess: Some(off * scan_from_reference().inverse()),
        ..Default::default()
    }
}

/// Seen obliquely, so that two of the plate's walls fix the fit in its plane.
fn plate_view() -> Vector3<f64> {
    Vector3::new(0.3, 0.4, -1.0)
}

fn hole_spec(diameter: f64, band: f64, x_mm: f64, extra: &str) -> Spec {
    Spec::parse(&format!(
        "units: mm\ntolerance: {{minus: 0.1, plus: 0.1}}\n{extra}holes:\n  - name: bore\n    centre: [{x_mm}, 20, 5]\n    \
         diameter: {diameter}\n    diameter_tolerance: {{minus: {band}, plus: {band}}}\n    position_tolerance: 1.5\n"
    ))
    .unwrap()
}

#[test]
fn a_hole_is_measured_within_its_sampling_bound_and_checked_against_the_spec() {
    let reference = Reference::from_mesh(plate()).unwrap();
    let scan = scan_of(&plate(), plate_view());
    let (r, _) = inspect(
        &scan,
        &reference,
        &hole_spec(10.0, 1.5, 30.0, ""),
        &plate_options(),
    )
    .unwrap();
    // The decision's U is the sampling bound 2√2 s ≤ 0.64 mm: Ø10 ± 1.5 with
    // ⌖ 1.5 holds every measurement the bounds below allow, shrunk by it.
    assert_eq!(r.verdict, Decision::Pass, "{}", r.reason);
    let h = &r.features[0];
    assert_eq!(h.decision, Decision::Pass, "{}", h.reason);
    let m = &h.measured;
    assert_eq!(m.present, Some(true));
    // Two thirds of the rim at least, the measurement's own condition; seen
    // obliquely, the far side's samples are on the bore's wall.
    assert!(m.rim_sectors * 3 >= m.sectors * 2, "{m:?}");
    // The grid's spacing on the face: 0.2 mm across the view, and 0.2 mm over
    // the face's cosine to the view (1/√1.25) along its tilt; the scan's grid
    // spacing s is between the two.
    let s = SPACING_MM * 1.25f64.sqrt();
    let bound = 2.0 * std::f64::consts::SQRT_2 * s;
    assert!(
        (2.0 * std::f64::consts::SQRT_2 * SPACING_MM - 1e-9..=bound)
            .contains(&m.diameter_sampling_u_mm),
        "{m:?}"
    );
    // The derivation's bounds: the diameter not below 10 mm and at most 2√2 s
    // above it, the true position within 2√2 s.
    let d = m.diameter_mm.unwrap();
    assert!(d > 10.0 - 1e-6 && d < 10.0 + bound, "{d}");
    assert!(m.position_mm.unwrap() < bound, "{m:?}");

    // Nominal Ø12 ± 0.5: the measured diameter, below 10 mm + 2√2 s = 10.64 mm,
    // is below the band's 11.5 mm grown by U ≤ 0.64 mm.
    let (r, _) = inspect(
        &scan,
        &reference,
        &hole_spec(12.0, 0.5, 30.0, ""),
        &plate_options(),
    )
    .unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    assert!(r.reason.contains("hole `bore`: diameter"), "{}", r.reason);

    // The nominal axis 1.5 mm off in x: the true position, within 0.64 mm of
    // 3 mm, is beyond 1.5 mm + U.
    let (r, _) = inspect(
        &scan,
        &reference,
        &hole_spec(10.0, 1.5, 31.5, ""),
        &plate_options(),
    )
    .unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    assert!(r.reason.contains("hole `bore`: position"), "{}", r.reason);
    let p = r.features[0].measured.position_mm.unwrap();
    assert!((p - 3.0).abs() < 2.0 * std::f64::consts::SQRT_2 * s, "{p}");

    // ±0.3 mm is narrower than the sampling bound 2√2 s ≥ 0.57 mm can resolve,
    // so the hole is UNCERTAIN, not a guessed PASS: under the simple rule too
    // (the bound is the scan's systematic limit), and under guard bands.
    for extra in ["", "decision_rule: guard_banded\nuncertainty: 0.02\n"] {
        let (r, _) = inspect(
            &scan,
            &reference,
            &hole_spec(10.0, 0.3, 30.0, extra),
            &plate_options(),
        )
        .unwrap();
        assert_eq!(r.verdict, Decision::Uncertain, "{extra}: {}", r.reason);
        assert!(r.reason.contains("hole `bore`"), "{}", r.reason);
        assert_eq!(
            r.features[0].diameter_u_mm,
            r.features[0].measured.diameter_sampling_u_mm
        );
    }
}

#[test]
fn a_missing_hole_fails_naming_the_hole() {
    let reference = Reference::from_mesh(plate()).unwrap();
    let capped = Defect::parse("missing_hole:centre_mm=30,20,5,diameter_mm=10")
        .unwrap()
        .apply(&plate());
    let scan = scan_of(&capped, plate_view());
    let (r, _) = inspect(
        &scan,
        &reference,
        &hole_spec(10.0, 0.5, 30.0, ""),
        &plate_options(),
    )
    .unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    assert!(r.reason.contains("hole `bore`: missing"), "{}", r.reason);
    assert_eq!(r.features[0].measured.present, Some(false));
}

/// The bracket seen from above, in front of its flange's inner face and off
/// one side, so that three orthogonal faces fix the fit.
fn bracket_view() -> Vector3<f64> {
    Vector3::new(-0.6, 0.3, -1.0)
}

fn bend(angle_deg: f64) -> Mesh {
    // About the flange root's inner corner (3, ·, 3) mm, along y.
    Defect::parse(&format!(
        "bend:hinge_mm=3,0,3,axis=0,1,0,side=0,0,1,angle_deg={angle_deg}"
    ))
    .unwrap()
    .apply(&bracket(0.06, 0.04, 0.003, 0.03))
}

/// A flange bent 1° about its root tips 27 mm × sin 1° = 0.47 mm at its top.
/// A rigid fit cannot take that below ±0.1 mm: turning the part to meet the
/// flange halfway would lift the 57 mm base's far end by more. So it FAILs at
/// ±0.1 mm, on the flange. Bent 0.05°, the top moves 0.024 mm: it PASSes.
#[test]
fn a_bent_flange_fails_and_a_slight_bend_passes() {
    let reference = Reference::from_mesh(bracket(0.06, 0.04, 0.003, 0.03)).unwrap();
    let spec = Spec::symmetric(0.1).unwrap();
    let nominal = scan_of(&bracket(0.06, 0.04, 0.003, 0.03), bracket_view());
    let (r, _) = inspect(&nominal, &reference, &spec, &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Pass, "{}", r.reason);

    let (r, _) = inspect(
        &scan_of(&bend(1.0), bracket_view()),
        &reference,
        &spec,
        &InspectOptions::default(),
    )
    .unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    // The worst defect is on the flange's upper half (z > 15 mm).
    let worst = r
        .defects
        .iter()
        .max_by(|a, b| a.peak_mm.abs().total_cmp(&b.peak_mm.abs()))
        .unwrap();
    assert!(worst.centre_reference_m[2] > 0.015, "{worst:?}");
    assert!(worst.peak_mm.abs() > 0.1, "{worst:?}");

    let (r, _) = inspect(
        &scan_of(&bend(0.05), bracket_view()),
        &reference,
        &spec,
        &InspectOptions::default(),
    )
    .unwrap();
    assert_eq!(r.verdict, Decision::Pass, "{}", r.reason);
}

/// Regression: the fine ICP trimmed and down-weighted the plate's walls once
/// its top face fitted, so the turn about the plate's normal, which only the
/// walls fix, stayed where a 4° start put it (±0.3 mm on the walls). With the
/// annealed kernel that is gone; and a start more than half the 5 mm plate
/// off along its normal put the scanned top onto the bottom's plane until
/// correspondences facing opposite ways were left out. Now it aligns from
/// ±5 mm, ±5° starts: each scan point within 1 µm of where the true transform
/// puts it; also with the scan's triangles wound the other way, from a start
/// that does not put the top nearer the bottom.
#[test]
fn a_plate_aligns_from_5_mm_5_degree_starts_though_only_its_walls_fix_its_turn() {
    let reference = Reference::from_mesh(plate()).unwrap();
    let part = ortho_scan(&plate(), plate_view(), SPACING_MM * 1e-3);
    let mut scan = part.transformed(&scan_from_reference());
    let d = 5f64.to_radians();
    let mut reversed = scan.clone();
    for t in &mut reversed.triangles {
        t.swap(1, 2);
    }
    for (k, axis) in [
        Vector3::x(),
        Vector3::y(),
        Vector3::z(),
        Vector3::new(1.0, -1.0, 1.0),
    ]
    .iter()
    .enumerate()
    {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        let off = Isometry3::new(
            Vector3::new(0.005, -0.005, 0.005) * sign,
            axis.normalize() * d * sign,
        );
        let opt = InspectOptions {
            reference_from_scan_guess: Some(off * scan_from_reference().inverse()),
            ..Default::default()
        };
        let (r, pts) = inspect(&scan, &reference, &Spec::symmetric(0.1).unwrap(), &opt).unwrap();
        let worst = part
            .vertices_m
            .iter()
            .zip(&pts.points_reference_m)
            .map(|(t, p)| (t - p).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "start {k}: {worst} m, {:?}", r.alignment);
        assert_eq!(r.verdict, Decision::Pass, "start {k}: {}", r.reason);
        // Wound the other way, the normals say nothing of which face is which
        // until the alignment reruns them flipped (most of its pairs facing
        // opposite ways): from a start where the top still meets the top first.
        if k == 1 {
            std::mem::swap(&mut scan, &mut reversed);
        }
        if k == 2 {
            std::mem::swap(&mut scan, &mut reversed);
        }
    }
}
