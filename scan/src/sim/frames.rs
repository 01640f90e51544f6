//! Synthesis of line frames from the per-camera cache, one frame at a time.

use super::cache::CameraCache;
use super::fixed_pattern::FixedPattern;
use super::noise::{normal_cdf, row_key, SensorNoise};
use super::speckle::Speckle;

/// Gauss–Laguerre nodes and weights (4 points) for ∫₀^∞ e^(−x) f(x) dx: the mean of
/// the line profile over the exponential depth at which light scattered under the
/// surface leaves it.
const LAGUERRE: [(f64, f64); 4] = [
    (0.322_547_689_619_392, 0.603_154_104_341_634),
    (1.745_761_101_158_347, 0.357_418_692_437_800),
    (4.536_620_296_921_128, 0.038_887_908_515_005),
    (9.395_070_912_301_133, 0.000_539_294_705_561),
];

/// The effects a frame is rendered with (all off: `FrameEffects::default()`).
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameEffects<'a> {
    /// Mean free path of subsurface scattering, metres (0 = opaque).
    pub subsurface_m: f64,
    /// Share of the subsurface light that leaves after one scattering.
    pub single_fraction: f64,
    /// Displacement of the part along the motion direction at this frame, metres.
    pub motion_m: f64,
    /// Speckle of the line's light on this camera.
    pub speckle: Option<Speckle>,
    /// This camera's sensor pattern.
    pub pattern: Option<&'a FixedPattern>,
}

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

/// The items of `sorted` (ascending in `u_proj`) whose projector column lies within
/// `half` of `column`.
fn in_band<T>(sorted: &[T], u_proj: impl Fn(&T) -> f32, column: f64, half: f64) -> &[T] {
    let lo = sorted.partition_point(|s| f64::from(u_proj(s)) < column - half);
    let hi = sorted.partition_point(|s| f64::from(u_proj(s)) <= column + half);
    &sorted[lo..hi.max(lo)]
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
    effects: &FrameEffects,
    out: &mut [u8],
) {
    let (w, h) = (cache.width, cache.height);
    let sub_m = effects.subsurface_m;
    let motion_m = effects.motion_m;
    let half = width_px / 2.0
        + 5.0 * cache.max_sigma_proj
        + cache.max_depth_rate_proj_per_m * sub_m / 2.0 * LAGUERRE[3].0
        + cache.max_motion_rate_proj_per_m * motion_m.abs();
    let r = cache.kernels.radius as isize;
    let ss = cache.supersample;
    let norm = 1.0 / (ss * ss) as f32;
    for s in in_band(&cache.samples, |s| s.u_proj, column, half) {
        let du = f64::from(s.u_proj) + f64::from(s.motion_rate_proj_per_m) * motion_m - column;
        let sigma = f64::from(s.sigma_proj);
        let profile = if sub_m > 0.0 {
            // Single scattering: light leaves from an exponential depth along the
            // camera ray, of mean half the free path (attenuated going in and out).
            let shift = f64::from(s.depth_rate_proj_per_m) * sub_m / 2.0;
            let single: f64 = LAGUERRE
                .iter()
                .map(|(x, wt)| wt * line_profile(du + shift * x, width_px, sigma))
                .sum();
            let multiple = line_profile(du, width_px, f64::from(s.lateral_sigma_proj));
            let f = effects.single_fraction;
            f * single + (1.0 - f) * multiple
        } else {
            line_profile(du, width_px, sigma)
        };
        let v = (f64::from(s.line_dn) * profile) as f32 * norm;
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
    if !cache.indirect.is_empty() {
        let half = width_px / 2.0 + 5.0 * cache.max_indirect_sigma_proj;
        for s in in_band(&cache.indirect, |s| s.u_proj, column, half) {
            let p = s.pixel as usize;
            scratch.line_dn[p] += (f64::from(s.line_dn)
                * line_profile(
                    f64::from(s.u_proj) - column,
                    width_px,
                    f64::from(s.sigma_proj),
                )) as f32;
            let span = &mut scratch.spans[p / w];
            span.0 = span.0.min((p % w) as u32);
            span.1 = span.1.max((p % w) as u32 + 1);
        }
    }
    if let Some(sp) = &effects.speckle {
        for j in 0..h {
            let (s0, s1) = scratch.spans[j];
            for i in s0..s1.max(s0) {
                let p = j * w + i as usize;
                let l = &mut scratch.line_dn[p];
                if *l != 0.0 {
                    *l *= sp.factor(p, column) as f32;
                }
            }
        }
    }
    for j in 0..h {
        let row = j * w;
        let amb = &cache.ambient_dn[row..row + w];
        let line = &scratch.line_dn[row..row + w];
        noise.quantise_row_with(
            amb.iter().zip(line).map(|(a, l)| a + l),
            row_key(key.0, key.1, key.2, j as u64),
            effects.pattern.map(|p| p.row(j, w)),
            &mut out[row..row + w],
        );
        let (s0, s1) = scratch.spans[j];
        if s0 < s1 {
            scratch.line_dn[row + s0 as usize..row + s1 as usize].fill(0.0);
        }
        scratch.spans[j] = (u32::MAX, 0);
    }
}
