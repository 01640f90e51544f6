#![allow(clippy::unwrap_used, clippy::expect_used)]
//! RPS (3-2-1) alignment on datum regions, end to end on an orthographic grid
//! scan (0.5 mm) of a stepped block whose upper step is 0.3 mm too tall. The
//! CAD is nominal; the part's other faces are the CAD's, so every deviation is
//! known by construction: +0.3 mm on the upper top, 0 elsewhere.

use inspect::reference::Reference;
use inspect::spec::Spec;
use inspect::synthetic::{ortho_scan, stepped_block};
use inspect::verdict::Decision;
use inspect::{inspect, InspectOptions};
use nalgebra::{Isometry3, Vector3};

/// Datum boxes (mm) on faces the view along (0.3, 0.4, −1) sees, off their
/// edges: A the lower top (z = 15), B the side y = 0 below the step, C the end
/// x = 0 below the nominal top.
const DATUMS: &str = "regions:\n\
    \x20 - {name: A, box: {min: [31, 1, 14.5], max: [59, 39, 15.5]}}\n\
    \x20 - {name: B, box: {min: [1, -0.5, 1], max: [59, 0.5, 14]}}\n\
    \x20 - {name: C, box: {min: [-0.5, 1, 1], max: [0.5, 39, 28]}}\n";

fn spec(alignment: &str) -> Spec {
    Spec::parse(&format!(
        "units: mm\ntolerance: {{minus: 0.1, plus: 0.1}}\n{DATUMS}{alignment}"
    ))
    .unwrap()
}

#[test]
fn on_its_datums_the_tall_step_is_the_only_deviation_and_the_datums_fit() {
    let reference = Reference::from_mesh(stepped_block(0.06, 0.04, 0.03, 0.015)).unwrap();
    let part = stepped_block(0.06, 0.04, 0.0303, 0.015);
    let scan_from_reference =
        Isometry3::new(Vector3::new(0.02, -0.01, 0.7), Vector3::new(0.2, 2.5, -0.4));
    let scan =
        ortho_scan(&part, Vector3::new(0.3, 0.4, -1.0), 0.0005).transformed(&scan_from_reference);
    let opt = InspectOptions::default();

    // The best fit spreads the 0.3 mm over the faces.
    let (best, best_pts) = inspect(&scan, &reference, &spec(""), &opt).unwrap();
    assert!(best.alignment.datums.is_empty());
    let on_a = |pts: &inspect::inspection::PointResults| -> f64 {
        pts.points_reference_m
            .iter()
            .zip(&pts.deviation_mm)
            .filter(|(p, d)| {
                d.is_finite()
                    && p.x > 0.031
                    && p.x < 0.059
                    && p.y > 0.001
                    && p.y < 0.039
                    && (p.z - 0.015).abs() < 5e-4
            })
            .map(|(_, d)| d.abs())
            .fold(0.0, f64::max)
    };
    let best_a = on_a(&best_pts);

    // On A-B-C: the datums fit exactly (the part's datum faces are the CAD's),
    // and the upper top is +0.3 mm off: one defect there, FAIL.
    let (r, pts) = inspect(
        &scan,
        &reference,
        &spec("alignment: {datums: [A, B, C]}\n"),
        &opt,
    )
    .unwrap();
    let dof: Vec<usize> = r.alignment.datums.iter().map(|d| d.fixed_dof).collect();
    assert_eq!(dof, [3, 2, 1], "{:?}", r.alignment.datums);
    for d in &r.alignment.datums {
        assert!(d.rms_mm < 1e-4 && d.points > 100, "{d:?}");
    }
    assert!(on_a(&pts) < 1e-4, "datum A deviates {} mm", on_a(&pts));
    assert_eq!(r.verdict, Decision::Fail, "{}", r.reason);
    assert_eq!(r.defects.len(), 1, "{:?}", r.defects);
    let d = &r.defects[0];
    assert!(
        d.centre_reference_m[0] < 0.03 && (d.centre_reference_m[2] - 0.03).abs() < 1e-3,
        "{d:?}"
    );
    assert!((d.peak_mm - 0.3).abs() < 1e-3, "{d:?}");
    // The best fit had moved datum A off its face.
    assert!(best_a > 1e-2, "best fit: datum A within {best_a} mm");
}

#[test]
fn a_datum_the_scan_does_not_see_is_an_alignment_error_naming_it() {
    let reference = Reference::from_mesh(stepped_block(0.06, 0.04, 0.03, 0.015)).unwrap();
    let scan = ortho_scan(
        &stepped_block(0.06, 0.04, 0.03, 0.015),
        Vector3::new(0.3, 0.4, -1.0),
        0.0005,
    );
    let s = Spec::parse(&format!(
        "units: mm\ntolerance: {{minus: 0.1, plus: 0.1}}\n{DATUMS}\x20 - {{name: bottom, box: {{min: [1, 1, -0.5], max: [59, 39, 0.5]}}}}\n\
         alignment: {{datums: [bottom, B, C]}}\n"
    ))
    .unwrap();
    let e = inspect(&scan, &reference, &s, &InspectOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("datum `bottom` holds 0 scan points"),
        "{e}"
    );
}
