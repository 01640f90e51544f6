//! Completion error by distance into the holes of a refiner's input: the pixels of
//! the set `all` binned by their chessboard distance (px) to the nearest pixel where
//! the rough flow the refiner took is valid. Distance 0 is the rough flow's own
//! support; the farther into a hole, the more the output is extrapolation.

use serde::{Deserialize, Serialize};

use super::sets::{epe_over, SetEpe};
use crate::io::FlowImage;

/// Bin edges in px: [0, 1) is the input's support, then holes 1, 2–3, 4–7, 8–15 and
/// ≥ 16 px deep.
pub const HOLE_BIN_EDGES_PX: [u32; 6] = [0, 1, 2, 4, 8, 16];

/// Chessboard (L∞) distance in px from every pixel to the nearest `valid` pixel
/// (0 on valid pixels; `u32::MAX` everywhere when no pixel is valid). Exact: two
/// raster passes over the 8-neighbourhood with unit steps.
///
/// ```
/// use scan::metrics::chessboard_distance;
/// // 5×1 row, valid only at x = 0
/// let d = chessboard_distance(&[true, false, false, false, false], 5, 1);
/// assert_eq!(d, vec![0, 1, 2, 3, 4]);
/// // 3×3, valid only in the centre: every other pixel is 1 away (diagonals too)
/// let mut v = vec![false; 9];
/// v[4] = true;
/// assert_eq!(chessboard_distance(&v, 3, 3), vec![1, 1, 1, 1, 0, 1, 1, 1, 1]);
/// ```
pub fn chessboard_distance(valid: &[bool], width: usize, height: usize) -> Vec<u32> {
    let mut d: Vec<u32> = valid
        .iter()
        .map(|&v| if v { 0 } else { u32::MAX })
        .collect();
    if d.len() != width * height {
        return d;
    }
    let at = |x: usize, y: usize| y * width + x;
    for y in 0..height {
        for x in 0..width {
            let mut m = d[at(x, y)];
            if x > 0 {
                m = m.min(d[at(x - 1, y)].saturating_add(1));
            }
            if y > 0 {
                m = m.min(d[at(x, y - 1)].saturating_add(1));
                if x > 0 {
                    m = m.min(d[at(x - 1, y - 1)].saturating_add(1));
                }
                if x + 1 < width {
                    m = m.min(d[at(x + 1, y - 1)].saturating_add(1));
                }
            }
            d[at(x, y)] = m;
        }
    }
    for y in (0..height).rev() {
        for x in (0..width).rev() {
            let mut m = d[at(x, y)];
            if x + 1 < width {
                m = m.min(d[at(x + 1, y)].saturating_add(1));
            }
            if y + 1 < height {
                m = m.min(d[at(x, y + 1)].saturating_add(1));
                if x + 1 < width {
                    m = m.min(d[at(x + 1, y + 1)].saturating_add(1));
                }
                if x > 0 {
                    m = m.min(d[at(x - 1, y + 1)].saturating_add(1));
                }
            }
            d[at(x, y)] = m;
        }
    }
    d
}

/// The error over the pixels of one distance bin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HoleBin {
    /// Chessboard distance to the input's nearest valid pixel, px: from (inclusive).
    pub from_px: u32,
    /// To (exclusive); None = no upper bound.
    pub to_px: Option<u32>,
    /// Ground-truth pixels in the bin / ground-truth pixels.
    pub share_of_gt: f64,
    /// EPE of the unmasked output over the bin's ground-truth pixels.
    pub epe: SetEpe,
}

/// `unmasked` (a refiner's output everywhere) against `truth` over every
/// ground-truth pixel, binned by `HOLE_BIN_EDGES_PX` of the distance to the
/// nearest pixel valid in `input` (the rough flow the refiner took).
pub fn epe_by_hole_distance(
    unmasked: &FlowImage,
    input: &FlowImage,
    truth: &FlowImage,
) -> Vec<HoleBin> {
    let valid: Vec<bool> = input
        .data
        .iter()
        .map(|f| f[0].is_finite() && f[1].is_finite())
        .collect();
    let dist = chessboard_distance(&valid, input.width, input.height);
    let gt: Vec<bool> = truth.data.iter().map(|t| t[0].is_finite()).collect();
    let gt_count = gt.iter().filter(|&&b| b).count().max(1) as f64;
    let comparable = dist.len() == gt.len() && unmasked.data.len() == gt.len();
    HOLE_BIN_EDGES_PX
        .iter()
        .enumerate()
        .map(|(k, &from_px)| {
            let to_px = HOLE_BIN_EDGES_PX.get(k + 1).copied();
            let in_bin = |i: usize| {
                comparable && gt[i] && dist[i] >= from_px && to_px.is_none_or(|t| dist[i] < t)
            };
            let n = (0..gt.len()).filter(|&i| in_bin(i)).count();
            HoleBin {
                from_px,
                to_px,
                share_of_gt: n as f64 / gt_count,
                epe: epe_over(unmasked, truth, in_bin),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chessboard_distance_matches_brute_force() {
        let (w, h) = (23, 17);
        // a deterministic scatter of valid pixels
        let valid: Vec<bool> = (0..w * h).map(|i| (i * 7919 + 13) % 37 == 0).collect();
        let d = chessboard_distance(&valid, w, h);
        for y in 0..h {
            for x in 0..w {
                let brute = (0..w * h)
                    .filter(|&j| valid[j])
                    .map(|j| (j % w).abs_diff(x).max((j / w).abs_diff(y)) as u32)
                    .min()
                    .unwrap_or(u32::MAX);
                assert_eq!(d[y * w + x], brute, "({x}, {y})");
            }
        }
    }

    #[test]
    fn no_valid_pixel_is_infinitely_far() {
        assert_eq!(chessboard_distance(&[false; 6], 3, 2), vec![u32::MAX; 6]);
    }

    #[test]
    fn bins_partition_the_ground_truth_pixels() {
        // 8×1: input valid at x = 0 only; truth 0 everywhere; output error = x / 10 px
        let input = FlowImage {
            width: 8,
            height: 1,
            data: (0..8)
                .map(|x| if x == 0 { [0.0, 0.0] } else { [f32::NAN; 2] })
                .collect(),
        };
        let truth = FlowImage {
            width: 8,
            height: 1,
            data: vec![[0.0, 0.0]; 8],
        };
        let out = FlowImage {
            width: 8,
            height: 1,
            data: (0..8).map(|x| [x as f32 / 10.0, 0.0]).collect(),
        };
        let bins = epe_by_hole_distance(&out, &input, &truth);
        let counts: Vec<usize> = bins.iter().map(|b| b.epe.count).collect();
        assert_eq!(counts, vec![1, 1, 2, 4, 0, 0]); // distances 0 | 1 | 2,3 | 4..7
        assert!((bins.iter().map(|b| b.share_of_gt).sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((bins[2].epe.mean_px - 0.25).abs() < 1e-6); // (0.2 + 0.3) / 2
        assert!(bins[4].epe.mean_px.is_nan());
    }
}
