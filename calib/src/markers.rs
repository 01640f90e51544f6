//! Marker detection: black-bordered square markers ([`crate::dictionary`]) in a
//! mono image, each with its id and its four corners.
//!
//! 1. **Threshold**: a pixel is dark when it is 8 DN below the mean of a square
//!    window around it (box filter on an integral image), for half-sizes 6, 12
//!    and 24 px (a window near the marker's size keeps its border and the white
//!    gap around it apart under the projector's fall-off).
//! 2. **Quads**: 4-connected dark components of plausible size; the convex hull of
//!    a component's edge pixels and its four extreme points (farthest from the
//!    centroid, farthest from that, farthest either side of their diagonal), kept
//!    when their quadrilateral covers at least 90 % of the hull; each side
//!    re-fitted to the component's outer edge pixels, the corners at the fitted
//!    lines' intersections.
//! 3. **Decode**: the 6×6 cells sampled through the quad's homography; the border
//!    must be dark and the ring just outside (the white gap, at least a cell wide
//!    on the board) bright, with at least 12 DN between them; bits are cells
//!    brighter than the midpoint; the word goes to [`crate::dictionary::decode`]
//!    (one wrong bit corrected, two refused).
//! 4. An id found at two places is dropped at both: one of them is a misread.

use std::collections::HashMap;

use nalgebra::{Matrix3, Point2, Vector2, Vector3};

use crate::dictionary::{decode, MARKER_BITS, MARKER_CELLS};
use crate::fimage::FImage;
use crate::zhang::homography;

/// Half-sizes of the thresholding windows, pixels.
const WINDOW_HALF_PX: [usize; 3] = [6, 12, 24];
/// How far below the local mean a dark pixel lies, DN (several times the sensor
/// noise of a white surface, far less than the black/white contrast).
const THRESHOLD_OFFSET_DN: f32 = 8.0;
/// Least marker side in the image, pixels (2 px per cell).
const MIN_SIDE_PX: f64 = 2.0 * MARKER_CELLS as f64;
/// Least brightness difference between the white gap and the black border, DN.
const MIN_CONTRAST_DN: f64 = 12.0;
/// A component is a quad when the quad's area is at least this fraction of the
/// hull's (a sheared blob or two merged squares leave much of the hull out).
const MIN_QUAD_FILL: f64 = 0.9;

/// A decoded marker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    pub id: usize,
    /// Image corners in the marker's own order: board (min x, min y), (max x,
    /// min y), (max x, max y), (min x, max y).
    pub corners_px: [Point2<f64>; 4],
    /// Bits corrected when decoding (0 or 1).
    pub bit_errors: u32,
}

fn integral(img: &FImage) -> Vec<f64> {
    let (w, h) = (img.width, img.height);
    let mut s = vec![0f64; (w + 1) * (h + 1)];
    for j in 0..h {
        let mut row = 0f64;
        for i in 0..w {
            row += f64::from(img.at(i, j));
            s[(j + 1) * (w + 1) + i + 1] = s[j * (w + 1) + i + 1] + row;
        }
    }
    s
}

/// Dark mask: `img < local mean − offset`, window `(2r + 1)²` clamped to the image.
fn threshold(img: &FImage, sums: &[f64], r: usize) -> Vec<bool> {
    let (w, h) = (img.width, img.height);
    let mut out = vec![false; w * h];
    for j in 0..h {
        let (j0, j1) = (j.saturating_sub(r), (j + r + 1).min(h));
        for i in 0..w {
            let (i0, i1) = (i.saturating_sub(r), (i + r + 1).min(w));
            let s = sums[j1 * (w + 1) + i1] - sums[j0 * (w + 1) + i1] - sums[j1 * (w + 1) + i0]
                + sums[j0 * (w + 1) + i0];
            let mean = s / ((j1 - j0) * (i1 - i0)) as f64;
            out[j * w + i] = f64::from(img.at(i, j)) < mean - f64::from(THRESHOLD_OFFSET_DN);
        }
    }
    out
}

/// 4-connected components of `mask`, as pixel lists.
fn components(mask: &[bool], w: usize, h: usize) -> Vec<Vec<(usize, usize)>> {
    let mut label = vec![false; mask.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || label[start] {
            continue;
        }
        let mut comp = Vec::new();
        label[start] = true;
        stack.push(start);
        while let Some(k) = stack.pop() {
            let (i, j) = (k % w, k / w);
            comp.push((i, j));
            let mut visit = |n: usize| {
                if mask[n] && !label[n] {
                    label[n] = true;
                    stack.push(n);
                }
            };
            if i > 0 {
                visit(k - 1);
            }
            if i + 1 < w {
                visit(k + 1);
            }
            if j > 0 {
                visit(k - w);
            }
            if j + 1 < h {
                visit(k + w);
            }
        }
        out.push(comp);
    }
    out
}

