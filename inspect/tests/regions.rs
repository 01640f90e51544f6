#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Face-group and mask-mesh regions, end to end on orthographic grid scans
//! (0.5 mm) of the stepped block (60 × 40 × 30 mm, the step 15 mm high for
//! x > 30 mm), whose answers are known by construction.

use inspect::defect::SimDefect;
use inspect::reference::Reference;
use inspect::spec::Spec;
use inspect::synthetic::{ortho_scan, stepped_block};
use inspect::verdict::Decision;
use inspect::{inspect, InspectOptions};
use nalgebra::{Isometry3, Point3, Vector3};
use scan::scene::Mesh;

fn cad() -> Mesh {
    stepped_block(0.06, 0.04, 0.03, 0.015)
}

fn scan_of(part: &Mesh) -> Mesh {
    let scan_from_reference =
        Isometry3::new(Vector3::new(0.02, -0.01, 0.7), Vector3::new(0.2, 2.5, -0.4));
    ortho_scan(part, Vector3::new(0.3, 0.4, -1.0), 0.0005).transformed(&scan_from_reference)
}

/// A face group holds its face's points up to the face's edges and none of
/// its neighbours': on the nominal scan the upper top's flatness is ≈ 0 (exact
/// samples of a plane), while a box grown over the same face's edges takes
/// points of the end face and the riser below them, so its flatness is of the
/// order of millimetres.
#[test]
fn a_face_group_is_its_face_and_a_box_over_its_edges_is_not() {
    let reference = Reference::from_mesh(cad()).unwrap();
    let spec = Spec::parse(
        "units: mm\ntolerance: {minus: 0.5, plus: 0.5}\nregions:\n\
         \x20 - {name: upper, faces: {seed: [15, 20, 30]}, flatness: 0.05}\n\
         \x20 - {name: upper_box, box: {min: [-1, -1, 27], max: [31, 41, 31]}, flatness: 0.05}\n",
    )
    .unwrap();
    let (r, _) = inspect(
        &scan_of(&cad()),
        &reference,
        &spec,
        &InspectOptions::default(),
    )
    .unwrap();
    let (face, boxed) = (&r.regions[0], &r.regions[1]);
    assert!(face.flatness_mm.unwrap() < 1e-3, "{face:?}");
    // Seen whole: its reference area is covered.
    assert!(face.coverage.unwrap() > 0.99, "{face:?}");
    assert!(boxed.flatness_mm.unwrap() > 1.0, "{boxed:?}");
    assert!(
        r.reason.contains("region `upper_box`: flatness"),
        "{}",
        r.reason
    );
    assert_eq!(r.verdict, Decision::Fail);
}

/// A 0.2 mm dent (R = 8 mm) on the upper top: within the global ±0.5 mm, out
/// of a ±0.1 mm band given to that face as a face group (guard-banded with
/// U = 0.02 mm: 0.2 mm is beyond 0.12 mm), or to a mask patch over the dent;
/// the defect is named by the region.
#[test]
fn a_tighter_band_on_a_face_group_or_a_mask_fails_the_dent_inside_it() {
    let reference = Reference::from_mesh(cad()).unwrap();
    let dent = SimDefect::parse("dent:centre_mm=12,22,30,radius_mm=8,depth_mm=0.2").unwrap();
    let scan = scan_of(&dent.apply(&cad()));
    let global = Spec::parse("units: mm\ntolerance: {minus: 0.5, plus: 0.5}\n").unwrap();
    let (r, _) = inspect(&scan, &reference, &global, &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Pass, "{}", r.reason);

    let face = Spec::parse(
        "units: mm\ntolerance: {minus: 0.5, plus: 0.5}\ndecision_rule: guard_banded\nuncertainty: 0.02\nregions:\n\
         \x20 - {name: upper, faces: {seed: [15, 20, 30]}, tolerance: {minus: 0.1, plus: 0.1}}\n",
    )
    .unwrap();
    let (r, _) = inspect(&scan, &reference, &face, &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    assert_eq!(
        r.defects[0].region.as_deref(),
        Some("upper"),
        "{:?}",
        r.defects
    );

    // The mask: a 24 × 24 mm square in the top face's plane about the dent,
    // in millimetres, beside the spec file.
    let dir = tempfile::tempdir().unwrap();
    let square = Mesh {
        vertices_m: [[0.0, 10.0], [24.0, 10.0], [24.0, 34.0], [0.0, 34.0]]
            .iter()
            .map(|[x, y]| Point3::new(*x, *y, 30.0))
            .collect(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        uvs: None,
    };
    scan::io::write_mesh(
        &dir.path().join("patch.stl"),
        &square,
        scan::io::MeshFormat::Stl,
    )
    .unwrap();
    let spec_path = dir.path().join("spec.yaml");
    std::fs::write(
        &spec_path,
        "units: mm\ntolerance: {minus: 0.5, plus: 0.5}\nregions:\n\
         \x20 - {name: patch, mask: patch.stl, mask_distance: 1, tolerance: {minus: 0.1, plus: 0.1}}\n",
    )
    .unwrap();
    let mask = Spec::load(&spec_path).unwrap();
    let (r, _) = inspect(&scan, &reference, &mask, &InspectOptions::default()).unwrap();
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    assert_eq!(
        r.defects[0].region.as_deref(),
        Some("patch"),
        "{:?}",
        r.defects
    );
    // The patch is 24 × 24 mm of the top face: its coverage is of that area.
    assert!(r.regions[0].coverage.unwrap() > 0.99, "{:?}", r.regions[0]);

    // A seed off the part is refused, naming the region.
    let off = Spec::parse(
        "units: mm\ntolerance: {minus: 0.5, plus: 0.5}\nregions:\n  - {name: upper, faces: {seed: [15, 20, 40]}}\n",
    )
    .unwrap();
    let e = inspect(&scan, &reference, &off, &InspectOptions::default()).unwrap_err();
    assert!(e.to_string().contains("region `upper`"), "{e}");
}
