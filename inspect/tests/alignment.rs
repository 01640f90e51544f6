#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Every synthetic test part aligns from ±5 mm, ±5° starts (the issue's
//! bound): orthographic grid scans (0.5 mm; the plate's 0.2 mm, see
//! holes_and_flanges.rs) seen obliquely, moved by a known transform; after
//! alignment every scan point lies within 1 µm of where the true transform
//! puts it (exact samples of the surface: the residual is rounding).

use inspect::reference::Reference;
use inspect::spec::Spec;
use inspect::synthetic::{bracket, ortho_scan, stepped_block};
use inspect::verdict::Decision;
use inspect::{inspect, InspectOptions};
use nalgebra::{Isometry3, Vector3};

#[test]
fn every_test_part_aligns_from_5_mm_5_degree_starts() {
    let parts = [
        (
            "stepped block",
            stepped_block(0.06, 0.04, 0.03, 0.015),
            Vector3::new(0.3, 0.4, -1.0),
        ),
        (
            "large stepped block",
            stepped_block(0.12, 0.08, 0.04, 0.02),
            Vector3::new(0.3, 0.4, -1.0),
        ),
        (
            "bracket",
            bracket(0.06, 0.04, 0.003, 0.03),
            Vector3::new(-0.6, 0.3, -1.0),
        ),
    ];
    let scan_from_reference =
        Isometry3::new(Vector3::new(0.02, -0.01, 0.7), Vector3::new(0.2, 2.5, -0.4));
    let d = 5f64.to_radians();
    for (name, cad, view) in parts {
        let reference = Reference::from_mesh(cad.clone()).unwrap();
        let local = ortho_scan(&cad, view, 0.0005);
        let scan = local.transformed(&scan_from_reference);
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
                reference_from_scan_guess: Some(off * scan_from_reference.inverse()),
                ..Default::default()
            };
            let (r, pts) =
                inspect(&scan, &reference, &Spec::symmetric(0.1).unwrap(), &opt).unwrap();
            let worst = local
                .vertices_m
                .iter()
                .zip(&pts.points_reference_m)
                .map(|(t, p)| (t - p).norm())
                .fold(0.0, f64::max);
            assert!(
                worst < 1e-6,
                "{name}, start {k}: {worst} m, {:?}",
                r.alignment
            );
            assert_eq!(r.verdict, Decision::Pass, "{name}, start {k}: {}", r.reason);
        }
    }
}