fn cross(o: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// Convex hull (Andrew's monotone chain), counter-clockwise in a y-up frame.
fn hull(mut pts: Vec<Point2<f64>>) -> Vec<Point2<f64>> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut lower: Vec<Point2<f64>> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<Point2<f64>> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

fn polygon_area(p: &[Point2<f64>]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|k| p[k].x * p[(k + 1) % n].y - p[(k + 1) % n].x * p[k].y)
        .sum::<f64>()
        .abs()
}

/// The four extreme points of a convex hull, in hull order, when they span a
/// quadrilateral that fills it.
fn quad_of_hull(h: &[Point2<f64>]) -> Option<[Point2<f64>; 4]> {
    if h.len() < 4 {
        return None;
    }
    let c = h.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / h.len() as f64;
    let far = |from: Vector2<f64>| {
        (0..h.len()).max_by(|a, b| {
            (h[*a].coords - from)
                .norm()
                .total_cmp(&(h[*b].coords - from).norm())
        })
    };
    let a = far(c)?;
    let b = far(h[a].coords)?;
    let side = |k: usize| cross(h[a], h[b], h[k]);
    let p = (0..h.len()).max_by(|x, y| side(*x).total_cmp(&side(*y)))?;
    let q = (0..h.len()).min_by(|x, y| side(*x).total_cmp(&side(*y)))?;
    if side(p) <= 0.0 || side(q) >= 0.0 {
        return None;
    }
    // Hull order: a, then the extremes in the order the hull visits them.
    let mut idx = [a, b, p, q];
    idx.sort_unstable_by_key(|&k| (k + h.len() - a) % h.len());
    let quad = idx.map(|k| h[k]);
    (polygon_area(&quad) >= MIN_QUAD_FILL * polygon_area(h)).then_some(quad)
}

/// Total-least-squares line through points: (a point on it, unit direction).
fn fit_line(pts: &[Point2<f64>]) -> Option<(Point2<f64>, Vector2<f64>)> {
    if pts.len() < 3 {
        return None;
    }
    let c = pts.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / pts.len() as f64;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = p.coords - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((Point2::from(c), Vector2::new(angle.cos(), angle.sin())))
}

fn intersect(
    l1: (Point2<f64>, Vector2<f64>),
    l2: (Point2<f64>, Vector2<f64>),
) -> Option<Point2<f64>> {
    let (p, d) = l1;
    let (q, e) = l2;
    let den = d.x * e.y - d.y * e.x;
    if den.abs() < 1e-9 {
        return None;
    }
    let t = ((q.x - p.x) * e.y - (q.y - p.y) * e.x) / den;
    Some(p + d * t)
}

/// Re-fits each side of `quad` to the component's outer edge pixels (those
/// within half a cell of the side, away from the corners), moved half a pixel
/// outwards (a dark pixel's centre lies about that far inside the edge).
fn refine_quad(quad: [Point2<f64>; 4], edge: &[Point2<f64>]) -> Option<[Point2<f64>; 4]> {
    let centre = quad.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / 4.0;
    let mut lines = Vec::with_capacity(4);
    for k in 0..4 {
        let (a, b) = (quad[k], quad[(k + 1) % 4]);
        let len = (b - a).norm();
        let t = (b - a) / len;
        let n = Vector2::new(-t.y, t.x);
        let tol = (0.5 * len / MARKER_CELLS as f64).max(1.0);
        let on: Vec<Point2<f64>> = edge
            .iter()
            .filter(|p| {
                let s = (*p - a).dot(&t) / len;
                (0.15..=0.85).contains(&s) && (*p - a).dot(&n).abs() < tol
            })
            .copied()
            .collect();
        let (p, d) = fit_line(&on)?;
        let out = if (p.coords - centre).dot(&Vector2::new(-d.y, d.x)) > 0.0 {
            Vector2::new(-d.y, d.x)
        } else {
            Vector2::new(d.y, -d.x)
        };
        lines.push((p + out * 0.5, d));
    }
    let mut q = [Point2::origin(); 4];
    for k in 0..4 {
        q[k] = intersect(lines[(k + 3) % 4], lines[k])?;
        if (q[k] - quad[k]).norm() > 0.25 * (quad[(k + 1) % 4] - quad[k]).norm() {
            return None;
        }
    }
    Some(q)
}

/// The pixel at marker-cell coordinates `(u, v)` (0–6 across the marker).
fn at(h: &Matrix3<f64>, u: f64, v: f64) -> Point2<f64> {
    let p = h * Vector3::new(u, v, 1.0);
    Point2::new(p.x / p.z, p.y / p.z)
}

