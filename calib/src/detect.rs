//! Board detection. A chessboard: saddle points of the smoothed image (Hessian
//! response, non-maximum suppression), kept only where a ring around them
//! alternates dark / bright four times (an X-junction, not the L-corner of an outer
//! square), grown into the board's lattice, numbered, refined to sub-pixel accuracy
//! ([`crate::subpix`]), and checked for blur. A view is rejected, with the reason,
//! when the board is not found, only partly found, or too blurred. A `charuco`
//! board goes to [`crate::charuco`]: any part of it with enough identified corners
//! counts.

use image::GrayImage;
use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::board::{Board, BoardKind};
use crate::charuco::detect_charuco;
use crate::fimage::FImage;
use crate::grid::{board_order, grow_candidates, orient};
use crate::subpix::{refine_corner, GRADIENT_SIGMA_PX};

/// Smoothing before the saddle response, pixels (finds X-junctions of squares from
/// ~10 px up).
const DETECT_SIGMA_PX: f64 = 1.5;
/// Candidates below this fraction of the strongest response are ignored.
const RESPONSE_FRACTION: f32 = 0.05;
/// Samples on the ring of the X-junction test.
const RING_SAMPLES: usize = 48;
/// Least dark-to-bright contrast on the ring, DN.
const RING_CONTRAST_DN: f64 = 12.0;
/// Edge profiles of a chessboard reach 0.3 of the corner spacing to either side.
const CHESS_EDGE_HALF: f64 = 0.3;

/// Default [`DetectOptions::min_corners`]: a view's pose has 6 unknowns, so 8
/// corners (16 coordinates) leave it over-determined, and its homography for
/// Zhang's initialisation (8 unknowns) too.
pub const DEFAULT_MIN_CORNERS: usize = 8;

/// Detector settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectOptions {
    /// Views whose median edge spread (Gaussian σ of the black/white edges,
    /// pixels) exceeds this are rejected as too blurred.
    pub max_edge_sigma_px: f64,
    /// A `charuco` view needs at least this many identified corners, spanning two
    /// rows and two columns (a chessboard view needs all of them).
    pub min_corners: usize,
}

impl Default for DetectOptions {
    /// 1.5 px: three to four times the rig's optical blur over the working volume
    /// (σ 0.3–0.5 px incl. the pixel area), i.e. a view far out of focus or moved.
    fn default() -> Self {
        DetectOptions {
            max_edge_sigma_px: 1.5,
            min_corners: DEFAULT_MIN_CORNERS,
        }
    }
}

/// Corners of one view, pixels, with their board corner indices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    pub corners_px: Vec<[f64; 2]>,
    /// Board corner index of each corner ([`Board::corner_board_m`]), ascending:
    /// `0..n` for a chessboard, the identified subset for a `charuco` board.
    pub corner_ids: Vec<usize>,
    /// Median edge spread, pixels (Gaussian σ, including the pixel area).
    pub edge_sigma_px: f64,
}

/// Why a view was not used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Rejection {
    /// Fewer than four X-junctions: no board in view.
    NotFound { candidates: usize },
    /// Only part of the board was found (out of the image, shadowed, occluded).
    Partial { found: usize, expected: usize },
    /// The lattice was found but square (0, 0) could not be told apart.
    Ambiguous,
    /// Sub-pixel refinement failed at a corner.
    RefinementFailed { corner: usize },
    /// Edges are blurred beyond the limit.
    TooBlurred { edge_sigma_px: f64, limit_px: f64 },
    /// Too few corners identified on a `charuco` board.
    TooFewCorners {
        found: usize,
        markers: usize,
        min: usize,
    },
    /// Found by this camera only, and the solve uses views both cameras found.
    OtherCameraMissed,
    /// Views both cameras found, corners both identified (`stereo_views_only`):
    /// too few of them, or all in one row or column.
    TooFewCommonCorners { common: usize, min: usize },
    /// The board is seen too obliquely (decided after the initial poses).
    TooOblique { angle_deg: f64, limit_deg: f64 },
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::NotFound { candidates } => {
                write!(f, "no board found ({candidates} X-junctions)")
            }
            Rejection::Partial { found, expected } => write!(
                f,
                "partly detected: the largest lattice found has {found} corners, not the \
                 board's full rectangle of {expected}"
            ),
            Rejection::Ambiguous => write!(f, "orientation ambiguous (square 0,0 unclear)"),
            Rejection::RefinementFailed { corner } => {
                write!(f, "sub-pixel refinement failed at corner {corner}")
            }
            Rejection::TooBlurred {
                edge_sigma_px,
                limit_px,
            } => write!(
                f,
                "too blurred: edge sigma {edge_sigma_px:.2} px > {limit_px:.2} px"
            ),
            Rejection::TooFewCorners {
                found,
                markers,
                min,
            } => write!(
                f,
                "{found} corners identified from {markers} markers: fewer than {min}, or all \
                 in one row or column"
            ),
            Rejection::OtherCameraMissed => {
                write!(f, "the other camera missed the board (stereo views only)")
            }
            Rejection::TooFewCommonCorners { common, min } => write!(
                f,
                "{common} corners identified by both cameras: fewer than {min}, or all in one \
                 row or column (stereo views only)"
            ),
            Rejection::TooOblique {
                angle_deg,
                limit_deg,
            } => write!(f, "too oblique: {angle_deg:.1}° > {limit_deg:.1}°"),
        }
    }
}

