//! From loose saddle points to the board's corner grid: grow a lattice from a seed
//! point by predicting each neighbour from the lattice already found, then number it
//! in board order (x along `squares_x`, handedness of a board seen from its printed
//! face, square (0, 0) black).

use std::collections::{HashMap, VecDeque};

use nalgebra::{Point2, Vector2};

/// A lattice: grid coordinates → candidate index.
pub type Lattice = HashMap<(i32, i32), usize>;

/// How far a neighbour may lie from its prediction, as a fraction of the step.
const MATCH_TOLERANCE: f64 = 0.3;

fn nearest(points: &[Point2<f64>], taken: &[bool], target: Point2<f64>, tol: f64) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, p) in points.iter().enumerate() {
        if taken[k] {
            continue;
        }
        let d = (p - target).norm();
        if d < tol && best.is_none_or(|(_, bd)| d < bd) {
            best = Some((k, d));
        }
    }
    best.map(|(k, _)| k)
}

/// Lattices grown from `seed` with each plausible pair of first steps: the seed's
/// nearest neighbours taken two at a time, when not nearly parallel. Under strong
/// perspective the nearest point across the first axis can be a diagonal one; the
/// wrong pairs grow sheared lattices that [`board_order`] refuses.
pub fn grow_candidates(points: &[Point2<f64>], seed: usize) -> Vec<Lattice> {
    let p0 = points[seed];
    let mut by_dist: Vec<(usize, f64)> = points
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != seed)
        .map(|(k, p)| (k, (p - p0).norm()))
        .collect();
    by_dist.sort_by(|a, b| a.1.total_cmp(&b.1));
    by_dist.truncate(6);
    let mut out = Vec::new();
    for (x, &(n1, d1)) in by_dist.iter().enumerate().take(3) {
        for &(n2, d2) in by_dist.iter().skip(x + 1) {
            let (a, b) = (points[n1] - p0, points[n2] - p0);
            if (a.dot(&b) / (d1 * d2)).abs() < 0.8 && d2 < 3.0 * d1 {
                out.push(grow(points, seed, a, b));
            }
        }
    }
    out
}

/// Grows a lattice from `seed` with first steps `a` (along i) and `b` (along j).
pub fn grow(points: &[Point2<f64>], seed: usize, a: Vector2<f64>, b: Vector2<f64>) -> Lattice {
    let mut lattice = Lattice::new();
    let mut taken = vec![false; points.len()];
    let mut steps: HashMap<(i32, i32), (Vector2<f64>, Vector2<f64>)> = HashMap::new();
    lattice.insert((0, 0), seed);
    taken[seed] = true;
    steps.insert((0, 0), (a, b));
    let mut queue = VecDeque::from([(0i32, 0i32)]);
    while let Some((i, j)) = queue.pop_front() {
        let p = points[lattice[&(i, j)]];
        let (sa, sb) = steps[&(i, j)];
        for (di, dj) in [(1i32, 0i32), (-1, 0), (0, 1), (0, -1)] {
            let key = (i + di, j + dj);
            if lattice.contains_key(&key) {
                continue;
            }
            let step = match lattice.get(&(i - di, j - dj)) {
                Some(&prev) => p - points[prev],
                None => sa * f64::from(di) + sb * f64::from(dj),
            };
            let Some(k) = nearest(points, &taken, p + step, MATCH_TOLERANCE * step.norm()) else {
                continue;
            };
            taken[k] = true;
            lattice.insert(key, k);
            let moved = (points[k] - p) * f64::from(di + dj);
            steps.insert(key, if di != 0 { (moved, sb) } else { (sa, moved) });
            queue.push_back(key);
        }
    }
    lattice
}

/// The lattice as a full `nx × ny` rectangle in board order (index `j·nx + i`),
/// or `None` when it is not one (found, expected).
pub fn board_order(
    points: &[Point2<f64>],
    lattice: &Lattice,
    nx: usize,
    ny: usize,
) -> Result<Vec<Point2<f64>>, (usize, usize)> {
    let expected = nx * ny;
    let (mut imin, mut imax, mut jmin, mut jmax) = (i32::MAX, i32::MIN, i32::MAX, i32::MIN);
    for &(i, j) in lattice.keys() {
        imin = imin.min(i);
        imax = imax.max(i);
        jmin = jmin.min(j);
        jmax = jmax.max(j);
    }
    let (ni, nj) = ((imax - imin + 1) as usize, (jmax - jmin + 1) as usize);
    if lattice.len() != ni * nj || lattice.len() != expected {
        return Err((lattice.len(), expected));
    }
    let swap = if (ni, nj) == (nx, ny) {
        false
    } else if (nj, ni) == (nx, ny) {
        true
    } else {
        return Err((lattice.len(), expected));
    };
    let at = |bx: usize, by: usize| -> Point2<f64> {
        let (i, j) = if swap { (by, bx) } else { (bx, by) };
        points[lattice[&(imin + i as i32, jmin + j as i32)]]
    };
    Ok((0..expected).map(|k| at(k % nx, k / nx)).collect())
}

/// Flips the board-ordered corners so that board x × board y is positive in the
/// image (a board seen from its printed face), then turns them by 180° if square
/// (0, 0) is not the darker one; `shade(p)` is the image brightness near `p`.
/// `None` when the two squares are not clearly different.
pub fn orient(
    corners: Vec<Point2<f64>>,
    nx: usize,
    ny: usize,
    shade: &dyn Fn(Point2<f64>) -> Option<f64>,
) -> Option<Vec<Point2<f64>>> {
    let idx = |i: usize, j: usize| j * nx + i;
    let mut c = corners;
    let ex = c[idx(1, 0)] - c[idx(0, 0)];
    let ey = c[idx(0, 1)] - c[idx(0, 0)];
    if ex.x * ey.y - ex.y * ey.x < 0.0 {
        // Mirror along y.
        c = (0..nx * ny)
            .map(|k| c[idx(k % nx, ny - 1 - k / nx)])
            .collect();
    }
    let ex = c[idx(1, 0)] - c[idx(0, 0)];
    let ey = c[idx(0, 1)] - c[idx(0, 0)];
    let sq00 = shade(c[idx(0, 0)] - ex * 0.5 - ey * 0.5)?;
    let sq10 = shade(c[idx(0, 0)] + ex * 0.5 - ey * 0.5)?;
    if (sq00 - sq10).abs() < 10.0 {
        return None;
    }
    if sq00 > sq10 {
        c.reverse();
    }
    Some(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grows_a_perspective_grid_and_ignores_strays() {
        // A 5×4 grid under a mild projective warp, plus two stray points.
        let mut pts: Vec<Point2<f64>> = (0..20)
            .map(|k| {
                let (i, j) = ((k % 5) as f64, (k / 5) as f64);
                let w = 1.0 + 0.03 * i + 0.02 * j;
                Point2::new(
                    (100.0 + 30.0 * i + 4.0 * j) / w,
                    (80.0 + 28.0 * j - 3.0 * i) / w,
                )
            })
            .collect();
        pts.push(Point2::new(10.0, 10.0));
        pts.push(Point2::new(400.0, 30.0));
        let lats = grow_candidates(&pts, 7);
        let lat = lats
            .iter()
            .find(|l| board_order(&pts, l, 5, 4).is_ok())
            .unwrap();
        assert_eq!(lat.len(), 20);
        let ordered = board_order(&pts, lat, 5, 4).unwrap();
        assert_eq!(ordered.len(), 20);
        assert_eq!(board_order(&pts, lat, 6, 4).unwrap_err(), (20, 24));
    }
}