/// Mean over the centre half of cell `(c, r)` (3×3 samples).
fn cell_mean(img: &FImage, h: &Matrix3<f64>, c: f64, r: f64) -> Option<f64> {
    let mut s = 0.0;
    for dv in [-0.25, 0.0, 0.25] {
        for du in [-0.25, 0.0, 0.25] {
            let p = at(h, c + 0.5 + du, r + 0.5 + dv);
            s += img.sample(p.x, p.y)?;
        }
    }
    Some(s / 9.0)
}

/// Reads the marker inside `quad` (image corners, any start, same handedness as
/// the board: `(q1 − q0) × (q3 − q0) > 0`).
pub(crate) fn read_marker(img: &FImage, quad: [Point2<f64>; 4]) -> Option<Marker> {
    let n = MARKER_CELLS as f64;
    let unit = [
        Point2::new(0.0, 0.0),
        Point2::new(n, 0.0),
        Point2::new(n, n),
        Point2::new(0.0, n),
    ];
    let h = homography(&unit, &quad)?;
    let mut border = Vec::new();
    let mut inner = [[0.0f64; MARKER_BITS]; MARKER_BITS];
    for r in 0..MARKER_CELLS {
        for c in 0..MARKER_CELLS {
            let v = cell_mean(img, &h, c as f64, r as f64)?;
            if r == 0 || c == 0 || r == MARKER_CELLS - 1 || c == MARKER_CELLS - 1 {
                border.push(v);
            } else {
                inner[r - 1][c - 1] = v;
            }
        }
    }
    // The white gap: the ring of cells just outside the border, sampled at its middle.
    let mut gap = Vec::new();
    for k in 0..MARKER_CELLS {
        let t = k as f64 + 0.5;
        for (u, v) in [(t, -0.5), (t, n + 0.5), (-0.5, t), (n + 0.5, t)] {
            let p = at(&h, u, v);
            gap.push(img.sample(p.x, p.y)?);
        }
    }
    let dark = border.iter().sum::<f64>() / border.len() as f64;
    let bright = gap.iter().sum::<f64>() / gap.len() as f64;
    if bright - dark < MIN_CONTRAST_DN {
        return None;
    }
    let mid = 0.5 * (dark + bright);
    if border.iter().any(|v| *v >= mid) || gap.iter().any(|v| *v <= mid) {
        return None;
    }
    let mut word = 0u16;
    for (r, row) in inner.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            if *v > mid {
                word |= 1 << (15 - (MARKER_BITS * r + c));
            }
        }
    }
    let d = decode(word)?;
    // Read turned by `rotation` quarter turns clockwise: the marker's own corner k
    // is the quad's corner k + rotation.
    Some(Marker {
        id: d.id,
        corners_px: std::array::from_fn(|k| quad[(k + d.rotation) % 4]),
        bit_errors: d.bit_errors,
    })
}

/// Quad candidates of one dark mask.
fn quads(mask: &[bool], w: usize, h: usize) -> Vec<[Point2<f64>; 4]> {
    let min_area = (4.0 * MIN_SIDE_PX * MIN_SIDE_PX / MARKER_CELLS as f64) as usize;
    let max_area = w * h / 4;
    let mut out = Vec::new();
    for comp in components(mask, w, h) {
        if comp.len() < min_area || comp.len() > max_area {
            continue;
        }
        let inside = |i: isize, j: isize| {
            i >= 0
                && j >= 0
                && (i as usize) < w
                && (j as usize) < h
                && mask[j as usize * w + i as usize]
        };
        let edge: Vec<Point2<f64>> = comp
            .iter()
            .filter(|&&(i, j)| {
                let (i, j) = (i as isize, j as isize);
                !(inside(i - 1, j) && inside(i + 1, j) && inside(i, j - 1) && inside(i, j + 1))
            })
            .map(|&(i, j)| Point2::new(i as f64, j as f64))
            .collect();
        let hl = hull(edge.clone());
        let Some(q) = quad_of_hull(&hl) else {
            continue;
        };
        if (0..4).any(|k| (q[(k + 1) % 4] - q[k]).norm() < MIN_SIDE_PX) {
            continue;
        }
        let Some(mut q) = refine_quad(q, &edge) else {
            continue;
        };
        // Board handedness in the image (y down): (q1 − q0) × (q3 − q0) > 0.
        if cross(q[0], q[1], q[3]) < 0.0 {
            q.reverse();
        }
        out.push(q);
    }
    out
}

/// Every marker found in a mono8 image (see the module doc), in id order.
pub fn find_markers(img: &image::GrayImage) -> Vec<Marker> {
    detect_markers(&FImage::from_gray(img))
}

