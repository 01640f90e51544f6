//! The ChArUco-like board: views of part of the board give correctly identified
//! corners, and a calibration from a set with such views recovers the true rig.
//!
//! Bounds.
//! - Identification: a corner given another corner's id lies at least one square
//!   (≥ 30 px here) from where the truth projects that id, so a detected corner
//!   more than a few pixels off is a mis-identification; accuracy is bounded as
//!   the chessboard's (calib/tests/rejections.rs): 0.25 px, about 5× the corner
//!   scatter the bundle adjustment measures.
//! - Yield: every corner whose two markers and itself are well inside the image
//!   and clear of the occluder (all four corners of both marker squares at least
//!   [`CLEAR_PX`] inside) must be found: the detector drops a corner only for a
//!   reason (a marker not decoded, disagreement, a failed refinement).
//! - Recovery: as calib/tests/recovery.rs: every shared parameter within 4 of its
//!   standard deviations of the truth.

use calib::detect::{detect, DetectOptions};
use calib::model::{pose_to_params, Intrinsics};
use calib::render::render_board;
use calib::solve::SolveOptions;
use calib::{capture, solve, working_volume_poses, Board, PoseRanges, RayTable};
use image::GrayImage;
use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use scan::rig::Rig;
use scan::sim::SimParams;

/// How far inside the image (and outside the occluder) a corner's marker squares
/// must lie for the corner to count as surely visible, pixels.
const CLEAR_PX: f64 = 4.0;

fn params() -> SimParams {
    SimParams {
        supersample: 4,
        ..SimParams::default()
    }
}

/// A pose with the board centre at `centre` (left-camera-ish rig frame, metres),
/// tilted `tilt_deg` about the board's y axis and rolled `roll` rad.
fn pose(board: &Board, centre: Vector3<f64>, tilt_deg: f64, roll: f64) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), tilt_deg.to_radians())
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
    let c = board.centre_board_m().coords;
    Isometry3::from_parts(Translation3::from(centre - rot * c), rot)
}

/// Image position of board point `p` in the left camera.
fn project(rig: &Rig, pose: &Isometry3<f64>, p: &Point3<f64>) -> Option<Point2<f64>> {
    rig.left.project_camera(&(rig.left_from_rig() * pose * p))
}

/// Paints an occluder (a grey card in front of the board) over `[x0, x1) × [y0, y1)`.
fn occlude(img: &mut GrayImage, x0: u32, x1: u32, y0: u32, y1: u32) {
    for y in y0..y1.min(img.height()) {
        for x in x0..x1.min(img.width()) {
            img.put_pixel(x, y, image::Luma([90]));
        }
    }
}

/// Corners surely visible: both marker squares inside the image by CLEAR_PX and
/// clear of `hidden` (x0, x1, y0, y1) by as much.
fn surely_visible(
    rig: &Rig,
    board: &Board,
    pose: &Isometry3<f64>,
    hidden: Option<(f64, f64, f64, f64)>,
) -> Vec<usize> {
    let (w, h) = (f64::from(rig.left.width_px), f64::from(rig.left.height_px));
    let s = board.square_m();
    (0..board.num_corners())
        .filter(|&k| {
            board.corner_markers(k).iter().all(|&id| {
                let Some((a, b)) = board.marker_square(id) else {
                    return false;
                };
                [(0, 0), (1, 0), (1, 1), (0, 1)].iter().all(|&(da, db)| {
                    let p = Point3::new((a + da) as f64 * s, (b + db) as f64 * s, 0.0);
                    let Some(q) = project(rig, pose, &p) else {
                        return false;
                    };
                    let inside = q.x > CLEAR_PX
                        && q.y > CLEAR_PX
                        && q.x < w - CLEAR_PX
                        && q.y < h - CLEAR_PX;
                    let covered = hidden.is_some_and(|(x0, x1, y0, y1)| {
                        q.x > x0 - CLEAR_PX
                            && q.x < x1 + CLEAR_PX
                            && q.y > y0 - CLEAR_PX
                            && q.y < y1 + CLEAR_PX
                    });
                    inside && !covered
                })
            })
        })
        .collect()
}

