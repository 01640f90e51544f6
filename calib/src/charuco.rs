//! ChArUco-like board detection: the inner corners that the markers around them
//! name, so that a view of part of the board gives corners with their ids.
//!
//! Markers come from [`crate::markers`]. Each marker's four corners and their
//! known board positions give a homography of its square's neighbourhood; every
//! inner corner touches two white squares, and is kept only when **both** of
//! their markers were found and predict it at the same place (within
//! 0.2 of a square side: a misread id would name corners at least a
//! whole square away). The mean prediction is refined to sub-pixel accuracy
//! (the crate's `subpix` refinement, gradients of the image smoothed by σ 1 px, not the
//! chessboard's 2 px) with a window that stays clear of the markers, and the
//! result must still be an X-junction (an occluder over the corner fails).

use nalgebra::{Matrix3, Point2, Vector3};

use crate::board::Board;
use crate::detect::{edge_sigma, is_x_junction, sharp_enough, DetectOptions, Detection, Rejection};
use crate::fimage::FImage;
use crate::markers::{detect_markers, Marker};
use crate::subpix::{refine_corner, NARROW_GRADIENT_SIGMA_PX};
use crate::zhang::homography;

/// Largest distance between the two markers' predictions of a corner, as a
/// fraction of the square's side in the image.
const AGREEMENT: f64 = 0.2;
/// Smoothing of the image for the X-junction test, pixels (as the chessboard's).
const SMOOTH_SIGMA_PX: f64 = 1.5;

fn project(h: &Matrix3<f64>, x: f64, y: f64) -> Point2<f64> {
    let p = h * Vector3::new(x, y, 1.0);
    Point2::new(p.x / p.z, p.y / p.z)
}

/// The board-plane → image homography of one marker (from its four corners).
fn marker_homography(board: &Board, m: &Marker) -> Option<Matrix3<f64>> {
    let c = board.marker_corners_board_m(m.id)?;
    homography(&c.map(|p| p.xy()), &m.corners_px)
}

/// Detects a `charuco` board's corners with their ids (see the module doc).
pub(crate) fn detect_charuco(
    raw: &FImage,
    board: &Board,
    opts: &DetectOptions,
) -> Result<Detection, Rejection> {
    let markers = detect_markers(raw);
    let mut by_id: Vec<Option<Matrix3<f64>>> = vec![None; board.num_markers()];
    for m in &markers {
        if let Some(slot) = by_id.get_mut(m.id) {
            *slot = marker_homography(board, m);
        }
    }
    let (s, g) = (
        board.square_m(),
        0.5 * (board.square_m() - board.marker_m().unwrap_or(0.0)),
    );
    let smooth = raw.gaussian(SMOOTH_SIGMA_PX);
    let (gx, gy) = raw.gaussian(NARROW_GRADIENT_SIGMA_PX).gradient();
    let mut ids = Vec::new();
    let mut corners = Vec::new();
    // Square side and gap in the image at each kept corner, pixels.
    let mut scale_px = Vec::new();
    for index in 0..board.num_corners() {
        let [m1, m2] = board.corner_markers(index);
        let (Some(h1), Some(h2)) = (by_id[m1], by_id[m2]) else {
            continue;
        };
        let c = board.corner_board_m(index);
        let (p1, p2) = (project(&h1, c.x, c.y), project(&h2, c.x, c.y));
        // The square's side in the image near the corner, from both predictions.
        let side = 0.5
            * ((project(&h1, c.x + s, c.y) - p1).norm() + (project(&h2, c.x, c.y + s) - p2).norm());
        if (p1 - p2).norm() > AGREEMENT * side {
            continue;
        }
        let start = Point2::from(0.5 * (p1.coords + p2.coords));
        let gap_px = side * g / s;
        // Half-window: the chessboard's 0.3 side, but at most half the white gap, so
        // that the Gaussian window (σ 0.6 × half) hardly reaches a marker's edges.
        let hw = (0.3 * side).min(0.5 * gap_px).round().clamp(3.0, 12.0) as usize;
        let Some(q) = refine_corner(&gx, &gy, start, hw) else {
            continue;
        };
        if !is_x_junction(&smooth, q, (0.5 * gap_px).max(2.5)) {
            continue;
        }
        ids.push(index);
        corners.push(q);
        scale_px.push((side, gap_px));
    }
    let rows = {
        let mut r: Vec<usize> = ids.iter().map(|k| k / board.corners_x()).collect();
        r.dedup();
        r.len()
    };
    let cols = {
        let mut c: Vec<usize> = ids.iter().map(|k| k % board.corners_x()).collect();
        c.sort_unstable();
        c.dedup();
        c.len()
    };
    if ids.len() < opts.min_corners || rows < 2 || cols < 2 {
        return Err(Rejection::TooFewCorners {
            found: ids.len(),
            markers: markers.len(),
            min: opts.min_corners,
        });
    }
    // Edge blur between neighbouring corners found, profiles kept inside the gap.
    let nx = board.corners_x();
    let mut sigmas = Vec::new();
    for (a, &ia) in ids.iter().enumerate() {
        for (step, ok) in [(1, ia % nx + 1 < nx), (nx, true)] {
            if !ok {
                continue;
            }
            if let Ok(b) = ids.binary_search(&(ia + step)) {
                let (side, gap_px) = scale_px[a];
                let half_fraction = 0.8 * gap_px / side;
                sigmas.extend(edge_sigma(raw, corners[a], corners[b], half_fraction));
            }
        }
    }
    let edge_sigma_px = sharp_enough(sigmas, opts)?;
    Ok(Detection {
        corners_px: corners.iter().map(|p| [p.x, p.y]).collect(),
        corner_ids: ids,
        edge_sigma_px,
    })
}