/// [`find_markers`] on a float image.
pub(crate) fn detect_markers(img: &FImage) -> Vec<Marker> {
    let sums = integral(img);
    let mut found: HashMap<usize, Vec<Marker>> = HashMap::new();
    for r in WINDOW_HALF_PX {
        let mask = threshold(img, &sums, r);
        for q in quads(&mask, img.width, img.height) {
            if let Some(m) = read_marker(img, q) {
                found.entry(m.id).or_default().push(m);
            }
        }
    }
    let mut out: Vec<Marker> = found
        .into_values()
        .filter_map(|ms| {
            // The same marker from several windows: the corners agree to a fraction
            // of its side. Elsewhere: two markers read as one id, keep neither.
            let first = ms[0];
            let side = (first.corners_px[1] - first.corners_px[0]).norm();
            ms.iter()
                .all(|m| (m.corners_px[0] - first.corners_px[0]).norm() < 0.25 * side)
                .then(|| *ms.iter().min_by_key(|m| m.bit_errors).unwrap_or(&first))
        })
        .collect();
    out.sort_by_key(|m| m.id);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dictionary::{bit, dictionary, rotate};

    /// A marker of `code` drawn axis-aligned (cell `cell_px` pixels, white around it
    /// four cells wide, 4×4 supersampled), then turned by `quarter_turns` clockwise.
    fn draw(code: u16, cell_px: usize, quarter_turns: usize) -> FImage {
        let n = (MARKER_CELLS + 8) * cell_px;
        let ss = 4;
        let mut data = vec![0f32; n * n];
        for j in 0..n {
            for i in 0..n {
                let mut acc = 0.0;
                for b in 0..ss {
                    for a in 0..ss {
                        let x = (i as f64 + (a as f64 + 0.5) / ss as f64) / cell_px as f64 - 4.0;
                        let y = (j as f64 + (b as f64 + 0.5) / ss as f64) / cell_px as f64 - 4.0;
                        let inside = (0.0..MARKER_CELLS as f64).contains(&x)
                            && (0.0..MARKER_CELLS as f64).contains(&y);
                        let (c, r) = (x as usize, y as usize);
                        let white = !inside
                            || (c > 0
                                && r > 0
                                && c < MARKER_CELLS - 1
                                && r < MARKER_CELLS - 1
                                && bit(code, r - 1, c - 1));
                        acc += if white { 200.0 } else { 20.0 };
                    }
                }
                data[j * n + i] = (acc / (ss * ss) as f64) as f32;
            }
        }
        let img = FImage {
            width: n,
            height: n,
            data,
        };
        let mut out = img.clone();
        for _ in 0..quarter_turns {
            let src = out.clone();
            for j in 0..n {
                for i in 0..n {
                    // Clockwise: the pixel at (i, j) comes from (j, n − 1 − i).
                    out.data[j * n + i] = src.at(j, n - 1 - i);
                }
            }
        }
        out.gaussian(0.5)
    }

    #[test]
    fn a_drawn_marker_is_found_with_its_id_in_every_rotation() {
        let id = 7;
        for q in 0..4 {
            let img = draw(dictionary()[id], 5, q);
            let m = detect_markers(&img);
            assert_eq!(m.len(), 1, "turn {q}: {m:?}");
            assert_eq!((m[0].id, m[0].bit_errors), (id, 0));
            // The marker's own first corner (board min x, min y) turns with it:
            // top-left, top-right, bottom-right, bottom-left of the image.
            let (lo, hi) = (20.0 - 0.5, 50.0 - 0.5);
            let expect = [(lo, lo), (hi, lo), (hi, hi), (lo, hi)][q];
            let c = m[0].corners_px[0];
            // Corners of a thresholded blob, re-fitted to its edge pixels: within
            // half a pixel (the edge pixels' own quantisation).
            assert!(
                (c.x - expect.0).abs() < 0.5 && (c.y - expect.1).abs() < 0.5,
                "turn {q}: corner {c} vs {expect:?}"
            );
        }
    }

    #[test]
    fn a_marker_with_one_wrong_cell_is_corrected_and_two_are_refused() {
        let code = dictionary()[3];
        let one = draw(code ^ (1 << 6), 5, 1);
        let m = detect_markers(&one);
        assert_eq!(m.len(), 1);
        assert_eq!((m[0].id, m[0].bit_errors), (3, 1));
        let two = draw(code ^ (1 << 6) ^ (1 << 9), 5, 0);
        assert!(detect_markers(&two).is_empty());
        // A word of the dictionary's rotations is the same marker, not another one.
        let turned = draw(rotate(code, 2), 5, 0);
        assert_eq!(detect_markers(&turned)[0].id, 3);
    }

    #[test]
    fn black_and_white_squares_are_not_markers() {
        assert!(detect_markers(&draw(0, 5, 0)).is_empty());
        assert!(detect_markers(&draw(u16::MAX, 5, 0)).is_empty());
    }
}