/// Detects `img` and checks every corner against the truth; returns the ids.
fn check_ids(rig: &Rig, board: &Board, pose: &Isometry3<f64>, img: &GrayImage) -> Vec<usize> {
    let d = detect(img, board, &DetectOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(d.corner_ids.len(), d.corners_px.len());
    assert!(
        d.corner_ids.windows(2).all(|w| w[0] < w[1]),
        "ids ascending, unique"
    );
    for (&k, c) in d.corner_ids.iter().zip(&d.corners_px) {
        let q = project(rig, pose, &board.corner_board_m(k))
            .unwrap_or_else(|| panic!("corner {k} detected behind the camera"));
        let e = (q - Point2::new(c[0], c[1])).norm();
        assert!(e < 0.25, "corner {k}: {e} px from its true projection");
    }
    d.corner_ids
}

#[test]
fn a_whole_view_finds_every_corner() {
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard_charuco();
    let rays = RayTable::new(&rig.left, 4);
    let p = pose(&board, Vector3::new(0.0, 0.0, 0.7), 20.0, 0.2);
    let img = render_board(&rig, &rig.left, &rays, &board, &p, &params(), 1);
    let ids = check_ids(&rig, &board, &p, &img);
    assert_eq!(ids, (0..board.num_corners()).collect::<Vec<_>>());
    // The edge blur is measured inside the white gaps: the rig's optical blur
    // (σ 0.3–0.5 px incl. the pixel area, as the chessboard test bounds it).
    let d = detect(&img, &board, &DetectOptions::default()).unwrap();
    assert!(
        d.edge_sigma_px > 0.2 && d.edge_sigma_px < 1.0,
        "{}",
        d.edge_sigma_px
    );
}

#[test]
fn a_board_partly_out_of_view_names_its_visible_corners() {
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard_charuco();
    let rays = RayTable::new(&rig.left, 4);
    // The cameras converge on the rig's z axis at 0.7 m, where the left image is
    // ±210 × ±166 mm wide: centres 200 mm across or 150 mm down put the board
    // (270 × 180 mm) over the image's edges; tilts and rolls for perspective.
    for (centre, tilt, roll) in [
        (Vector3::new(0.2, 0.0, 0.65), 15.0, 0.1),
        (Vector3::new(-0.2, 0.05, 0.7), -25.0, -0.2),
        (Vector3::new(0.0, 0.15, 0.75), 10.0, 0.3),
    ] {
        let p = pose(&board, centre, tilt, roll);
        let img = render_board(&rig, &rig.left, &rays, &board, &p, &params(), 2);
        let ids = check_ids(&rig, &board, &p, &img);
        let want = surely_visible(&rig, &board, &p, None);
        assert!(
            want.len() >= 8 && want.len() < board.num_corners(),
            "centre {:?}: the pose should show part of the board ({} corners)",
            centre.as_slice(),
            want.len()
        );
        for k in &want {
            assert!(ids.contains(k), "visible corner {k} not found ({ids:?})");
        }
        eprintln!(
            "centre {:?}: {} corners, {} surely visible",
            centre.as_slice(),
            ids.len(),
            want.len()
        );
    }
}

#[test]
fn an_occluded_board_names_the_corners_left_in_view() {
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard_charuco();
    let rays = RayTable::new(&rig.left, 4);
    let p = pose(&board, Vector3::new(0.0, 0.0, 0.7), -15.0, 0.15);
    let mut img = render_board(&rig, &rig.left, &rays, &board, &p, &params(), 3);
    // A card over the middle of the board, its edge cutting through markers.
    let c = project(&rig, &p, &board.centre_board_m()).unwrap();
    let hidden = (c.x - 37.0, c.x + 61.0, 0.0, c.y + 23.0);
    occlude(
        &mut img,
        hidden.0 as u32,
        hidden.1 as u32,
        hidden.2 as u32,
        hidden.3 as u32,
    );
    let ids = check_ids(&rig, &board, &p, &img);
    let want = surely_visible(&rig, &board, &p, Some(hidden));
    assert!(want.len() >= 8 && want.len() < board.num_corners());
    for k in &want {
        assert!(ids.contains(k), "visible corner {k} not found ({ids:?})");
    }
    // Nothing under the card.
    for k in &ids {
        let q = project(&rig, &p, &board.corner_board_m(*k)).unwrap();
        assert!(
            !(q.x > hidden.0 && q.x < hidden.1 && q.y > hidden.2 && q.y < hidden.3),
            "corner {k} found under the occluder"
        );
    }
    eprintln!(
        "occluded: {} corners, {} surely visible",
        ids.len(),
        want.len()
    );
}

/// True when `p` lies inside the convex polygon `poly` (either orientation).
fn inside(poly: &[Point2<f64>], p: Point2<f64>) -> bool {
    let side = |k: usize| {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
    };
    (0..poly.len()).all(|k| side(k) > 0.0) || (0..poly.len()).all(|k| side(k) < 0.0)
}

/// A wrong marker in a square (as if misprinted, or misread with every bit
/// agreeing): square (4, 3)'s marker replaced by the one two squares to its right
/// (the same board moved two squares left, pasted inside the square's white gap).
/// That marker names corners two squares away from the ones it sits at, so they
/// disagree with the neighbours' markers; its id is then also seen at its own
/// place, so both are dropped. No corner may come out with a wrong id.
#[test]
fn a_wrong_marker_gives_no_wrong_corner() {
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard_charuco();
    let rays = RayTable::new(&rig.left, 4);
    let p = pose(&board, Vector3::new(0.0, 0.0, 0.7), 15.0, 0.1);
    let s = board.square_m();
    let moved = p * Translation3::new(-2.0 * s, 0.0, 0.0);
    let mut img = render_board(&rig, &rig.left, &rays, &board, &p, &params(), 4);
    let other = render_board(&rig, &rig.left, &rays, &board, &moved, &params(), 4);
    let (a, b) = (4usize, 3usize);
    // The square shrunk by half the white gap: the marker and most of the gap.
    let g = 0.5 * (s - board.marker_m().unwrap());
    let poly: Vec<Point2<f64>> = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
        .iter()
        .map(|&(u, v)| {
            let x = a as f64 * s + 0.5 * g + u * (s - g);
            let y = b as f64 * s + 0.5 * g + v * (s - g);
            project(&rig, &p, &Point3::new(x, y, 0.0)).unwrap()
        })
        .collect();
    for y in 0..img.height() {
        for x in 0..img.width() {
            if inside(&poly, Point2::new(f64::from(x), f64::from(y))) {
                img.put_pixel(x, y, *other.get_pixel(x, y));
            }
        }
    }
    let m = board.square_marker(a, b).unwrap();
    let found = calib::markers::find_markers(&img);
    assert!(
        !found.iter().any(|k| k.id == m || k.id == m + 1),
        "the replaced marker and the id it now shows are both dropped: {:?}",
        found.iter().map(|k| k.id).collect::<Vec<_>>()
    );
    let ids = check_ids(&rig, &board, &p, &img);
    let nx = board.corners_x();
    for (i, j) in [(a - 1, b - 1), (a, b - 1), (a - 1, b), (a, b)] {
        assert!(
            !ids.contains(&(j * nx + i)),
            "corner ({i}, {j}) of the wrong marker's square"
        );
    }
    // The rest of the board is still found: all corners but those of the two
    // dropped markers' squares (4 each; (4, 3) and (6, 3) share none).
    assert_eq!(ids.len(), board.num_corners() - 8, "{ids:?}");
}

fn truth(rig: &Rig) -> Vec<f64> {
    let cam = |c: &scan::rig::Camera| {
        Intrinsics {
            fx_px: c.fx_px,
            fy_px: c.fy_px,
            cx_px: c.cx_px,
            cy_px: c.cy_px,
            distortion: c.distortion,
        }
        .to_params()
    };
    let mut v = Vec::new();
    v.extend(cam(&rig.left));
    v.extend(cam(&rig.right));
    v.extend(pose_to_params(&rig.stereo().right_from_left));
    v
}

#[test]
fn a_calibration_with_partial_views_recovers_the_rig() {
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard_charuco();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("capture");
    // Board centres up to ±150 / ±110 mm across: at 0.6–0.8 m the images are
    // ±180–240 × ±140–190 mm wide where the cameras converge, and the board is
    // 270 × 180 mm, so many views have it partly out of one or both images.
    let ranges = PoseRanges {
        lateral_m: (0.15, 0.11),
        ..PoseRanges::default()
    };
    let poses = working_volume_poses(&board, 14, 4, &ranges);
    capture(&rig, &board, &poses, 4, &params(), &dir, &mut |_, _| {}).unwrap();
    let cal = solve(&dir, &SolveOptions::default(), &|s| eprintln!("{s}")).unwrap();
    let r = &cal.report;
    for i in &r.per_image {
        eprintln!(
            "view {:2} {:5}: {:2} corners, RMS {:.3} px, max {:.3} px {}",
            i.view,
            i.camera,
            i.corners,
            i.rms_px.unwrap_or(f64::NAN),
            i.max_px.unwrap_or(f64::NAN),
            i.rejected.as_deref().unwrap_or("")
        );
    }
    let partial = r
        .per_image
        .iter()
        .filter(|i| i.used && i.corners < board.num_corners())
        .count();
    eprintln!(
        "{} of {} views used, {partial} partial images",
        r.views_used, r.views
    );
    assert!(partial >= 4, "only {partial} partial images used");
    assert!(r.sigma_px < 0.1, "corner scatter {} px", r.sigma_px);
    let t = truth(&rig);
    let mut worst = 0.0f64;
    for (k, p) in r.parameters.iter().enumerate() {
        let z = (p.value - t[k]) / p.std;
        eprintln!(
            "{:28} {:14.6} ± {:10.6}  true {:14.6}  z {z:+.2}",
            p.name, p.value, p.std, t[k]
        );
        worst = worst.max(z.abs());
    }
    assert!(worst < 4.0, "a parameter is {worst:.1} σ from the truth");
    let baseline_z = (r.baseline_mm.value - 300.0) / r.baseline_mm.std;
    assert!(baseline_z.abs() < 4.0, "baseline {:?}", r.baseline_mm);
    // The corners file carries each view's ids.
    for v in &cal.corners.views {
        if let (Some(px), Some(ids)) = (&v.left_px, &v.left_ids) {
            assert_eq!(px.len(), ids.len());
        }
    }
}
