//! The detector finds a board in a rendered view and says why it refuses bad ones.

use calib::detect::{detect, DetectOptions, Rejection};
use calib::render::render_board;
use calib::{working_volume_poses, Board, PoseRanges, RayTable};
use nalgebra::{Isometry3, Point2, Translation3};
use scan::rig::Rig;
use scan::sim::SimParams;

fn setup() -> (Rig, Board, Isometry3<f64>) {
    let rig = Rig::table1().scaled(0.4);
    let board = Board {
        squares_x: 9,
        squares_y: 6,
        square_size_mm: 20.0,
        margin_mm: 10.0,
    };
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