/// Local maxima of the saddle response.
fn saddle_candidates(smooth: &FImage) -> Vec<Point2<f64>> {
    let r = smooth.saddle_response();
    let max = r.data.iter().copied().fold(0f32, f32::max);
    if max <= 0.0 {
        return Vec::new();
    }
    let thr = RESPONSE_FRACTION * max;
    let (w, h) = (r.width, r.height);
    let nms = 3usize;
    let mut out = Vec::new();
    for j in nms..h.saturating_sub(nms) {
        for i in nms..w.saturating_sub(nms) {
            let v = r.at(i, j);
            if v < thr {
                continue;
            }
            let mut is_max = true;
            'win: for b in j - nms..=j + nms {
                for a in i - nms..=i + nms {
                    let u = r.at(a, b);
                    if u > v || (u == v && (b, a) < (j, i)) {
                        is_max = false;
                        break 'win;
                    }
                }
            }
            if is_max {
                // Parabolic peak interpolation per axis.
                let px = |a: f32, c: f32, b: f32| {
                    let den = a - 2.0 * c + b;
                    if den.abs() > 1e-12 {
                        f64::from(0.5 * (a - b) / den).clamp(-0.5, 0.5)
                    } else {
                        0.0
                    }
                };
                let dx = px(r.at(i - 1, j), v, r.at(i + 1, j));
                let dy = px(r.at(i, j - 1), v, r.at(i, j + 1));
                out.push(Point2::new(i as f64 + dx, j as f64 + dy));
            }
        }
    }
    out
}

/// True when the ring of `radius_px` around `p` crosses dark/bright four times.
pub(crate) fn is_x_junction(img: &FImage, p: Point2<f64>, radius_px: f64) -> bool {
    let vals: Option<Vec<f64>> = (0..RING_SAMPLES)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / RING_SAMPLES as f64;
            img.sample(p.x + radius_px * a.cos(), p.y + radius_px * a.sin())
        })
        .collect();
    let Some(vals) = vals else {
        return false;
    };
    let (lo, hi) = vals
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
    if hi - lo < RING_CONTRAST_DN {
        return false;
    }
    let mid = 0.5 * (lo + hi);
    let bright: Vec<bool> = vals.iter().map(|v| *v > mid).collect();
    let changes = (0..RING_SAMPLES)
        .filter(|&k| bright[k] != bright[(k + 1) % RING_SAMPLES])
        .count();
    changes == 4
}

/// Gaussian σ of the edge between two neighbouring corners, from its profile
/// across the edge (`half_fraction` of their distance to either side of the
/// midpoint): contrast / (max slope · √(2π)).
/// The median of a view's edge blurs (px), or the view rejected as too blurred
/// when it exceeds `opts.max_edge_sigma_px` (or no edge was measured).
pub(crate) fn sharp_enough(mut sigmas: Vec<f64>, opts: &DetectOptions) -> Result<f64, Rejection> {
    sigmas.sort_by(f64::total_cmp);
    let edge_sigma_px = sigmas.get(sigmas.len() / 2).copied().unwrap_or(f64::NAN);
    if edge_sigma_px.is_nan() || edge_sigma_px > opts.max_edge_sigma_px {
        return Err(Rejection::TooBlurred {
            edge_sigma_px,
            limit_px: opts.max_edge_sigma_px,
        });
    }
    Ok(edge_sigma_px)
}

