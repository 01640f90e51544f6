//! The detector finds a board in a rendered view and says why it refuses bad ones.

use calib::detect::{detect, DetectOptions, Rejection};
use calib::render::render_board;
use calib::{working_volume_poses, Board, PoseRanges, RayTable};
use nalgebra::{Isometry3, Point2, Translation3, UnitQuaternion, Vector3};
use scan::rig::Rig;
use scan::sim::SimParams;

fn setup() -> (Rig, Board, Isometry3<f64>) {
    let rig = Rig::table1().scaled(0.4);
    let board = Board::standard();
    let pose = working_volume_poses(&board, 1, 11, &PoseRanges::default())[0];
    (rig, board, pose)
}

#[test]
fn a_sharp_view_is_found_in_board_order() {
    let (rig, board, pose) = setup();
    let rays = RayTable::new(&rig.left, 4);
    let params = SimParams {
        supersample: 4,
        ..SimParams::default()
    };
    let img = render_board(&rig, &rig.left, &rays, &board, &pose, &params, 1);
    let d = detect(&img, &board, &DetectOptions::default()).unwrap();
    assert_eq!(d.corners_px.len(), board.num_corners());
    // Each corner lies where the true camera projects it. Bound: the noise-free
    // projection vs a detection on a noisy, blurred, quantised image: 0.25 px
    // is about 5× the corner scatter the bundle adjustment measures (≈ 0.05 px).
    let left_from_rig = rig.left_from_rig();
    for (k, c) in d.corners_px.iter().enumerate() {
        let p = left_from_rig * pose * board.corner_board_m(k);
        let q = rig.left.project_camera(&p).unwrap();
        let e = (q - Point2::new(c[0], c[1])).norm();
        assert!(e < 0.25, "corner {k}: {e} px");
    }
    assert!(
        d.edge_sigma_px > 0.2 && d.edge_sigma_px < 1.0,
        "{}",
        d.edge_sigma_px
    );
}

/// Strongly foreshortened boards (board normal 40–60° from the line of sight, up to
/// the solver's 60° limit) are found and numbered right (the lattice's first steps
/// can then be a diagonal; the detector tries several). The bound is one of
/// identification: a corner numbered as its neighbour would be ≥ 10 px off here.
/// Their accuracy is worse than a frontal view's — measured worst corner errors
/// 0.13 px (45° about y), 0.18 (50° about y), 0.31 (50° about x), 0.59 (−50° about y,
/// 60° from the line of sight) — which the bundle adjustment's per-view residuals
/// show (docs/calibration.md).
#[test]
fn oblique_views_are_found() {
    let (rig, board, _) = setup();
    let rays = RayTable::new(&rig.left, 4);
    let params = SimParams {
        supersample: 4,
        ..SimParams::default()
    };
    let c = board.centre_board_m().coords;
    let left_from_rig = rig.left_from_rig();
    for (axis, deg) in [
        (Vector3::y_axis(), 45.0f64),
        (Vector3::y_axis(), -45.0),
        (Vector3::y_axis(), 50.0),
        (Vector3::y_axis(), -50.0),
        (Vector3::x_axis(), 50.0),
        (Vector3::x_axis(), -50.0),
    ] {
        // Tilted about the left camera's line of sight to the board's centre.
        let rot = UnitQuaternion::from_axis_angle(&axis, deg.to_radians())
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2);
        let centre = Vector3::new(-0.03, 0.0, 0.7);
        let pose = Isometry3::from_parts(Translation3::from(centre - rot * c), rot);
        let img = render_board(&rig, &rig.left, &rays, &board, &pose, &params, 3);
        let d = detect(&img, &board, &DetectOptions::default())
            .unwrap_or_else(|e| panic!("tilt {deg}° about {axis:?}: {e}"));
        let mut worst = 0.0f64;
        for (k, p) in d.corners_px.iter().enumerate() {
            let q = rig
                .left
                .project_camera(&(left_from_rig * pose * board.corner_board_m(k)))
                .unwrap();
            // Same bound as the frontal view's test.
            let e = (q - Point2::new(p[0], p[1])).norm();
            worst = worst.max(e);
            assert!(e < 1.0, "tilt {deg}°: corner {k} off by {e} px");
        }
        eprintln!("tilt {deg} about {axis:?}: worst {worst:.3} px");
    }
}

#[test]
fn blurred_and_partial_views_are_rejected_with_the_reason() {
    let (rig, board, pose) = setup();
    let rays = RayTable::new(&rig.left, 2);
    // 3 px of extra blur (the largest the simulator allows): far beyond the 1.5 px limit.
    let blurred = SimParams {
        extra_blur_px: 3.0,
        ..SimParams::default()
    };
    let img = render_board(&rig, &rig.left, &rays, &board, &pose, &blurred, 1);
    match detect(&img, &board, &DetectOptions::default()) {
        Err(Rejection::TooBlurred { edge_sigma_px, .. }) => assert!(edge_sigma_px > 1.5),
        other => panic!("expected TooBlurred, got {other:?}"),
    }
    // Board shifted half out of the image.
    let shifted = Translation3::new(0.2, 0.0, 0.0) * pose;
    let img = render_board(
        &rig,
        &rig.left,
        &rays,
        &board,
        &shifted,
        &SimParams::default(),
        1,
    );
    match detect(&img, &board, &DetectOptions::default()) {
        Err(Rejection::Partial { found, expected }) => {
            assert!(found < expected && expected == board.num_corners())
        }
        other => panic!("expected Partial, got {other:?}"),
    }
    // No board at all.
    let away = Translation3::new(5.0, 0.0, 0.0) * pose;
    let img = render_board(
        &rig,
        &rig.left,
        &rays,
        &board,
        &away,
        &SimParams::default(),
        1,
    );
    assert!(matches!(
        detect(&img, &board, &DetectOptions::default()),
        Err(Rejection::NotFound { .. })
    ));
}
