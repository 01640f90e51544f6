//! Synthesis of line frames from the per-camera cache, one frame at a time.

use super::cache::CameraCache;
use super::noise::{normal_cdf, row_key, SensorNoise};

/// Reusable per-camera working memory for frame synthesis.
pub struct FrameScratch {
    line_dn: Vec<f32>,
    /// Per row, the touched column span `[lo, hi)` of `line_dn`.
    spans: Vec<(u32, u32)>,
}

impl FrameScratch {
    pub fn new(cache: &CameraCache) -> FrameScratch {
        FrameScratch {
            line_dn: vec![0.0; cache.width * cache.height],
            spans: vec![(u32::MAX, 0); cache.height],
        }
    }
}

/// Line profile: a projector column of `width` pixels blurred by `sigma`, seen at
/// offset `du` projector pixels from its centre. Peak ≈ erf(w / (2√2 σ)).
#[inline]
pub fn line_profile(du: f64, width: f64, sigma: f64) -> f64 {
    normal_cdf((du + width / 2.0) / sigma) - normal_cdf((du - width / 2.0) / sigma)
}

/// Renders the mono8 frame of one camera with the line at projector column `column`.
#[allow(clippy::too_many_arguments)]
pub fn render_line_frame(
    cache: &CameraCache,
    scratch: &mut FrameScratch,
    noise: &SensorNoise,
    column: f64,
    width_px: f64,
    key: (u64, u64, u64),
    out: &mut [u8],
) {
    let (w, h) = (cache.width, cache.height);
    let half = width_px / 2.0 + 5.0 * cache.max_sigma_proj;
    let lo = cache
        .samples
        .partition_point(|s| f64::from(s.u_proj) < column - half);
    let hi = cache
        .samples
        .partition_point(|s| f64::from(s.u_proj) <= column + half);
    let r = cache.kernels.radius as isize;
    let ss = cache.supersample;
    let norm = 1.0 / (ss * ss) as f32;
    for s in &cache.samples[lo..hi] {
        let v = (f64::from(s.line_dn)
            * line_profile(
                f64::from(s.u_proj) - column,
                width_px,
                f64::from(s.sigma_proj),
            )) as f32
            * norm;
        let (pj, pi) = (
            (s.pixel as usize / w) as isize,
            (s.pixel as usize % w) as isize,
        );
        let (a, b) = (s.offset as usize % ss, s.offset as usize / ss);
        let wx = cache.kernels.weights(s.level, a);
        let wy = cache.kernels.weights(s.level, b);
        let i0 = (pi - r).max(0);
        let i1 = (pi + r).min(w as isize - 1);
        for dj in -r..=r {
            let j = pj + dj;
            if j < 0 || j >= h as isize {
                continue;
            }
            let vy = v * wy[(dj + r) as usize];
            let row = j as usize * w;
            for i in i0..=i1 {
                scratch.line_dn[row + i as usize] += vy * wx[(i - pi + r) as usize];
            }
            let span = &mut scratch.spans[j as usize];
            span.0 = span.0.min(i0 as u32);
            span.1 = span.1.max(i1 as u32 + 1);
        }
    }
    for j in 0..h {
        let row = j * w;
        let amb = &cache.ambient_dn[row..row + w];
        let line = &scratch.line_dn[row..row + w];
        noise.quantise_row(
            amb.iter().zip(line).map(|(a, l)| a + l),
            row_key(key.0, key.1, key.2, j as u64),
            &mut out[row..row + w],
        );
        let (s0, s1) = scratch.spans[j];
        if s0 < s1 {
            scratch.line_dn[row + s0 as usize..row + s1 as usize].fill(0.0);
        }
        scratch.spans[j] = (u32::MAX, 0);
    }
}
