//! Per-row line centre: peak search, ambiguity and saturation checks, then a
//! sub-pixel centre of gravity in a window around the peak.

use serde::{Deserialize, Serialize};

/// Detector parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectParams {
    /// Minimum peak height above the local background, DN (8-bit), 1–255.
    pub min_contrast_dn: u8,
    /// Half width of the centre-of-gravity window, pixels, 1–8.
    pub window_half_px: usize,
    /// A second peak farther than this from the first (pixels) that reaches
    /// `ambiguity_ratio` of the first peak's height rejects the row.
    pub guard_px: usize,
    /// Relative height of a second peak that makes a row ambiguous, 0–1.
    pub ambiguity_ratio: f32,
    /// Reject rows whose peak reaches this value (saturation), DN.
    pub saturation_dn: u8,
}

impl Default for DetectParams {
    fn default() -> Self {
        DetectParams {
            min_contrast_dn: 16,
            window_half_px: 2,
            guard_px: 4,
            ambiguity_ratio: 0.5,
            saturation_dn: 255,
        }
    }
}

/// A detected line centre in one row: sub-pixel column and peak height (DN above background).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowCentre {
    pub x_px: f32,
    pub peak_dn: f32,
}

#[inline]
fn row_max(row: &[u8]) -> u8 {
    // Chunked so the compiler vectorises the reduction.
    let mut m = [0u8; 32];
    let mut chunks = row.chunks_exact(32);
    for c in &mut chunks {
        for (a, b) in m.iter_mut().zip(c) {
            *a = (*a).max(*b);
        }
    }
    let tail = chunks.remainder().iter().copied().max().unwrap_or(0);
    m.iter().copied().max().unwrap_or(0).max(tail)
}

/// First index of `v` in `row` (SIMD search through `memchr`).
#[inline]
fn first_index_of(row: &[u8], v: u8) -> Option<usize> {
    memchr::memchr(v, row)
}

/// Detects the line centre in each row of a `width × height` mono8 image.
/// `out[y]` is `None` for rows with no line, an ambiguous line, or saturation.
pub fn detect_rows(img: &[u8], width: usize, p: &DetectParams, out: &mut [Option<RowCentre>]) {
    let r = p.window_half_px.max(1);
    for (y, slot) in out.iter_mut().enumerate() {
        *slot = None;
        let row = &img[y * width..(y + 1) * width];
        let max = row_max(row);
        if max < p.min_contrast_dn || max >= p.saturation_dn {
            continue;
        }
        let Some(i) = first_index_of(row, max) else {
            continue;
        };
        // Local background: the lower of the two values just outside the window.
        let lo = i.saturating_sub(r + 1);
        let hi = (i + r + 1).min(width - 1);
        let bg = row[lo].min(row[hi]);
        let height = max.saturating_sub(bg);
        if height < p.min_contrast_dn {
            continue;
        }
        // Several candidates: another strong peak outside the guard band.
        let t = bg.saturating_add((f32::from(height) * p.ambiguity_ratio).ceil() as u8);
        let g0 = i.saturating_sub(p.guard_px);
        let g1 = (i + p.guard_px + 1).min(width);
        if row_max(&row[..g0]) >= t || row_max(&row[g1..]) >= t {
            continue;
        }
        // Centre of gravity over the window, background removed.
        let (w0, w1) = (i.saturating_sub(r), (i + r).min(width - 1));
        let (mut s, mut sx) = (0f32, 0f32);
        for (x, &v) in row.iter().enumerate().take(w1 + 1).skip(w0) {
            let w = f32::from(v.saturating_sub(bg));
            s += w;
            sx += w * x as f32;
        }
        if s > 0.0 {
            *slot = Some(RowCentre {
                x_px: sx / s,
                peak_dn: f32::from(height),
            });
        }
    }
}