pub(crate) fn edge_sigma(
    img: &FImage,
    p: Point2<f64>,
    q: Point2<f64>,
    half_fraction: f64,
) -> Option<f64> {
    let d = q - p;
    let len = d.norm();
    let t = d / len;
    let n = Vector2::new(-t.y, t.x);
    let m = p + d * 0.5;
    let half = half_fraction * len;
    let step = 0.25;
    let count = (2.0 * half / step) as usize + 1;
    let prof: Option<Vec<f64>> = (0..count)
        .map(|k| {
            let s = -half + k as f64 * step;
            img.sample(m.x + n.x * s, m.y + n.y * s)
        })
        .collect();
    let prof = prof?;
    let edge = count / 5;
    let lo_mean = prof[..edge].iter().sum::<f64>() / edge as f64;
    let hi_mean = prof[count - edge..].iter().sum::<f64>() / edge as f64;
    let contrast = (hi_mean - lo_mean).abs();
    let slope = prof
        .windows(2)
        .map(|w| ((w[1] - w[0]) / step).abs())
        .fold(0.0, f64::max);
    (contrast > RING_CONTRAST_DN && slope > 0.0)
        .then(|| contrast / (slope * (2.0 * std::f64::consts::PI).sqrt()))
}

/// Detects the board's inner corners in a mono8 image.
pub fn detect(
    img: &GrayImage,
    board: &Board,
    opts: &DetectOptions,
) -> Result<Detection, Rejection> {
    let raw = FImage::from_gray(img);
    if board.kind == BoardKind::Charuco {
        return detect_charuco(&raw, board, opts);
    }
    let smooth = raw.gaussian(DETECT_SIGMA_PX);
    let cands = saddle_candidates(&smooth);
    // Ring radius from each candidate's nearest neighbour (a third of the spacing).
    let kept: Vec<Point2<f64>> = cands
        .iter()
        .filter(|p| {
            let nn = cands
                .iter()
                .map(|q| (*q - **p).norm())
                .filter(|d| *d > 1e-9)
                .fold(f64::MAX, f64::min);
            nn < f64::MAX && is_x_junction(&smooth, **p, (nn / 3.0).max(2.5))
        })
        .copied()
        .collect();
    if kept.len() < 4 {
        return Err(Rejection::NotFound {
            candidates: kept.len(),
        });
    }
    let (nx, ny) = (board.corners_x(), board.corners_y());
    let centroid = kept.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / kept.len() as f64;
    let mut seeds: Vec<usize> = (0..kept.len()).collect();
    seeds.sort_by(|a, b| {
        (kept[*a].coords - centroid)
            .norm()
            .total_cmp(&(kept[*b].coords - centroid).norm())
    });
    let mut best = (0usize, board.num_corners());
    let mut ordered = None;
    'seeds: for &seed in seeds.iter().take(6) {
        for lattice in grow_candidates(&kept, seed) {
            match board_order(&kept, &lattice, nx, ny) {
                Ok(c) => {
                    ordered = Some(c);
                    break 'seeds;
                }
                Err((found, expected)) => {
                    if found > best.0 {
                        best = (found, expected);
                    }
                }
            }
        }
    }
    let Some(ordered) = ordered else {
        return Err(Rejection::Partial {
            found: best.0,
            expected: best.1,
        });
    };
    let shade = |p: Point2<f64>| smooth.sample(p.x, p.y);
    let ordered = orient(ordered, nx, ny, &shade).ok_or(Rejection::Ambiguous)?;
    // Sub-pixel refinement, window from the local spacing.
    let (gx, gy) = raw.gaussian(GRADIENT_SIGMA_PX).gradient();
    let mut corners_px = Vec::with_capacity(ordered.len());
    for (k, p) in ordered.iter().enumerate() {
        let (i, j) = (k % nx, k / nx);
        let mut spacing = f64::MAX;
        for (di, dj) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
            let (a, b) = (i as i64 + di, j as i64 + dj);
            if a >= 0 && b >= 0 && (a as usize) < nx && (b as usize) < ny {
                spacing = spacing.min((ordered[b as usize * nx + a as usize] - p).norm());
            }
        }
        let hw = (0.3 * spacing).round().clamp(3.0, 12.0) as usize;
        let q = refine_corner(&gx, &gy, *p, hw).ok_or(Rejection::RefinementFailed { corner: k })?;
        corners_px.push(q);
    }
    let mut sigmas: Vec<f64> = Vec::new();
    for k in 0..corners_px.len() {
        let (i, j) = (k % nx, k / nx);
        if i + 1 < nx {
            sigmas.extend(edge_sigma(
                &raw,
                corners_px[k],
                corners_px[k + 1],
                CHESS_EDGE_HALF,
            ));
        }
        if j + 1 < ny {
            sigmas.extend(edge_sigma(
                &raw,
                corners_px[k],
                corners_px[k + nx],
                CHESS_EDGE_HALF,
            ));
        }
    }
    let edge_sigma_px = sharp_enough(sigmas, opts)?;
    Ok(Detection {
        corners_px: corners_px.iter().map(|p| [p.x, p.y]).collect(),
        corner_ids: (0..board.num_corners()).collect(),
        edge_sigma_px,
    })
}
